"""Robot trials: constructed positive and negative cases, failure reasons, determinism, baselines.

Trials here hold for 2 simulated seconds instead of Jiang's 30 to keep the suite fast; the protocol is otherwise
the full one (pregrasp 10 cm, straight approach, close, lift 20 cm).
"""

import json
from dataclasses import replace

import numpy as np
import pytest

from grasplib import rectangles as rect
from grasplib.baselines import CentroidAxis, Oracle, RandomCandidate, object_mask
from grasplib.camera import KINECT_V1
from grasplib.cli import main
from grasplib.detectors import Detections, create, names
from grasplib.frame import Frame
from grasplib.sim import clearing, execution, grasp_pose, ik, motion, trial_scene, trial_sets, trial_specs, trials
from grasplib.sim import primitives as P
from grasplib.sim.trial_config import RobotTrialConfig, Setup

FAST = replace(Setup(), trial=replace(RobotTrialConfig(), hold=2.0))


@pytest.mark.parametrize("method", ["oracle", "centroid-axis"])
def test_a_graspable_box_is_picked_and_held(method):
    o = trials.run_robot_trial(P.TableSpec((P.primitive("small box"),), seed=5), method, FAST)
    assert (o.prediction_correct, o.reached, o.grasped, o.held, o.failure) == (True, True, True, True, ""), o
    assert o.target == "small box" and 0.04 < o.width <= 0.09


def test_an_object_wider_than_the_gripper_fails_with_the_right_reason():
    spec = P.TableSpec((P.primitive("wide box"),), seed=5)
    o = trials.run_robot_trial(spec, "centroid-axis", FAST)
    assert o.width > 0.08  # the rectangle asks for more than the gripper's 8 cm
    # the depth map shows the open pads would land on the box: the robot does not move
    assert not o.reached and not o.held and o.failure == "no_clearance" and o.sim_time == 0.0, o
    assert "more than the hand's opening plus the labels' margins (104 mm)" in o.detail
    # the depth map alone refuses it too: the open pads would land on the box
    roomy = replace(FAST, trial=replace(FAST.trial, width_allowance=1.0))
    assert "no opening clears the depth map" in trials.run_robot_trial(spec, "centroid-axis", roomy).detail
    assert o.prediction_correct is False  # no graspable label exists
    # without the check the robot tries, and its fingers hit the box on the way down
    blind = replace(FAST, trial=replace(FAST.trial, clearance=False))
    assert trials.run_robot_trial(spec, "centroid-axis", blind).failure == "collision_on_approach"
    # the oracle has no positive label to offer: no detection, not a crash
    assert trials.run_robot_trial(spec, "oracle", FAST).failure == "no_detection"


def test_an_object_without_depth_is_still_grasped_and_bare_table_is_refused():
    # a dark object: the sensor returns no depth on it (grasplib.sim.render); here the block's pixels are blanked
    # (a low one: the hand, which cannot see how tall it is, goes down as far as the fingers' paths allow)
    scene = trial_scene.Scene.build(P.TableSpec((P.primitive("long block"),), seed=5), FAST)
    kin = ik.Kinematics(FAST.robot)
    try:
        on_block = scene.frame.object_ids > 0
        scene.frame = replace(scene.frame, depth=np.where(on_block, np.nan, scene.frame.depth))
        pts, unseen = scene.cloud(FAST.trial.depth_filter, FAST.trial.hole_fill)
        assert unseen.sum() >= on_block.sum() and np.abs(pts[:, 2]).max() < 0.01  # nothing seen above the table
        assert np.abs(pts[unseen, 2]).max() < 0.005  # the unseen pixels lie where their rays meet the table
        o, _ = execution.trial_on(scene, "oracle", FAST, None, kin, None)
        assert (o.reached, o.held, o.failure) == (True, True, ""), o
        # a grasp on the bare table beside it is still refused as empty
        box_uv = np.argwhere(on_block).mean(axis=0)[::-1]
        bare = rect.centre_to_corners(np.array([box_uv[0] + 150, box_uv[1], 0.0, 40.0, 20.0]))[0]
        T_bare, width = grasp_pose.grasp_pose_world(scene.frame, rect.corners_to_centre(bare)[0], scene.camera,
                                                    FAST.trial)
        assert grasp_pose.clear_pose(scene, T_bare, width, FAST.trial, kin)[0] is None
    finally:
        kin.close()
        scene.close()


