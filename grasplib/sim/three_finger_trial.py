"""A robot trial with the three-finger hand on the Panda's flange (:func:`grasplib.sim.robot.three_finger_urdf`):
a detector's contact triple → the hand placement Le's labels give it → the open hand's clearance on the depth map
→ IK (Zhang 2019 §3.4) → pregrasp, straight approach, close (the hand's grip), lift, hold → the outcome, in the
stages and with the outcome fields of the parallel hand's trial (:mod:`grasplib.sim.execution`,
:mod:`grasplib.sim.motion`).

A candidate's triple ``Detections.contacts[k]`` ``(3, 2)`` (pixels, the pair first and the lone contact last, as
:func:`grasplib.le2010_candidates.triples` orders them) goes to the world as the labeller takes it
(:mod:`grasplib.sim.le_labelling`) — each contact at the smallest depth reading within the candidates'
``contact_window_px`` — but on the frame the robot sees (the sensor's depth) and through the camera's *believed*
pose; :func:`grasplib.sim.three_finger_plan.hand_grasp` places the hand (the approach along the contacts' plane's
normal, towards the camera's view direction) with the robot's ``grasp_depth`` and the labeller's
``table_clearance``; with ``clearance`` the open hand at that spread is checked against the seen points
(:func:`grasplib.sim.three_finger_plan.plan_clearance`, the trial's ``clearance_margin`` and ``engagement``) and
stopped short where they would meet it. The TCP is the hand frame, so the placement is the IK's target as it is.

A detector that chooses the hand's whole configuration (Saxena 2008) gives a camera-frame pose and a spread per
candidate instead (``Detections.poses`` and ``spreads``): the pose's position is the seen surface point, which
the hand centre goes ``grasp_depth`` past along the pose's approach, and
:func:`~grasplib.sim.three_finger_plan.centre_pose` puts the palm where the fingertips, closed to the pose's
opening, meet there (the labeller's placement of the same configuration); the straight fingertips must stay the
labeller's ``table_clearance`` above the table (such a pose may come from the side), and the clearance check is
the triples'.

Failures are :data:`~grasplib.sim.trial_config.FAILURES`: a contact without depth is ``no_depth``; a triple the
hand cannot take (wider than the straight fingers, narrower than the closed hand, collinear) or whose open hand
meets the seen points is ``no_clearance``, as a rectangle wider than the parallel hand is; after closing, nothing
risen with the hand is ``missed`` when no finger touched anything, else ``slipped``. ``width`` records the
triple's widest span (m), ``opening`` the open hand's gap between F3's fingertip and the pair's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..camera import GripperPose, project
from ..detectors import Detections
from ..features import le as le_features
from ..le2010_candidates import DEFAULT as CANDIDATES
from . import ik as ikmod
from . import three_finger as tf
from . import three_finger_plan as tp
from .labelling import GripperTrialConfig
from .motion import TrialRun, approach_poses, lift_and_hold, reach_grasp, reachable, solve_path
from .trial_config import RobotTrialConfig
from .trial_scene import Scene

TABLE_CLEARANCE = GripperTrialConfig().table_clearance  # the labeller's: the hand goes where Le's labels put it


@dataclass(frozen=True)
class HandPlan:
    """A candidate's hand placement in a scene: ``pose`` the hand frame moved clear (the TCP; ``None`` when it
    failed), ``spread`` rad, ``target`` the body it goes for (-1 none), ``width`` m the grasp's span (a triple's
    widest, a configuration's opening), ``opening`` m the open hand's fingertip gap, ``failure`` / ``detail`` why
    not."""

    pose: tf.HandPose | None
    spread: float
    target: int
    width: float
    opening: float
    failure: str = ""
    detail: str = ""

    @property
    def T(self) -> np.ndarray | None:
        """The TCP pose ``4×4`` the IK goes for (the hand frame is the TCP)."""
        return None if self.pose is None else self.pose.matrix


def _cleared(scene: Scene, pose: tf.HandPose, spread: float, target: int, width: float,
             config: RobotTrialConfig) -> HandPlan:
    """``pose`` stopped short where the open hand at ``spread`` would meet the seen points (with ``clearance``)."""
    hand = scene.robot.fingers.hand
    opening = tp.hand_profile(hand, spread).opening
    if config.clearance:
        pts, on_table, _ = scene.clearance_points(config)
        cl, why = tp.plan_clearance(pose.to_hand(pts), hand, spread, config.clearance_margin, config.engagement,
                                    table=on_table)
        if cl is None:
            return HandPlan(None, spread, target, width, opening, "no_clearance", why)
        pose = pose.moved(pose.approach * cl.shift)
    return HandPlan(pose, spread, target, width, opening)


def plan_triple(scene: Scene, contacts: np.ndarray, config: RobotTrialConfig) -> HandPlan:
    """The hand placement for pixel contacts ``(3, 2)`` on the scene's current frame (module docstring)."""
    frame, window, hand = scene.frame, CANDIDATES.contact_window_px, scene.robot.fingers.hand
    xy = np.asarray(contacts, float).reshape(3, 2)
    obj = tp.triple_object(frame.object_ids, xy, window)
    target = scene.bodies[obj - 1] if obj else -1
    P_cam = le_features.contact_points(le_features.nearest_depth_map(frame.depth, window), frame.K, xy)
    if not np.all(np.isfinite(P_cam)):
        return HandPlan(None, 0.0, target, 0.0, 0.0, "no_depth", "a contact of the triple has no depth reading")
    P = scene.camera.to_world(P_cam)
    width = float(max(np.linalg.norm(P[i] - P[j]) for i, j in ((0, 1), (1, 2), (0, 2))))
    hint = scene.camera.rotation_to_world(np.eye(3))[:, 2]  # the camera looks along its +z
    try:
        g = tp.hand_grasp(P, hint, config.grasp_depth, TABLE_CLEARANCE, scene.world.config.table_top, hand=hand)
    except ValueError as e:
        return HandPlan(None, 0.0, target, width, 0.0, "no_clearance", f"the hand cannot take the triple: {e}")
    return _cleared(scene, g.pose, g.spread, target, width, config)


