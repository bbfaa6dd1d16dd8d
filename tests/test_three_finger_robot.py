"""The three-finger hand on the Panda's flange: the mounted body and its TCP, robot trials of a three-finger
detector's contact triples (held, refused with the right reason, the next triple when one is blocked), drawing,
determinism, table clearing. Trials hold for 2 simulated seconds, as in tests/test_trials.py."""

from __future__ import annotations

import base64
import re
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest
import umsgpack

from grasplib import rectangles as rect
from grasplib.detectors import Detections
from grasplib.sim import clearing, ik, trials
from grasplib.sim import meshcat_bridge as mb
from grasplib.sim import primitives as P
from grasplib.sim import robot as rb
from grasplib.sim.three_finger import ThreeFingerHand
from grasplib.sim.trial_config import RobotTrialConfig, Setup
from grasplib.sim.world import create_world

FAST = replace(Setup(), trial=replace(RobotTrialConfig(), hold=2.0))
THREE = rb.RobotConfig(hand="three-finger")
CAMERA = rb.EyeToHandCamera.from_config(FAST.camera)
CAN = P.primitive("can")


def rim(diameter: float, height: float, angle: float = 60.0) -> np.ndarray:
    """World contacts on a circle about the table centre: the pair at ±``angle`` (degrees) from ``+x``, the lone
    one opposite, as Le's triples order them."""
    r, a = diameter / 2, np.radians(angle)
    xy = np.array([[r * np.cos(a), r * np.sin(a)], [r * np.cos(a), -r * np.sin(a)], [-r, 0.0]])
    return np.column_stack([xy, np.full(3, height)])


class Triples:
    """A stub three-finger detector: the given world triples, best first, seen through the true camera."""

    hand = "three-finger"

    def __init__(self, *triples: np.ndarray):
        self.triples = triples

    def detect(self, frame) -> Detections:
        px = np.array([CAMERA.project(t) for t in self.triples])
        params = np.array([[*q.mean(0), 0.0, 40.0, 20.0] for q in px])
        return Detections(rect.centre_to_corners(params), np.linspace(1.0, 0.0, len(px)), contacts=px)


def trial(triples, objects=(CAN,), setup=FAST, seed=5):
    """A trial on ``objects`` standing at the table centre (``spread`` 0)."""
    spec = P.TableSpec(tuple(objects), seed=seed, spread=0.0)
    return trials.run_robot_trial(spec, "triples", setup, detector=Triples(*triples))


def _link_names(client, body) -> list[str]:
    return [client.getJointInfo(body, j)[12].decode() for j in range(client.getNumJoints(body))]


def test_the_hand_replaces_the_parallel_gripper_on_the_flange_and_its_tcp_is_where_the_ik_puts_it():
    text = rb.three_finger_urdf()
    ET.fromstring(text)
    world = create_world()
    kin = ik.Kinematics(THREE)
    try:
        c = world.client
        robot = rb.load_panda(c, THREE)
        names = _link_names(c, robot.body)
        assert not set(names) & {"panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_grasptarget"}
        assert names[robot.tcp_link] == "palm" and robot.fingers is not None
        assert names[:8] == [f"panda_link{k}" for k in range(1, 9)]  # the arm's joints keep their indices
        # the mounting: the palm's back face on the flange, turned as the Panda's own hand
        flange = c.getLinkState(robot.body, names.index("panda_link8"), computeForwardKinematics=True)
        z = np.radians(-45.0)
        mount = np.eye(4)
        mount[:3, :3] = [[np.cos(z), -np.sin(z), 0], [np.sin(z), np.cos(z), 0], [0, 0, 1]]
        mount[2, 3] = ThreeFingerHand().palm_thickness
        np.testing.assert_allclose(robot.tcp_pose(), rb.pose_matrix(flange[4], flange[5]) @ mount, atol=1e-6)
        # the IK's TCP is the simulated robot's
        target = kin.fk(kin.rest)
        target[:3, 3] += [0.25, 0.10, -0.35]
        r = ik.solve(kin, target, kin.rest)
        assert r.success, r.reason
        robot.reset(r.q)
        T = robot.tcp_pose()
        assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 2e-3
        assert np.linalg.norm(ik.rotation_error(target[:3, :3], T[:3, :3])) < np.radians(1.0)
        # the Jacobian is the TCP's
        J, eps = kin.jacobian(r.q), 1e-4
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = eps
            Tp, Tm = kin.fk(r.q + dq), kin.fk(r.q - dq)
            np.testing.assert_allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps), atol=2e-3)
            np.testing.assert_allclose(J[3:, i], ik.rotation_error(Tp[:3, :3], Tm[:3, :3]) / (2 * eps), atol=2e-3)
        with pytest.raises(ValueError, match="three-finger"):
            robot.command_gripper(0.0)
    finally:
        kin.close()
        world.close()