def test_a_rectangle_wider_than_the_hand_and_the_labels_margins_is_refused_before_the_depth_map():
    class Looked(Exception):
        pass

    def look(config):
        raise Looked

    robot = type("R", (), {"config": FAST.robot})()
    scene = type("S", (), {"robot": robot, "clearance_points": staticmethod(look)})()
    widest = FAST.robot.max_opening + FAST.trial.width_allowance
    assert abs(widest - 0.104) < 1e-9  # 8 cm and the labeller's 12 mm on each side
    T_, opening, why = grasp_pose.clear_pose(scene, np.eye(4), widest + 0.001, FAST.trial, None)
    assert T_ is None and opening == 0.0 and "105 mm wide" in why
    with pytest.raises(Looked):  # within the limit, the depth map decides
        grasp_pose.clear_pose(scene, np.eye(4), widest - 0.001, FAST.trial, None)


def test_same_seed_twice_gives_identical_outcomes():
    spec = P.TableSpec((P.primitive("marker"),), seed=17)
    a = trials.run_robot_trial(spec, "random-candidate", FAST)
    b = trials.run_robot_trial(spec, "random-candidate", FAST)
    assert a == b  # every field but the measured detection time
    assert a.detect_ms > 0 and b.detect_ms > 0
    assert {**a.to_dict(), "detect_ms": 0} == {**b.to_dict(), "detect_ms": 0}
    c = trials.run_robot_trial(replace(spec, seed=18), "random-candidate", FAST)
    assert c != a  # another seed places the object elsewhere


def test_a_physics_blowup_becomes_a_failed_trial_not_an_exception():
    scene = trial_scene.Scene.build(P.TableSpec((P.primitive("cube"),), seed=2), FAST)
    kin = ik.Kinematics(FAST.robot)
    try:
        body = scene.bodies[0]

        def kick(stage, t):  # a diverging simulation: the object suddenly flies off
            if stage == "approach":
                scene.world.client.resetBaseVelocity(body, [500.0, 0.0, 0.0])

        best = create("oracle").detect(scene.frame)[0]
        r = execution.execute(scene, best, FAST.trial, kin, observer=kick)
    finally:
        kin.close()
        scene.close()
    assert r["failure"] == "physics_blowup" and not r["held"]


TIMEOUT = "timeout: joint error 0.004 rad after 1.5 s"
REAL_MOVE = motion.TrialRun.move  # captured before any test patches it


def approach_ends_at(k, result, moved):
    """A stand-in for ``TrialRun.move`` whose ``k``-th straight-approach step returns ``result`` (a stop) after moving
    there (``moved``) or without moving; every other motion is the real one. Fresh for each trial."""
    real = REAL_MOVE
    calls = []

    def move(self, q_goal, watch=None, speed=None):
        if self.stage != "approach":
            return real(self, q_goal, watch, speed)
        calls.append(1)
        res = real(self, q_goal, watch, speed) if moved or len(calls) != k else ""
        return result if len(calls) == k else res
    return move


def test_an_approach_stopped_short_is_judged_by_how_close_it_got(monkeypatch):
    # the approach is a guarded move: something the robot does not watch (the table under a tilted pad) stops it,
    # and the reach check decides. Stopped at the very end of its last step, it closes and holds; stopped before
    # its first step, it is 10 cm short of the grasp and fails with the distance
    spec = P.TableSpec((P.primitive("cube"),), seed=1)
    n_app = int(round(FAST.trial.pregrasp / FAST.trial.approach_step))
    monkeypatch.setattr(motion.TrialRun, "move", approach_ends_at(n_app, TIMEOUT, moved=True))
    o = trials.run_robot_trial(spec, "oracle", FAST)
    assert (o.reached, o.held, o.failure) == (True, True, ""), o
    monkeypatch.setattr(motion.TrialRun, "move", approach_ends_at(1, TIMEOUT, moved=False))
    o = trials.run_robot_trial(spec, "oracle", FAST)
    assert not o.reached and o.failure == "timeout" and "grasp pose missed by" in o.detail, o


