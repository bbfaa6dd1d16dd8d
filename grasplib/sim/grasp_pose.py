"""From a detection to the TCP pose the robot goes for, and the finger-clearance check of that pose.

A candidate of :class:`grasplib.detectors.Detections` is either a rectangle alone — its 7-D pose then comes from
:func:`grasplib.camera.rectangle_to_pose`, approaching along the camera's optical axis (Jiang 2011 §III) — or a
rectangle with the detector's own camera-frame :class:`grasplib.camera.GripperPose`, which is executed as it is,
whatever its approach. Either way the pose goes to the world through the camera's *believed* extrinsics
(:func:`grasp_pose_world`), and :func:`clear_pose` / :func:`first_clear` check it against the depth map
(:mod:`grasplib.clearance`) before the robot moves.
"""

from __future__ import annotations

import numpy as np

from .. import clearance
from .. import rectangles as rect
from ..camera import DepthMissingError, GripperPose, rectangle_to_pose
from ..detectors import Detections
from ..frame import Frame
from . import ik as ikmod
from .motion import reachable
from .robot import EyeToHandCamera, gripper_rotation
from .trial_config import RobotTrialConfig
from .trial_scene import Scene


def grasp_pose_world(frame: Frame, params: np.ndarray, camera: EyeToHandCamera, config: RobotTrialConfig,
                     pose: GripperPose | None = None) -> tuple[np.ndarray, float]:
    """The TCP world pose ``4×4`` of a candidate and the opening it asks for (m).

    ``pose`` the detector's own camera-frame gripper pose, executed as it is; without one, the pose of
    :func:`rectangle_to_pose` of the rectangle ``params`` (centre form) on the frame's depth. The pose goes to the
    world through the believed extrinsics; the TCP goes ``grasp_depth`` past the pose's surface point along its
    approach, but no lower than ``min_tcp_height`` above the table. A pose derived from the rectangle has its
    closing line levelled at that floor (``level_closing``: the camera's tilt tilts the rectangle's closing line); a
    given pose keeps the orientation its detector chose. Raises :class:`grasplib.camera.DepthMissingError` when a
    rectangle without a pose holds no depth.
    """
    given = pose is not None
    if not given:
        pose = rectangle_to_pose(params, frame.depth, frame.K)
    G = camera.rotation_to_world(pose.rotation)  # columns: closing, plates, approach
    surface = camera.to_world(pose.position)
    if not given and config.level_closing and (surface + G[:, 2] * config.grasp_depth)[2] < config.min_tcp_height:
        G = levelled(G)
    R = gripper_rotation(G)
    pos = surface + R[:, 2] * config.grasp_depth
    pos[2] = max(pos[2], config.min_tcp_height)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, pos
    return T, pose.width


def candidate_pose(detections: Detections, k: int) -> GripperPose | None:
    """The detector's own gripper pose of candidate ``k``, or ``None`` when it gave rectangles only."""
    return None if detections.poses is None else detections.poses[k]


def levelled(G: np.ndarray) -> np.ndarray:
    """The grasp frame ``G`` (columns: closing, plates, approach; world) turned so that its closing line lies
    level with the table and its approach stays as near the original as that allows. A grasp at the TCP's floor
    with a tilted closing line has its lower fingertip on the table and its upper one above a flat object. A
    vertical closing line (a camera looking along the table) has no level turn and is kept."""
    c = G[:, 0] * np.array([1.0, 1.0, 0.0])
    if np.linalg.norm(c) < 1e-6:
        return G
    c /= np.linalg.norm(c)
    a = G[:, 2] - c * (G[:, 2] @ c)
    a /= np.linalg.norm(a)
    return np.column_stack([c, np.cross(a, c), a])


def flip(T: np.ndarray) -> np.ndarray:
    """The same parallel-jaw grasp turned half a turn about its approach axis."""
    F = T.copy()
    F[:3, 0], F[:3, 1] = -T[:3, 0], -T[:3, 1]
    return F


def openings(width: float, max_opening: float, config: RobotTrialConfig) -> list[float]:
    """The openings a grasp may use: from fully open down in ``opening_step`` steps to the rectangle's width
    (``open_to="max"``), or the rectangle's width alone (``"rectangle"``)."""
    if config.open_to == "rectangle":
        return [min(width, max_opening)]
    n = max(0, int(np.floor((max_opening - width) / config.opening_step + 1e-9)))
    return [max_opening - k * config.opening_step for k in range(n + 1)]