def test_a_three_finger_detectors_triple_on_a_can_is_picked_and_held():
    o = trial([rim(CAN.size[0], CAN.size[2])])
    assert (o.reached, o.grasped, o.held, o.failure) == (True, True, True, ""), o
    assert o.target == "can" and o.rank == 0 and not o.given_pose
    assert o.width == pytest.approx(np.sqrt(3) / 2 * CAN.size[0], abs=0.01)  # the triple's widest span
    assert o.approach[2] < -0.99 and o.ik_iterations > 0 and o.sim_time > FAST.trial.hold


def test_the_same_seed_twice_gives_identical_outcomes():
    triples = [rim(CAN.size[0], CAN.size[2], 45.0)]
    a, b = trial(triples, seed=11), trial(triples, seed=11)
    assert a == b and a.held


def test_triples_the_hand_cannot_take_or_reach_fail_with_their_reason():
    too_wide = trial([rim(0.20, CAN.size[2])])
    assert too_wide.failure == "no_clearance" and "cannot take the triple" in too_wide.detail, too_wide
    assert too_wide.sim_time == 0.0 and not too_wide.reached
    far = replace(FAST, robot=replace(FAST.robot, base_position=(-1.6, 0.0, 0.0)))
    out_of_reach = trial([rim(CAN.size[0], CAN.size[2])], setup=far)
    assert out_of_reach.failure == "unreachable" and "reach" in out_of_reach.detail and not out_of_reach.reached


def test_a_blocked_triple_fails_and_is_passed_over_for_the_next_one():
    # on the top of a box wider than the open hand: the fingertips would land on it
    wide, on_top = P.primitive("wide box"), rim(0.06, P.primitive("wide box").size[2])
    blocked = trial([on_top], objects=(wide,))
    assert blocked.failure == "no_clearance" and blocked.sim_time == 0.0 and "fingertips" in blocked.detail, blocked
    # without the clearance check the hand goes for it, and lands on the box
    blind = replace(FAST, trial=replace(FAST.trial, clearance=False))
    assert trial([on_top], objects=(wide,), setup=blind).failure == "collision_on_approach"
    # beside the can, on the bare table: nothing between the fingers; the next triple is on the can
    beside = rim(0.04, 0.0) + [0.0, 0.08, 0.0]
    o = trial([beside, rim(CAN.size[0], CAN.size[2])])
    assert o.rank == 1 and o.held, o


def test_a_three_finger_detector_without_triples_is_refused():
    class Pairs(Triples):
        def detect(self, frame):
            d = super().detect(frame)
            return Detections(d.corners, d.scores, contacts=d.contacts[:, :2])

    with pytest.raises(ValueError, match="contact triples"):
        trials.run_robot_trial(P.TableSpec((CAN,), seed=5, spread=0.0), "pairs", FAST,
                               detector=Pairs(rim(CAN.size[0], CAN.size[2])))


def _drawn_paths(html: str) -> set[str]:
    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', html)
    return {umsgpack.unpackb(base64.b64decode(b)).get("path", "") for b in blobs}


