"""Grasps for your own camera and robot: a Frame from arrays, a saved model of any method, ranked gripper poses.

The few calls a user of another camera needs::

    from grasplib import grasps

    frame = grasps.frame_from_arrays(rgb, depth_m, K)             # uint8 H×W×3, float metres H×W, 3×3 matrix
    detector = grasps.load_detector("data/models/jiang2011-two-step-rgbd.npz")   # any registered method
    for g in grasps.detect_grasps(detector, frame, top=5, camera_to_robot=T):   # T: 4×4 camera → robot base
        print(g.rank, g.score, g.pose_robot.position, g.pose_robot.approach, g.pose_robot.width)

A method that chooses its own approach gives its poses (``Detections.poses``); for a rectangle method the pose is
lifted from the rectangle and the depth map along the optical axis (Jiang 2011 §III,
:func:`grasplib.camera.rectangle_to_pose`). Poses are in the camera frame of :mod:`grasplib.camera` (OpenCV: ``+z``
forward, metres); ``camera_to_robot`` maps them to the robot's base frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import detectors
from . import rectangles as rect
from .camera import DepthMissingError, GripperPose, Intrinsics, rectangle_to_pose, rigid_transform
from .frame import Frame, FrameError


def frame_from_arrays(rgb: np.ndarray, depth: np.ndarray | None, K, background_rgb: np.ndarray | None = None,
                      background_depth: np.ndarray | None = None, depth_kind: str = "z",
                      name: str = "frame") -> Frame:
    """A :class:`~grasplib.frame.Frame` from a camera's arrays.

    ``rgb`` uint8 ``H×W×3`` (RGB order); ``depth`` metres ``H×W`` (0, negative or non-finite = no reading) or
    ``None``; ``K`` a ``3×3`` camera matrix or :class:`~grasplib.camera.Intrinsics`; an optional empty-scene
    ``background_rgb`` / ``background_depth`` of the same camera (methods that segment use it); ``depth_kind``
    ``"z"`` (along the optical axis, what depth cameras give) or ``"range"``. Raises ``ValueError`` saying which
    array is wrong.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8 H×W×3, got {rgb.dtype} {rgb.shape}")
    h, w = rgb.shape[:2]
    intr = K if isinstance(K, Intrinsics) else Intrinsics.from_matrix(K, w, h, "K")
    if (intr.width, intr.height) != (w, h):
        raise ValueError(f"the intrinsics are for {intr.width}×{intr.height} images, the rgb is {w}×{h}")

    def metres(d, what: str) -> np.ndarray | None:
        if d is None:
            return None
        d = np.asarray(d, dtype=np.float32)
        if d.shape != (h, w):
            raise ValueError(f"{what} has shape {d.shape}, the rgb {(h, w)}")
        d = np.where(np.isfinite(d) & (d > 0), d, np.nan).astype(np.float32)
        if not np.isfinite(d).any():
            raise ValueError(f"{what} has no valid reading (all zero, negative or non-finite)")
        if np.nanmedian(d) > 20.0:
            raise ValueError(f"{what}: median {np.nanmedian(d):.0f} looks like millimetres; give metres")
        return d

    background = None
    if background_rgb is not None or background_depth is not None:
        bg_rgb = np.zeros_like(rgb) if background_rgb is None else np.asarray(background_rgb)
        if bg_rgb.shape != rgb.shape or bg_rgb.dtype != np.uint8:
            raise ValueError(f"background_rgb must be uint8 {rgb.shape}, got {bg_rgb.dtype} {bg_rgb.shape}")
        background = Frame(rgb=bg_rgb, depth=metres(background_depth, "background_depth"), K=intr,
                           meta={"image_id": f"{name} background"}, depth_kind=depth_kind)
    return Frame(rgb=rgb, depth=metres(depth, "depth"), K=intr, background=background,
                 meta={"image_id": name}, depth_kind=depth_kind)


def load_detector(path: Path | str) -> detectors.Detector:
    """The trained detector saved in ``path`` (``evaluate --save-model``), of whichever method it holds."""
    return detectors.load(path)


@dataclass(frozen=True)
class Grasp:
    """One ranked grasp: ``rank`` (1 = best), ``score``, the image ``rectangle`` ``(4, 2)`` and, where the frame's
    depth allows, ``pose_camera`` and (given a camera → robot transform) ``pose_robot``; ``pose_problem`` says why
    a pose is missing (no depth, no valid reading inside the rectangle)."""

    rank: int
    score: float
    rectangle: np.ndarray
    pose_camera: GripperPose | None
    pose_robot: GripperPose | None = None
    pose_problem: str | None = None

    def to_dict(self) -> dict:
        x, y, th, w, h = rect.corners_to_centre(self.rectangle)[0]
        out = {"rank": self.rank, "score": round(float(self.score), 6),
               "corners": [[round(float(a), 3), round(float(b), 3)] for a, b in self.rectangle],
               "centre": {"x": round(float(x), 3), "y": round(float(y), 3),
                          "theta_deg": round(float(np.degrees(th)), 3), "w": round(float(w), 3),
                          "h": round(float(h), 3)},
               "pose_camera": self.pose_camera.to_dict() if self.pose_camera else None}
        if self.pose_robot is not None:
            out["pose_robot"] = self.pose_robot.to_dict()
        if self.pose_problem:
            out["pose_problem"] = self.pose_problem
        return out


def camera_poses(d: detectors.Detections, frame: Frame) -> list[tuple[GripperPose | None, str | None]]:
    """A camera-frame pose for each candidate of ``d``: the method's own (``d.poses``) or the rectangle lifted
    along the optical axis with the frame's depth; ``(None, why)`` where the frame gives no depth there."""
    if d.poses is not None:
        return [(p, None) for p in d.poses]
    if not frame.has_depth:
        return [(None, "the frame has no depth: a rectangle cannot be lifted to 3-D")] * len(d)
    z = frame.depth_as("z")
    out = []
    for c in d.corners:
        try:
            out.append((rectangle_to_pose(rect.corners_to_centre(c)[0], z, frame.K), None))
        except DepthMissingError as e:
            out.append((None, str(e) or "no valid depth inside the rectangle"))
    return out


def detect_grasps(detector: detectors.Detector, frame: Frame, top: int | None = 5,
                  camera_to_robot: np.ndarray | None = None) -> list[Grasp]:
    """The ``top`` best grasps of ``frame`` (all with ``None``), best first, with their poses in the camera frame
    and, given ``camera_to_robot`` (4×4 rigid, camera → robot base), in the robot frame.

    Raises :class:`~grasplib.frame.FrameError` when the method cannot use the frame (saying why), ``ValueError``
    for a transform that is not rigid.
    """
    T = None if camera_to_robot is None else rigid_transform(camera_to_robot, "camera_to_robot")
    reason = detector.skip_reason(frame)
    if reason:
        raise FrameError(f"{detector.name} cannot use frame {frame.name!r}: {reason}")
    d = detector.detect(frame)
    d = d if top is None else d[: max(0, int(top))]
    grasps = []
    for i, (pose, problem) in enumerate(camera_poses(d, frame)):
        grasps.append(Grasp(rank=i + 1, score=float(d.scores[i]), rectangle=d.corners[i], pose_camera=pose,
                            pose_robot=pose.transformed(T) if pose is not None and T is not None else None,
                            pose_problem=problem))
    return grasps