def plan_pose(scene: Scene, pose: GripperPose, spread: float, config: RobotTrialConfig) -> HandPlan:
    """The hand placement of a configuration a detector chose whole (module docstring): ``pose`` camera frame,
    its position the seen surface point the hand centre goes ``grasp_depth`` past, its rotation the hand frame
    (closing from F3 towards the pair, approach), its width the fingertips' opening; ``spread`` rad."""
    frame, hand = scene.frame, scene.robot.fingers.hand
    u, v = (int(round(x)) for x in project(pose.position, frame.K))
    h, w = frame.shape
    obj = int(frame.object_ids[v, u]) if 0 <= v < h and 0 <= u < w else 0
    target = scene.bodies[obj - 1] if obj else -1
    R = scene.camera.rotation_to_world(pose.rotation)
    centre = scene.camera.to_world(pose.position) + R[:, 2] * config.grasp_depth
    try:
        palm, _ = tp.centre_pose(centre, R, pose.width, spread, hand)
    except ValueError as e:
        return HandPlan(None, spread, target, pose.width, 0.0, "no_clearance", f"the hand cannot take it: {e}")
    tips = palm.position + hand.straight_tips(spread) @ palm.rotation.T
    low = float(np.min(tips[:, 2])) - hand.finger_radius - scene.world.config.table_top
    if low < TABLE_CLEARANCE:
        return HandPlan(None, spread, target, pose.width, 0.0, "no_clearance",
                        f"the fingers would reach {max(0.0, -low) * 1000:.0f} mm below the table's clearance")
    return _cleared(scene, palm, spread, target, pose.width, config)


def plan(scene: Scene, candidates: Detections, k: int, config: RobotTrialConfig) -> HandPlan:
    """Candidate ``k``'s placement: its own pose and spread when the detector gives them, else its triple."""
    if candidates.spreads is not None:
        return plan_pose(scene, candidates.poses[k], float(candidates.spreads[k]), config)
    return plan_triple(scene, candidates.contacts[k], config)


