"""Executing a robot trial on a built scene (Jiang 2011 §VII-B): the detector's candidate → the TCP pose and
its clearance → IK (Zhang 2019 §3.4) → pregrasp, straight approach, close, lift, hold → the outcome.

:func:`execute` moves the robot for one candidate; :func:`trial_on` runs the detector first and makes the
:class:`~grasplib.sim.trial_config.TrialOutcome` (a three-finger detector's triples go to
:mod:`grasplib.sim.three_finger_trial`, :func:`detector_hand`). A trial never raises for a physical outcome: every
failure is one of :data:`~grasplib.sim.trial_config.FAILURES`.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from .. import metrics
from .. import rectangles as rect
from ..camera import DepthMissingError
from ..detectors import Detections, create, get
from . import ik as ikmod
from . import three_finger_trial
from .grasp_pose import candidate_pose, clear_pose, first_clear, flip, grasp_pose_world, openings
from .motion import TrialRun, approach_poses, lift_and_hold, reach_grasp, solve_path
from .trial_config import RobotTrialConfig, Setup, TrialOutcome
from .trial_scene import Scene


def execute(scene: Scene, candidate: Detections, config: RobotTrialConfig, kin: ikmod.Kinematics,
            observer: Callable[[str, float], None] | None = None) -> dict:
    """Run the robot part of a trial on a built scene for one candidate (``candidate``: a one-candidate
    :class:`~grasplib.detectors.Detections`, e.g. ``detections[k]``): its own gripper pose when the detector gave
    one, else the pose of its rectangle (:func:`grasplib.sim.grasp_pose.grasp_pose_world`), then pregrasp
    (``pregrasp`` back along that pose's approach) → straight approach → close → lift → hold.

    Returns a dict with ``reached``, ``grasped``, ``held``, ``failure``, ``detail``, ``target`` (body id or -1),
    ``width``, ``opening``, ``ik_iterations``, ``sim_time``, ``approach`` (the unit approach of the TCP pose gone
    for, world; empty if none) and ``given_pose``.
    """
    pose = candidate_pose(candidate, 0)
    out = dict(reached=False, grasped=False, held=False, failure="", detail="", target=-1, width=0.0,
               opening=0.0, ik_iterations=0, sim_time=0.0, approach=(), given_pose=pose is not None)
    frame = scene.frame
    params = rect.corners_to_centre(candidate.corners[0])[0]
    # the object the rectangle's centre falls on (for the hold check and the per-object table)
    u, v = int(round(params[0])), int(round(params[1]))
    h, w = frame.shape
    if 0 <= v < h and 0 <= u < w and frame.object_ids[v, u] > 0:
        out["target"] = scene.bodies[frame.object_ids[v, u] - 1]
    run = TrialRun(scene.world, scene.robot, kin, config, list(scene.bodies), observer)
    with run.recorded(out):
        try:
            T_grasp, width = grasp_pose_world(frame, params, scene.camera, config, pose)
        except DepthMissingError as e:
            out.update(failure="no_depth", detail=str(e))
            return out
        out["width"] = width
        # choose the half turn of the grasp that is clear and that the wrist reaches with the smaller joint-7
        # rotation
        n_app = max(1, int(round(config.pregrasp / config.approach_step)))
        best, last, blocked = None, None, []
        for T in (T_grasp, flip(T_grasp)):
            opening = openings(width, scene.robot.config.max_opening, config)[0]  # the widest allowed
            if config.clearance:
                T, opening, why = clear_pose(scene, T, width, config, kin, table=pose is not None)
                if T is None:
                    blocked.append(why)
                    continue
            r = ikmod.solve(kin, T, scene.robot.joint_positions(), config.ik_method)
            out["ik_iterations"] += r.iterations
            if r.success and (best is None or abs(r.q[6] - scene.robot.config.rest[6]) <
                              abs(best[1].q[6] - scene.robot.config.rest[6])):
                best = (T, r, opening)
            elif best is None and not r.success:
                last = r
        if best is None:
            if last is None:
                out.update(failure="no_clearance", detail=blocked[0])
                return out
            kind = "unreachable" if last.failure_kind == "unreachable" else "ik_failure"
            out.update(failure=kind, detail=f"grasp pose: {last.reason}")
            return out
        T_grasp, r_grasp, opening = best
        out["opening"] = opening
        out["approach"] = tuple(float(v) for v in T_grasp[:3, 2])
        poses = approach_poses(T_grasp, config, n_app)
        qs_rev, fail, detail, its = solve_path(run, poses[::-1], r_grasp.q)  # from the grasp back out
        out["ik_iterations"] += its
        if fail:
            out.update(failure=fail, detail=f"approach path: {detail}")
            return out
        qs = qs_rev[::-1]
        scene.robot.command_gripper(opening)
        reached, fail, detail = reach_grasp(run, qs, T_grasp)
        if not reached:
            out.update(failure=fail, detail=detail)
            return out
        out["reached"] = True
        run.stage = "close"
        scene.robot.command_gripper(0.0)
        run.hold_steps(config.close_time)

        def nothing_rose() -> tuple[str, str]:
            opening = scene.robot.finger_opening()
            return ("missed" if opening < config.min_opening else "slipped",
                    f"nothing rose with the gripper (finger opening {opening * 1000:.1f} mm)")

        lift_and_hold(run, T_grasp, out, nothing_rose)
        return out
    return out


def detector_hand(method: str, detector=None) -> str:
    """The hand ``detector``'s (else ``method``'s registered class's) candidates are for: the class's ``hand``,
    ``"parallel"`` when it has none; a ``"three-finger"`` detector gives contact triples (``Detections.contacts``
    ``(N, 3, 2)``)."""
    return getattr(get(method) if detector is None else type(detector), "hand", "parallel")


def trial_on(scene: Scene, method: str, setup: Setup, detector, kin: ikmod.Kinematics,
             observer: Callable[[Scene, str, float], None] | None) -> tuple[TrialOutcome, int]:
    """A trial on a built scene: ``detector`` (else ``create(method)``) on its frame → the first clear candidate
    (:func:`grasplib.sim.grasp_pose.first_clear`, when ``setup.trial.clearance``) → :func:`execute`; with the
    three-finger hand on the robot (the scene of a three-finger detector, :func:`detector_hand`), its triples
    through :mod:`grasplib.sim.three_finger_trial` instead. Returns the outcome and the body id the grasp went to
    (-1 if none)."""
    det = create(method) if detector is None else detector
    three = scene.robot.fingers is not None
    t0 = time.perf_counter()
    dets = det.detect(scene.frame)
    common = dict(seed=scene.seed, method=method, objects=tuple(o.name for o in scene.objects),
                  categories=tuple(o.category for o in scene.objects), detect_ms=1e3 * (time.perf_counter() - t0))
    if len(dets) == 0:
        return TrialOutcome(**common, prediction_correct=None, reached=False, grasped=False, held=False,
                            failure="no_detection", detail="the detector returned no rectangle", target="",
                            width=0.0, ik_iterations=0, sim_time=0.0), -1
    if three and dets.spreads is None and (dets.contacts is None or dets.contacts.shape[1] != 3):
        raise ValueError(f"{method}: the three-finger hand needs contact triples (Detections.contacts (N, 3, 2)) "
                         "or poses with their spreads, got "
                         f"{'contacts ' + str(dets.contacts.shape) if dets.contacts is not None else 'neither'}")
    if not setup.trial.clearance:
        rank = 0
    else:
        rank = three_finger_trial.first_clear(scene, dets, setup.trial, kin) if three else \
            first_clear(scene, dets, setup.trial, kin)
    best = dets[rank]
    # a labelled scene without positives (an object wider than the gripper): no prediction can be correct
    correct = (bool(metrics.rectangle_metric(best.corners[0], scene.frame.positives))
               if scene.frame.meta["labelled"] else None)
    obs = None if observer is None else (lambda stage, t: observer(scene, stage, t))
    r = (three_finger_trial.execute if three else execute)(scene, best, setup.trial, kin, obs)
    target = r["target"]
    return TrialOutcome(**common, prediction_correct=correct, reached=r["reached"], grasped=r["grasped"],
                        held=r["held"], failure=r["failure"], detail=r["detail"],
                        target=scene.objects[scene.bodies.index(target)].name if target in scene.bodies else "",
                        width=float(r["width"]), ik_iterations=int(r["ik_iterations"]),
                        sim_time=float(r["sim_time"]), rank=rank, opening=float(r["opening"]),
                        approach=r["approach"], given_pose=r["given_pose"]), target