def test_an_approach_stopped_by_a_touch_closes_there_only_when_it_is_at_the_grasp(monkeypatch):
    # stop_on_contact: a touch on the object ends the approach like the table does. At the end of the last step
    # the hand is at the grasp, so it closes and holds; at the first step it is 10 cm short and the touch fails the
    # reaching. Without stop_on_contact the same touch at the grasp fails it too
    touch = "collision: robot touched body 2 with 2.0 N"
    spec = P.TableSpec((P.primitive("cube"),), seed=1)
    n_app = int(round(FAST.trial.pregrasp / FAST.trial.approach_step))
    monkeypatch.setattr(motion.TrialRun, "move", approach_ends_at(n_app, touch, moved=True))
    o = trials.run_robot_trial(spec, "oracle", FAST)
    assert (o.reached, o.held, o.failure) == (True, True, ""), o
    strict = replace(FAST, trial=replace(FAST.trial, stop_on_contact=False))
    monkeypatch.setattr(motion.TrialRun, "move", approach_ends_at(n_app, touch, moved=True))
    o = trials.run_robot_trial(spec, "oracle", strict)
    assert (o.reached, o.failure, o.detail) == (False, "collision_on_approach", "approach: " + touch), o
    monkeypatch.setattr(motion.TrialRun, "move", approach_ends_at(1, touch, moved=False))
    o = trials.run_robot_trial(spec, "oracle", FAST)
    assert not o.reached and o.failure == "collision_on_approach", o
    assert o.detail.startswith("approach: " + touch + ", grasp pose missed by 10"), o


# a 5 mm bar, as thick as the novel spoons' handles
THIN_BAR = P.Primitive("thin bar", "bar", "box", (0.03, 0.12, 0.005), 0.03, 0.9, (0.2, 0.6, 0.3, 1.0))


def test_a_bar_thinner_than_the_old_fingertip_floor_is_pinched():
    # with the TCP's floor at 9 mm the fingertips close 1.8 mm above the table, across the bar's height; at 12 mm
    # they would close 4.8 mm above it, on its top edge, and miss
    high = replace(FAST, trial=replace(FAST.trial, min_tcp_height=0.012))
    for seed in (0, 1):
        spec = P.TableSpec((THIN_BAR,), seed=seed)
        o = trials.run_robot_trial(spec, "oracle", FAST)
        assert (o.reached, o.held, o.failure) == (True, True, ""), o
        o = trials.run_robot_trial(spec, "oracle", high)
        assert (o.reached, o.held, o.failure) == (True, False, "missed"), o


def test_a_flat_object_seen_by_a_tilted_camera_is_pinched_with_the_closing_line_levelled():
    # the bar seen by a camera 15° off vertical: the rectangle's closing line is tilted with it, so at the TCP's
    # floor the lower fingertip would press on the table while the upper one passes above the bar
    tilted = replace(FAST, camera=replace(FAST.camera, eye=(0.19, 0.0, 0.70)))
    untouched = replace(tilted, trial=replace(tilted.trial, level_closing=False))
    for seed, failure in ((0, "missed"), (4, "timeout")):  # timeout: the lower fingertip stopped on the table
        spec = P.TableSpec((THIN_BAR,), seed=seed)
        o = trials.run_robot_trial(spec, "oracle", tilted)
        assert (o.reached, o.held, o.failure) == (True, True, ""), o
        assert trials.run_robot_trial(spec, "oracle", untouched).failure == failure


