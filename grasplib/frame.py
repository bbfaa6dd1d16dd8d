"""One RGB-D observation — what every detector sees, whether it came from Cornell, Jacquard or the simulator."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .camera import DEPTH_KINDS, Intrinsics, convert_depth


class FrameError(ValueError):
    """A frame a method cannot use — input data, not a bug: no depth for an RGB-D method, a depth map without one
    valid reading, nothing to segment. The message names the frame. The evaluation skips and lists such a frame as
    unreadable; any other exception raised by a detector is a bug and propagates with its traceback."""


@dataclass
class Frame:
    """An RGB-D frame with its labels.

    ``rgb`` uint8 ``H×W×3``; ``depth`` float32 metres ``H×W`` (NaN where missing) or ``None`` when the source has
    no depth; ``K`` the intrinsics; ``positives`` / ``negatives`` labelled rectangles as corners ``(N, 4, 2)``;
    ``grades`` optional per-positive grades (0/1/2, Le 2010); ``background`` an optional empty-scene ``Frame``;
    ``object_ids`` optional int32 ``H×W`` per-pixel object ids (0 = no object); ``meta`` free-form provenance
    (image id, object id and name, source file); ``depth_kind`` what the depth values measure
    (:data:`grasplib.camera.DEPTH_KINDS`): ``"z"`` along the optical axis (renders, point clouds), or ``"range"``
    from the camera centre (the Cornell ``d.tiff`` files of later work). :meth:`depth_as` converts.
    """

    rgb: np.ndarray
    depth: np.ndarray | None
    K: Intrinsics
    positives: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 2)))
    negatives: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 2)))
    grades: np.ndarray | None = None
    background: Frame | None = None
    object_ids: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    depth_kind: str = "z"

    def __post_init__(self) -> None:
        h, w = self.rgb.shape[:2]
        if self.depth_kind not in DEPTH_KINDS:
            raise ValueError(f"depth_kind must be one of {DEPTH_KINDS}, got {self.depth_kind!r}")
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3 or self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be uint8 H×W×3, got {self.rgb.dtype} {self.rgb.shape}")
        if self.depth is not None and self.depth.shape != (h, w):
            raise ValueError(f"depth shape {self.depth.shape} does not match rgb {(h, w)}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.rgb.shape[:2]

    @property
    def has_depth(self) -> bool:
        return self.depth is not None

    @property
    def name(self) -> str:
        return str(self.meta.get("image_id", "frame"))

    def depth_as(self, kind: str) -> np.ndarray | None:
        """The depth map as ``kind`` (``"z"`` or ``"range"``), converted with ``K`` when it is of the other kind;
        ``None`` without depth."""
        if self.depth is None:
            return None
        return convert_depth(self.depth, self.K, self.depth_kind, kind)
