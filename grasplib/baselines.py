"""Baseline detectors for the robot trials (issue #5): a random candidate, centroid + principal axis, and an oracle.

* ``random-candidate`` — the analogue of Zhang 2019's "No RF" column (Table 1, §4.2: "randomly choose one rectangle
  from our MIP algorithm output"): one rectangle drawn at random from the dataset's candidate sampler
  (:func:`grasplib.sim.labelling.sample_candidates`: antipodal pairs on depth edges plus random rectangles, issue
  #3), run on the frame's sensor depth and on the objects segmented by background subtraction — the ground-truth
  object ids are not used. :func:`sample_on_mask` is a simpler sampler kept for frames without depth edges.
* ``centroid-axis`` — the classic heuristic: the centroid of the largest segmented object, closing across its minor
  principal axis, opening as wide as the object there plus a margin.
* ``oracle`` — the best physics-labelled rectangle of the frame (highest grade, Le 2010's Bad / Good / Very Good),
  so that a trial's failure with it is an execution failure, not a perception one.

Segmentation (:func:`object_mask`) follows Zhang 2019 §3.1's depth background subtraction (Eq. 6): a pixel is an
object pixel when it is nearer than the empty-table background frame by more than a threshold; without a background
frame the frame's per-pixel object ids are used. Rectangles follow :mod:`grasplib.rectangles` (centre form
``(x, y, theta, w, h)``, ``theta`` of the closing direction, pixels).
"""

from __future__ import annotations

import cv2
import numpy as np

from . import rectangles as rect
from .detectors import Detections, Detector, register
from .frame import Frame, FrameError

# jaw size of a baseline rectangle relative to its opening (Zhang 2019 Alg. 2: height = 0.4 × width)
JAW_RATIO = 0.4
MIN_JAW_PX = 10.0


def _has_background_depth(frame: Frame) -> bool:
    return frame.background is not None and frame.background.depth is not None and frame.depth is not None


def has_object_mask(frame: Frame) -> bool:
    """Whether :func:`object_mask` can segment ``frame`` (a background depth frame and depth, or object ids)."""
    return _has_background_depth(frame) or frame.object_ids is not None


def object_mask(frame: Frame, threshold: float = 0.006, min_pixels: int = 30) -> np.ndarray:
    """Object pixels ``H×W`` bool of a frame (Zhang 2019 Eq. 6: depth background subtraction).

    With ``frame.background`` depth: pixels nearer than the background by more than ``threshold`` metres (both
    readings valid), cleaned by a 3×3 morphological opening. Otherwise ``frame.object_ids > 0``. Connected
    components smaller than ``min_pixels`` are dropped. Raises ``ValueError`` when the frame has neither.
    """
    if not has_object_mask(frame):
        raise FrameError(f"frame {frame.name!r} has neither a background depth frame nor object ids: "
                         "no object mask can be computed")
    if _has_background_depth(frame):
        bg, d = frame.background.depth, frame.depth
        with np.errstate(invalid="ignore"):
            mask = np.isfinite(bg) & np.isfinite(d) & (bg - d > threshold)
        mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0
    else:
        mask = frame.object_ids > 0
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_pixels
    return keep[labels]


def components(mask: np.ndarray) -> list[np.ndarray]:
    """Connected components of a mask as pixel arrays ``(K, 2)`` of ``(x, y)``, largest first (ties: by label)."""
    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    comps = []
    for k in range(1, n):
        ys, xs = np.nonzero(labels == k)
        comps.append(np.column_stack([xs, ys]).astype(float))
    return sorted(comps, key=lambda c: -len(c))


def extent_along(pixels: np.ndarray, centre: np.ndarray, theta: float, band: float = 2.5) -> float:
    """Extent (pixels) of ``pixels`` ``(K, 2)`` along direction ``theta`` through ``centre``, counting only pixels
    within ``band`` pixels of that line (the object's width where the gripper would close)."""
    u = np.array([np.cos(theta), np.sin(theta)])
    v = np.array([-np.sin(theta), np.cos(theta)])
    d = pixels - centre
    near = np.abs(d @ v) <= band
    if not near.any():
        return 0.0
    along = d[near] @ u
    return float(along.max() - along.min() + 1.0)


def opening_for(extent: float) -> tuple[float, float]:
    """Rectangle opening ``w`` and jaw ``h`` (pixels) for an object ``extent`` pixels wide: 25% + 8 px margin
    (room for the fingers on both sides), jaw ``0.4 w`` (Zhang Alg. 2), at least :data:`MIN_JAW_PX`."""
    w = 1.25 * extent + 8.0
    return w, max(JAW_RATIO * w, MIN_JAW_PX)


