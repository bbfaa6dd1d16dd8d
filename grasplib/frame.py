"""One RGB-D observation — what every detector sees, whether it came from Cornell, Jacquard or the simulator."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .camera import Intrinsics


@dataclass
class Frame:
    """An RGB-D frame with its labels.

    ``rgb`` uint8 ``H×W×3``; ``depth`` float32 metres ``H×W`` (NaN where missing) or ``None`` when the source has
    no depth; ``K`` the intrinsics; ``positives`` / ``negatives`` labelled rectangles as corners ``(N, 4, 2)``;
    ``grades`` optional per-positive grades (0/1/2, Le 2010); ``background`` an optional empty-scene ``Frame``;
    ``object_ids`` optional int32 ``H×W`` per-pixel object ids (0 = no object); ``meta`` free-form provenance
    (image id, object id and name, source file).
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

    def __post_init__(self) -> None:
        h, w = self.rgb.shape[:2]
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