def test_the_mounted_hand_is_drawn_and_recorded_like_the_pandas_own(tmp_path):
    world = create_world()
    try:
        c = world.client
        robot = rb.load_panda(c, THREE)
        vis = mb.offline_visualizer()
        path = mb.show(vis, c, [robot.body])[robot.body]
        hand = [j for j, n in enumerate(_link_names(c, robot.body)) if n == "palm" or n[:3] in ("f1_", "f2_", "f3_")]
        assert len(hand) == 9
        drawn = _drawn_paths(vis.static_html())
        for link in hand:
            assert any(q.startswith(f"{path}/link{link + 1:02d}/shape") for q in drawn), link
    finally:
        world.close()
    rec = mb.record(fps=10)
    o = trials.run_robot_trial(P.TableSpec((CAN,), seed=5, spread=0.0), "triples", FAST,
                               detector=Triples(rim(CAN.size[0], CAN.size[2])), observer=rec.observer)
    assert o.held and rec.frames > 20
    recorded = _drawn_paths(mb.export_html(rec, tmp_path / "three_finger.html").read_text())
    assert any(f"/link{hand[0] + 1:02d}/" in q for q in recorded)


def test_table_clearing_with_a_three_finger_detector_takes_the_can_off_the_table():
    spec = P.TableSpec((CAN,), seed=5, spread=0.0)
    out = clearing.clear_table(spec, "triples", FAST, detector=Triples(rim(CAN.size[0], CAN.size[2])))
    assert out.cleared == 1 and len(out.attempts) == 1 and out.attempts[0].held, out


def test_a_wrist_turn_past_joint_7s_limit_is_found_from_the_other_half_of_its_range():
    from grasplib.sim import three_finger_trial

    kin = ik.Kinematics(THREE)
    try:
        rest = np.asarray(kin.rest, float)
        q = rest.copy()
        q[6] = -2.5  # reached from rest by turning the long way round, through joint 7's upper limit
        target = kin.fk(q)
        first = ik.solve(kin, target, rest)
        assert not first.success and "[7]" in first.reason
        starts = three_finger_trial.wrist_starts(kin, rest)
        assert len(starts) == 2 and np.array_equal(starts[0], rest)
        assert np.isclose(starts[1][6], rest[6] - np.pi) and np.array_equal(starts[1][:6], rest[:6])
        r = ik.solve(kin, target, starts[1])
        assert r.success and r.q[6] < 0, r.reason  # the wrist turned the short way, below its rest angle
    finally:
        kin.close()


class Configurations:
    """A stub detector that chooses the three-finger hand's whole configuration (as Saxena 2008 does): world hand
    frames (columns: closing from F3 towards the pair, plate, approach) at world surface points, with their
    openings and spreads, best first, given to the trial in the camera frame."""

    hand = "three-finger"

    def __init__(self, *configs):
        self.configs = configs  # (surface point, rotation, opening, spread)

    def detect(self, frame) -> Detections:
        from grasplib.camera import GripperPose

        T = np.linalg.inv(CAMERA.T_world_cam)
        poses = [GripperPose(position=T[:3, :3] @ p + T[:3, 3], rotation=T[:3, :3] @ R, width=o, jaw=0.014)
                 for p, R, o, _ in self.configs]
        px = np.array([CAMERA.project(p) for p, *_ in self.configs])
        params = np.array([[*q, 0.0, 40.0, 20.0] for q in px])
        return Detections(rect.centre_to_corners(params), np.linspace(1.0, 0.0, len(px)), poses=poses,
                          spreads=[s for *_, s in self.configs])


def test_a_configuration_chosen_whole_is_executed_as_given_and_one_into_the_table_is_refused():
    top = np.array([0.0, 0.0, CAN.size[2]])
    down = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # approach straight down
    opening = CAN.size[0] + 2 * ThreeFingerHand().finger_radius
    spec = P.TableSpec((CAN,), seed=5, spread=0.0)
    o = trials.run_robot_trial(spec, "configurations", FAST, detector=Configurations((top, down, opening, 0.3)))
    assert o.held and o.given_pose and o.rank == 0, o
    assert np.allclose(o.approach, [0.0, 0.0, -1.0], atol=1e-6)
    # from the side, so low that the fingers would go under the table: refused before the arm moves, the next taken
    side = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # approach along -x, closing up
    low = np.array([CAN.size[0] / 2, 0.0, 0.01])
    o = trials.run_robot_trial(spec, "configurations", FAST,
                               detector=Configurations((low, side, opening, 0.3), (top, down, opening, 0.3)))
    assert o.rank == 1 and o.held, o
    o = trials.run_robot_trial(spec, "configurations", FAST, detector=Configurations((low, side, opening, 0.3)))
    assert o.failure == "no_clearance" and "below the table" in o.detail, o