def sample_on_mask(mask: np.ndarray, rng: np.random.Generator, n: int = 20) -> np.ndarray:
    """The stand-in candidate sampler: ``n`` rectangles ``(n, 5)`` (centre form) on the object mask.

    Each centre is a mask pixel drawn uniformly, the angle uniform in ``[-pi/2, pi/2)``, the opening from the
    mask's extent along that angle through the centre (:func:`opening_for`). Empty ``(0, 5)`` for an empty mask.
    """
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return np.zeros((0, 5))
    pixels = np.column_stack([xs, ys]).astype(float)
    out = []
    for _ in range(n):
        c = pixels[rng.integers(len(pixels))]
        theta = float(rng.uniform(-np.pi / 2, np.pi / 2))
        w, h = opening_for(extent_along(pixels, c, theta))
        out.append([c[0], c[1], theta, w, h])
    return np.array(out)


class _Baseline(Detector):
    """Shared plumbing: nothing to learn (a baseline is fitted from the start), its parameters saved as the model
    file's metadata, so ``detect --model`` runs a baseline as it runs a trained method."""

    needs_depth = True
    needs_mask = True  # segments the objects (:func:`object_mask`)

    def __init__(self, seed: int = 0):
        super().__init__(seed)
        self.fitted = True

    def skip_reason(self, frame: Frame) -> str | None:
        reason = super().skip_reason(frame)
        if reason is None and self.needs_mask and not has_object_mask(frame):
            reason = "no object mask (method needs a background depth frame or object ids)"
        return reason

    def fit(self, frames: list[Frame]) -> _Baseline:
        """Nothing to learn; returns ``self``."""
        return self

    def params(self) -> dict:
        """The constructor keywords that reproduce this detector."""
        return {"seed": self.seed}

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        return {}, {"params": self.params()}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict) -> _Baseline:
        return cls(**meta.get("params", {}))


@register("random-candidate")
class RandomCandidate(_Baseline):
    """A random candidate of the dataset's sampler on the segmented objects (Zhang 2019 "No RF").

    ``seed`` seeds the draws; the generator of a frame is ``default_rng([seed,
    frame.meta["seed"]])`` so that a frame's answer does not depend on how many frames came before it. All
    candidates are returned in a random order (random scores); the first is the one a trial executes. When the
    sampler finds nothing (no depth), :func:`sample_on_mask` (``n`` rectangles) is used instead.
    """

    def __init__(self, seed: int = 0, n: int = 20):
        super().__init__(seed)
        self.n = int(n)

    def params(self) -> dict:
        return {"seed": self.seed, "n": self.n}

    def detect(self, frame: Frame) -> Detections:
        from .sim.labelling import CandidateConfig, sample_candidates

        rng = np.random.default_rng([self.seed, int(frame.meta.get("seed", 0))])
        mask = object_mask(frame)
        cands = np.zeros((0, 5))
        if frame.depth is not None:
            _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
            # the sampler deprojects: it needs depth along the axis, whatever kind the frame holds
            found = sample_candidates(frame.depth_as("z"), labels.astype(np.int32), frame.K, rng,
                                      CandidateConfig(min_pixels=30))
            cands = np.array([c["rect"] for c in found], float).reshape(-1, 5)
        if len(cands) == 0:
            cands = sample_on_mask(mask, rng, self.n)
        scores = rng.random(len(cands))
        order = np.argsort(-scores, kind="stable")
        corners = rect.centre_to_corners(cands[order]) if len(cands) else np.zeros((0, 4, 2))
        return Detections(corners=corners, scores=scores[order])


@register("centroid-axis")
class CentroidAxis(_Baseline):
    """Centroid + principal axis of the largest segmented object, closing across the minor axis; one rectangle
    per object, largest object first (score = its pixel count)."""

    def detect(self, frame: Frame) -> Detections:
        comps = components(object_mask(frame))
        rows, scores = [], []
        for pix in comps:
            c = pix.mean(axis=0)
            cov = np.cov((pix - c).T) if len(pix) > 2 else np.eye(2)
            evals, evecs = np.linalg.eigh(cov)
            minor = evecs[:, 0]  # smallest eigenvalue: the minor axis, the closing direction
            theta = float(rect.wrap_angle(np.arctan2(minor[1], minor[0])))
            w, h = opening_for(extent_along(pix, c, theta))
            rows.append([c[0], c[1], theta, w, h])
            scores.append(float(len(pix)))
        if not rows:
            return Detections.empty()
        return Detections(corners=rect.centre_to_corners(np.array(rows)), scores=np.array(scores))


@register("oracle")
class Oracle(_Baseline):
    """The frame's labelled positives, best grade first (ties keep the label order); score = grade. A frame
    without positives gives no detection."""

    needs_depth = needs_mask = False

    def detect(self, frame: Frame) -> Detections:
        pos = np.asarray(frame.positives, float).reshape(-1, 4, 2)
        if len(pos) == 0:
            return Detections.empty()
        grades = np.ones(len(pos)) if frame.grades is None else np.asarray(frame.grades, float)
        order = np.argsort(-grades, kind="stable")
        return Detections(corners=pos[order], scores=grades[order])