def test_the_closing_line_is_levelled_only_at_the_tcps_floor():
    G = np.column_stack([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # a vertical closing line: kept
    np.testing.assert_array_equal(grasp_pose.levelled(G), G)
    scene = trial_scene.Scene.build(P.TableSpec((P.primitive("small box"), P.primitive("lid")), seed=2), FAST)
    try:
        f, off = scene.frame, replace(FAST.trial, level_closing=False)
        floored = turned = 0
        for params in rect.corners_to_centre(f.positives):
            T_level, w_level = grasp_pose.grasp_pose_world(f, params, scene.camera, FAST.trial)
            T_tilt, w_tilt = grasp_pose.grasp_pose_world(f, params, scene.camera, off)
            assert w_level == w_tilt
            if T_tilt[2, 3] <= FAST.trial.min_tcp_height + 1e-9:  # the floor holds the TCP up: a flat object
                assert abs(T_level[2, 1]) < 1e-9  # closing (the TCP's +y) level with the table
                assert T_level[2, 3] == pytest.approx(FAST.trial.min_tcp_height)
                assert np.degrees(np.arccos(T_level[:3, 2] @ T_tilt[:3, 2])) < 15  # the approach barely turns
                floored += 1
                turned += abs(T_tilt[2, 1]) > 0.02  # a closing line tilted by over a degree
            else:
                np.testing.assert_array_equal(T_level, T_tilt)
        assert 0 < turned <= floored < len(f.positives)  # the lid's labels are at the floor, the box's are not
    finally:
        scene.close()


def test_the_dataset_share_of_graspable_scenes_counts_what_the_novel_trials_take():
    share = trial_sets.dataset_graspable_share("test")
    specs = trial_sets.novel_object_specs(10, 0)
    assert len(specs) == 10 * len(share)  # every test category has dataset scenes, in the same sorted order
    for i, (cat, (scenes, graspable)) in enumerate(share.items()):
        assert 0 <= graspable <= scenes
        taken = specs[10 * i:10 * (i + 1)]
        assert sum(isinstance(q, trial_specs.DatasetScene) for q in taken) == min(10, graspable), cat
        assert all(isinstance(q, trial_specs.CatalogueScene) for q in taken[min(10, graspable):])


def test_unreachable_grasp_is_reported():
    far = replace(Setup(), robot=replace(Setup().robot, base_position=(-1.6, 0.0, 0.0)),
                  trial=FAST.trial)
    o = trials.run_robot_trial(P.TableSpec((P.primitive("cube"),), seed=1), "oracle", far)
    assert o.failure == "unreachable" and "reach" in o.detail and not o.reached


def test_table_clearing_removes_held_objects():
    spec = P.TableSpec((P.primitive("cube"), P.primitive("marker")), seed=3, spread=0.12)
    res = clearing.clear_table(spec, "oracle", FAST)
    assert res.n_objects == 2 and len(res.attempts) >= res.cleared
    assert res.cleared == sum(a.held for a in res.attempts)
    assert res.cleared >= 1 and res.percent_cleared == 100.0 * res.cleared / 2


def test_labels_of_primitives_span_the_narrow_side():
    scene = trial_scene.Scene.build(P.TableSpec((P.primitive("long block"),), seed=4), FAST)
    try:
        f = scene.frame
        assert len(f.positives) == 3 and list(f.grades) == [2, 1, 1]  # across the 3 cm side only
        params = rect.corners_to_centre(f.positives)
        assert np.all(params[:, 3] < 0.08 * KINECT_V1.fx / 0.6)  # opening < 8 cm at ≥ 0.6 m
        assert 1 in np.unique(f.object_ids) and f.background is not None
    finally:
        scene.close()


def test_a_ball_rests_where_it_is_placed_and_is_labelled_and_grasped_at_its_equator():
    scene = trial_scene.Scene.build(P.TableSpec((P.BALL,), seed=4), FAST)
    try:
        (body,) = scene.bodies
        pos = np.array(scene.world.client.getBasePositionAndOrientation(body)[0])
        assert abs(pos[2] - P.BALL.size[0] / 2) < 2e-3  # on the table, not rolled off it
        # six closing directions across its centre (Very Good), each also a quarter of the diameter off it (Good)
        assert sorted(scene.frame.grades.tolist()) == [1] * 12 + [2] * 6
    finally:
        scene.close()
    o = trials.run_robot_trial(P.TableSpec((P.BALL,), seed=4), "oracle", FAST)
    assert o.held, o


def test_le2010_table3_scenes_take_each_kind_once_per_trial_with_its_own_seed():
    specs = trial_sets.le2010_object_specs(3, seed=0)
    assert len(specs) == 3 * len(trial_sets.LE2010_OBJECTS) == 24
    kinds = [q.objects[0].name if isinstance(q, P.TableSpec) else q.object_ids[0] for q in specs]
    assert kinds == [o for o in trial_sets.LE2010_OBJECTS.values() for _ in range(3)]
    assert len({q.seed for q in specs}) == len(specs)
    assert specs == trial_sets.le2010_object_specs(3, seed=0)
    from grasplib.sim import objects

    test_ids = {o.id for o in objects.load_catalogue() if o.split == "test"}
    assert {k for k in kinds if k != "ball"} <= test_ids  # novel objects only


def test_clutter_scenes_are_piles_of_distinct_novel_objects_that_stay_on_the_table():
    from grasplib.sim import objects
    from grasplib.sim import scene as dscene

    specs = trial_sets.clutter_specs(6, 3, seed=0)
    assert specs == trial_sets.clutter_specs(6, 3, seed=0)
    assert [q.seed for q in specs] == [trial_sets.trial_seed(0, k) for k in range(3)]
    test_ids = {o.id for o in objects.load_catalogue() if o.split == "test"}
    for q in specs:
        assert len(set(q.object_ids)) == 6 and set(q.object_ids) <= test_ids
    catalogue = objects.load_catalogue()
    pile = dscene.sample_scene("pile", "clutter", specs[0].seed, list(specs[0].object_ids), catalogue)
    xy = np.array([o["pos"][:2] for o in pile.objects])
    assert np.ptp(xy, axis=0).max() < 0.35  # dropped together, not spread over the table
    with pytest.raises(ValueError, match="1 to"):
        trial_sets.clutter_specs(0, 1, seed=0)


def test_size_classes_follow_the_hand_opening():
    assert [trial_sets.size_class(e) for e in (0.05, 0.08, 0.081, 0.16, 0.17)] == [
        "small", "small", "medium", "medium", "large"]


def _synthetic_frame(theta: float, length: float = 80, width: float = 24) -> Frame:
    """A flat table at 0.7 m with one raised rectangular object whose long side is at angle ``theta``."""
    depth = np.full((120, 160), 0.7, np.float32)
    yy, xx = np.mgrid[:120, :160]
    dx, dy = xx - 80.0, yy - 60.0
    along = dx * np.cos(theta) + dy * np.sin(theta)
    across = -dx * np.sin(theta) + dy * np.cos(theta)
    obj = (np.abs(along) <= length / 2) & (np.abs(across) <= width / 2)
    obj_depth = depth.copy()
    obj_depth[obj] = 0.65
    rgb = np.zeros((120, 160, 3), np.uint8)
    bg = Frame(rgb=rgb, depth=depth, K=KINECT_V1)
    return Frame(rgb=rgb, depth=obj_depth, K=KINECT_V1, background=bg, meta={"seed": 1})


@pytest.mark.parametrize("theta", [0.0, 0.5, -1.0, 1.4])
def test_centroid_axis_closes_across_the_minor_axis(theta):
    f = _synthetic_frame(theta)
    best = rect.corners_to_centre(CentroidAxis().detect(f).best)[0]
    assert np.hypot(best[0] - 80, best[1] - 60) < 1.0
    closing_expected = rect.wrap_angle(theta + np.pi / 2)
    assert rect.angle_difference(best[2], closing_expected) < np.radians(3)
    assert 24 < best[3] < 24 * 1.25 + 8 + 3  # the object's width plus the stated margin


def test_background_subtraction_mask_and_random_candidates_lie_on_the_object():
    f = _synthetic_frame(0.3)
    mask = object_mask(f)
    assert abs(int(mask.sum()) - 80 * 24) < 120
    d = RandomCandidate(seed=3).detect(f)
    assert len(d) >= 10 and np.all(np.diff(d.scores) <= 0)
    centres = rect.corners_to_centre(d.corners)[:, :2].round().astype(int)
    assert mask[centres[:, 1], centres[:, 0]].all()
    again = RandomCandidate(seed=3).detect(f)
    np.testing.assert_array_equal(d.corners, again.corners)


def test_oracle_returns_the_best_graded_label():
    f = _synthetic_frame(0.0)
    labels = rect.centre_to_corners(np.array([[10, 10, 0, 20, 8], [80, 60, 1.5, 30, 12], [40, 40, 0, 20, 8]]))
    f.positives, f.grades = labels, np.array([1, 2, 1])
    d = Oracle().detect(f)
    np.testing.assert_array_equal(d.best, labels[1])
    assert list(d.scores) == [2, 1, 1]


def test_baselines_are_registered():
    assert {"random-candidate", "centroid-axis", "oracle"} <= set(names())


def test_trials_command_prints_one_sorted_json_object(capsys):
    rc = main(["trials", "--method", "centroid-axis", "--objects", "cube", "--trials", "2", "--seed", "1",
               "--hold", "1"])
    assert rc == 0
    out = capsys.readouterr().out
    report = json.loads(out)
    assert list(report) == sorted(report)
    assert report["trials"] == 2 and set(report["per_object"]) == {"cube"}
    for k in ("prediction_correct", "reaching_success", "grasp_hold_success", "failures"):
        assert k in report
    assert main(["trials", "--method", "nope", "--trials", "1"]) == 2


def test_a_labelled_dataset_scene_runs_with_its_physics_labels():
    from grasplib.sim import dataset as ds

    names_ = sorted(f.name.split(".")[0] for f in (ds.DEFAULT_OUT / "scenes").glob("single_*.json.gz"))
    if not names_:
        pytest.skip("no dataset scene built yet (python -m grasplib dataset build)")
    scene = trial_scene.Scene.build(trial_specs.DatasetScene(names_[0], seed=1), FAST)
    try:
        record = ds.decode(ds.DEFAULT_OUT / "scenes" / f"{names_[0]}.json.gz")
        pos, _ = ds.positives_negatives(record)
        assert scene.frame.meta["labelled"] and len(scene.frame.positives) == len(pos)
        assert [o.category for o in scene.objects] == [o["category"] for o in record["objects"]]
        np.testing.assert_allclose(scene.camera.T_world_cam, np.array(record["scene"]["camera"]["T_world_cam"]))
    finally:
        scene.close()


@pytest.mark.parametrize("open_to", ["rectangle", "max"])
def test_the_fingers_open_to_the_rectangle_width_before_the_approach(open_to):
    setup = replace(FAST, trial=replace(FAST.trial, open_to=open_to))
    seen = []

    def observer(scene, stage, t):
        if stage == "approach":
            seen.append(scene.robot.finger_opening())

    o = trials.run_robot_trial(P.TableSpec((P.primitive("marker"),), seed=5), "oracle", setup, observer=observer)
    assert seen and o.width < 0.06  # a marker's label asks for much less than the gripper's 8 cm
    expected = o.width if open_to == "rectangle" else FAST.robot.max_opening
    assert abs(np.median(seen) - expected) < 0.004, (np.median(seen), expected)


def test_an_unknown_opening_rule_is_refused():
    with pytest.raises(ValueError, match="open_to"):
        RobotTrialConfig(open_to="half")


def test_the_first_clear_rectangle_is_taken_and_the_best_when_none_is(monkeypatch):
    corners = rect.centre_to_corners(np.array([[100.0 + 10 * k, 100.0, 0.0, 40.0, 20.0] for k in range(6)]))
    scene = type("S", (), {"frame": None, "camera": None})()
    monkeypatch.setattr(grasp_pose, "grasp_pose_world",
                        lambda frame, params, camera, config, pose: (np.eye(4) * params[0], 0.05))
    clear = set()
    monkeypatch.setattr(grasp_pose, "clear_pose",
                        lambda sc, Tg, w, config, kin, table: (Tg if round(Tg[0, 0]) in clear else None, w, ""))
    cfg = replace(FAST.trial, clearance_candidates=4)
    corners = Detections(corners, -np.arange(len(corners), dtype=float))
    assert grasp_pose.first_clear(scene, corners, cfg, None) == 0  # none clear: the best, failing as no_clearance
    clear.update({130, 140})
    assert grasp_pose.first_clear(scene, corners, cfg, None) == 3  # the first clear one
    clear.clear()
    clear.add(150)  # clear, but beyond the 4 candidates tried
    assert grasp_pose.first_clear(scene, corners, cfg, None) == 0


def test_reports_give_the_median_detection_time_only_where_it_was_measured():
    from grasplib.sim.trial_config import TrialOutcome
    from grasplib.sim.trial_reports import summarise

    def row(name, ms):
        return TrialOutcome(seed=0, method="m", objects=(name,), categories=("c",), prediction_correct=True,
                            reached=True, grasped=True, held=True, failure="", detail="", target=name, width=0.05,
                            ik_iterations=1, sim_time=1.0, detect_ms=ms)

    s = summarise([row("a", 10.0), row("a", 30.0), row("a", 20.0), row("b", 0.0)])
    assert s["per_object"]["a"]["detect_ms_median"] == 20.0
    assert "detect_ms_median" not in s["per_object"]["b"]  # a row of an older report: not measured
    assert s["detect_ms_median"] == 20.0