def clear_pose(scene: Scene, T_grasp: np.ndarray, width: float, config: RobotTrialConfig,
               kin: ikmod.Kinematics, table: bool = False) -> tuple[np.ndarray | None, float, str]:
    """The grasp ``T_grasp`` (TCP, world) made clear of what the camera sees (:func:`grasplib.clearance.plan`):
    ``(T, opening, "")`` with the TCP moved back along the approach as far as needed, or ``(None, 0, reason)``.
    ``table`` also keeps the hand's leading surface above the table's plane at the grasp and at the pregrasp (a
    given pose may approach from the side; a rectangle's pose is kept off the table by ``min_tcp_height``)."""
    widest = scene.robot.config.max_opening + config.width_allowance
    if width > widest:
        return None, 0.0, (f"the rectangle is {width * 1000:.0f} mm wide, more than the hand's opening plus the "
                           f"labels' margins ({widest * 1000:.0f} mm)")
    pts, on_table, area = scene.clearance_points(config)
    local = (pts - T_grasp[:3, 3]) @ T_grasp[:3, :3]
    profiles = [kin.gripper_profile(o).inflated(config.lateral_margin)
                for o in openings(width, scene.robot.config.max_opening, config)]
    grid = profiles[0]  # every profile spans the same columns, centred on the TCP
    near = (np.abs(local[:, 0]) < -grid.x0) & (np.abs(local[:, 1]) < -grid.y0)
    pl, why = clearance.plan(local[near], profiles, config.clearance_margin, config.engagement,
                             table=on_table[near], unseen=area[near])
    if pl is None:
        return None, 0.0, why
    T = T_grasp.copy()
    T[:3, 3] += T_grasp[:3, 2] * pl.shift
    if table:
        profile = next(q for q in profiles if q.opening == pl.opening)
        for what, back in (("grasp", 0.0), ("pregrasp", config.pregrasp)):
            low = lowest_point(profile, T, back)
            if low < scene.world.config.table_top:
                return None, 0.0, (f"the fingers would reach {(scene.world.config.table_top - low) * 1000:.0f} mm "
                                   f"below the table at the {what}")
    return T, pl.opening, ""


def lowest_point(profile: clearance.GripperProfile, T: np.ndarray, back: float = 0.0) -> float:
    """The lowest world height (m) of the hand's leading surface ``profile`` with the TCP at ``T`` moved ``back``
    m against its approach: over the corners of every column the hand occupies."""
    i, j = np.nonzero(np.isfinite(profile.lead))
    if len(i) == 0:
        return float("inf")
    corners = [(di, dj) for di in (0, 1) for dj in (0, 1)]
    x = np.concatenate([profile.x0 + (i + di) * profile.cell for di, _ in corners])
    y = np.concatenate([profile.y0 + (j + dj) * profile.cell for _, dj in corners])
    z = np.tile(profile.lead[i, j], len(corners)) - back
    world = T[:3, 3] + np.column_stack([x, y, z]) @ T[:3, :3].T
    return float(world[:, 2].min())


def first_clear(scene: Scene, detections: Detections, config: RobotTrialConfig, kin: ikmod.Kinematics) -> int:
    """The index of the first of ``detections`` (best first, at most ``clearance_candidates``) whose grasp is
    clear in either half turn; ``0`` when none is (its trial then fails with its reason). A detector's own pose,
    which may come from any side, must also be one the arm reaches, with its approach
    (:func:`grasplib.sim.motion.reachable`): a method that chooses the approach itself keeps the best
    configuration the arm can take, as Saxena 2008's inference over the arm's joints does; a rectangle's pose,
    always from the camera's side, is reached or not at execution."""
    for k in range(min(len(detections), config.clearance_candidates)):
        pose = candidate_pose(detections, k)
        try:
            T, width = grasp_pose_world(scene.frame, rect.corners_to_centre(detections.corners[k])[0], scene.camera,
                                        config, pose)
        except DepthMissingError:
            continue
        for q in (T, flip(T)):
            cleared = clear_pose(scene, q, width, config, kin, table=pose is not None)[0]
            if cleared is not None and (pose is None or reachable(kin, cleared, [scene.robot.joint_positions()],
                                                                  config)):
                return k
    return 0