def first_clear(scene: Scene, detections: Detections, config: RobotTrialConfig, kin: ikmod.Kinematics) -> int:
    """The index of the first of ``detections`` (best first, at most ``clearance_candidates``) the hand can take
    clear of the seen points; ``0`` when none is (its trial then fails with its reason). A configuration chosen
    whole must also be one the arm reaches with its approach (:func:`grasplib.sim.motion.reachable`, from
    :func:`wrist_starts`), as :func:`grasplib.sim.grasp_pose.first_clear` asks of a parallel-jaw detector's own
    pose."""
    for k in range(min(len(detections), config.clearance_candidates)):
        pl = plan(scene, detections, k, config)
        if pl.failure:
            continue
        if detections.spreads is None or reachable(kin, pl.T, wrist_starts(kin, scene.robot.joint_positions()),
                                                   config):
            return k
    return 0


def wrist_starts(kin: ikmod.Kinematics, q: np.ndarray) -> list[np.ndarray]:
    """The IK's starting configurations for a triple: the arm's own ``q``, then ``q`` with the last joint half a
    turn away (within its limits). The hand has no half-turn symmetry, so a triple fixes the wrist's angle; a solver
    warm-started from rest can run into joint 7's limit turning the long way round, and the second start comes from
    the other half of its range (the parallel jaw has its flipped grasp instead)."""
    q = np.asarray(q, float)
    other = q.copy()
    lo, hi = kin.lower[6], kin.upper[6]
    other[6] = q[6] - np.pi if q[6] - np.pi >= lo else q[6] + np.pi
    other[6] = float(np.clip(other[6], lo, hi))
    return [q, other]


def execute(scene: Scene, candidate: Detections, config: RobotTrialConfig, kin: ikmod.Kinematics,
            observer: Callable[[str, float], None] | None = None) -> dict:
    """Run the robot part of a trial with the three-finger hand for one candidate (a one-candidate
    :class:`~grasplib.detectors.Detections` with ``contacts`` ``(1, 3, 2)``, or a pose and a spread): its placement
    (:func:`plan`)
    → IK (from each of :func:`wrist_starts` until one converges) → pregrasp → straight approach → close with the
    hand's grip → lift → hold. Returns the dict of :func:`grasplib.sim.execution.execute`."""
    fingers = scene.robot.fingers
    out = dict(reached=False, grasped=False, held=False, failure="", detail="", target=-1, width=0.0,
               opening=0.0, ik_iterations=0, sim_time=0.0, approach=(), given_pose=candidate.spreads is not None)
    run = TrialRun(scene.world, scene.robot, kin, config, list(scene.bodies), observer, after_step=fingers.grip)
    with run.recorded(out):
        pl = plan(scene, candidate, 0, config)
        out.update(target=pl.target, width=pl.width, opening=pl.opening)
        if pl.failure:
            out.update(failure=pl.failure, detail=pl.detail)
            return out
        T = pl.T
        r = None
        for q0 in wrist_starts(kin, scene.robot.joint_positions()):
            r = ikmod.solve(kin, T, q0, config.ik_method)
            out["ik_iterations"] += r.iterations
            if r.success or r.failure_kind == "unreachable":
                break
        if not r.success:
            kind = "unreachable" if r.failure_kind == "unreachable" else "ik_failure"
            out.update(failure=kind, detail=f"grasp pose: {r.reason}")
            return out
        out["approach"] = tuple(float(v) for v in T[:3, 2])
        n_app = max(1, int(round(config.pregrasp / config.approach_step)))
        qs_rev, fail, detail, its = solve_path(run, approach_poses(T, config, n_app)[::-1], r.q)
        out["ik_iterations"] += its
        if fail:
            out.update(failure=fail, detail=f"approach path: {detail}")
            return out
        fingers.set_spread(pl.spread)  # turned while the arm moves to the pregrasp
        reached, fail, detail = reach_grasp(run, qs_rev[::-1], T)
        if not reached:
            out.update(failure=fail, detail=detail)
            return out
        out["reached"] = True
        run.stage = "close"
        fingers.close()
        run.hold_steps(config.close_time)
        touched = [b for b in run.bodies if any(fingers.touching(b))]

        def nothing_rose() -> tuple[str, str]:
            return ("slipped", f"nothing rose with the hand, which closed on body {touched[0]}") if touched else \
                ("missed", "nothing rose with the hand: its fingers closed on nothing")

        lift_and_hold(run, T, out, nothing_rose)
        return out
    return out
