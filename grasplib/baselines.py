"""Baseline detectors: a random candidate, centroid + principal axis, and an oracle.

* ``random-candidate`` — the analogue of Zhang 2019's "No RF" column (Table 1, §4.2: "randomly choose one rectangle
  from our MIP algorithm output"): one rectangle drawn at random from the dataset's candidate sampler (antipodal
  pairs on depth edges plus random rectangles), run on the frame's sensor depth and on the segmented objects (a
  render's ground-truth object ids only when it has no empty-scene depth frame). :func:`sample_on_mask` is a simpler
  sampler for frames without depth (or without depth edges).
* ``centroid-axis`` — the classic heuristic: the centroid of the largest segmented object, closing across its minor
  principal axis, opening as wide as the object there plus a margin.
* ``oracle`` — the best physics-labelled rectangle of the frame (highest grade, Le 2010's Bad / Good / Very Good),
  so that a trial's failure with it is an execution failure, not a perception one.

The objects come from :func:`grasplib.segmentation.segment`: depth background subtraction (Zhang 2019 Eq. 6) on
the simulated renders, the support surface fitted to the depth and the colour difference to the empty-scene image
on the real Cornell images; the source a frame's mask came from is ``Detections.meta["segmentation"]``.
Rectangles follow :mod:`grasplib.rectangles` (centre form ``(x, y, theta, w, h)``, ``theta`` of the closing
direction, pixels).
"""

from __future__ import annotations

import cv2
import numpy as np

from . import rectangles as rect
from . import segmentation
from .detectors import Detections, Detector, register
from .frame import Frame
from .segmentation import components, extent_along, object_mask  # noqa: F401 — object_mask: the trials' tests

# jaw size of a baseline rectangle relative to its opening (Zhang 2019 Alg. 2: height = 0.4 × width)
JAW_RATIO = 0.4
MIN_JAW_PX = 10.0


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

    needs_mask = True  # segments the objects (:func:`grasplib.segmentation.segment`)

    def __init__(self, seed: int = 0):
        super().__init__(seed)
        self.fitted = True

    def skip_reason(self, frame: Frame) -> str | None:
        reason = super().skip_reason(frame)
        if reason is None and self.needs_mask:
            reason = segmentation.skip_reason(frame)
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
    sampler finds nothing (no depth, or no depth edge), :func:`sample_on_mask` (``n`` rectangles) is used instead.
    """

    def __init__(self, seed: int = 0, n: int = 20):
        super().__init__(seed)
        self.n = int(n)

    def params(self) -> dict:
        return {"seed": self.seed, "n": self.n}

    def detect(self, frame: Frame) -> Detections:
        from .candidates import CandidateConfig, sample_candidates

        rng = np.random.default_rng([self.seed, int(frame.meta.get("seed", 0))])
        seg = segmentation.segment(frame)
        mask = seg.mask
        cands = np.zeros((0, 5))
        if frame.depth is not None:
            _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
            # the sampler deprojects: it needs depth along the axis, whatever kind the frame holds
            found = sample_candidates(frame.depth_as("z"), labels.astype(np.int32), frame.K, rng,
                                      CandidateConfig(min_pixels=30))
            cands = np.array([c["rect"] for c in found], float).reshape(-1, 5)
            # an object segmented by colour where the depth has no reading gives the sampler nothing to measure
            cands = cands[np.isfinite(cands).all(axis=1)]
        if len(cands) == 0:
            cands = sample_on_mask(mask, rng, self.n)
        scores = rng.random(len(cands))
        order = np.argsort(-scores, kind="stable")
        corners = rect.centre_to_corners(cands[order]) if len(cands) else np.zeros((0, 4, 2))
        return Detections(corners=corners, scores=scores[order], meta={"segmentation": seg.source})


@register("centroid-axis")
class CentroidAxis(_Baseline):
    """Centroid + principal axis of the largest segmented object, closing across the minor axis; one rectangle
    per object, largest object first (score = its pixel count)."""

    def detect(self, frame: Frame) -> Detections:
        seg = segmentation.segment(frame)
        comps = components(seg.mask)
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
        meta = {"segmentation": seg.source}
        if not rows:
            return Detections(corners=np.zeros((0, 4, 2)), scores=np.zeros(0), meta=meta)
        return Detections(corners=rect.centre_to_corners(np.array(rows)), scores=np.array(scores), meta=meta)


@register("oracle")
class Oracle(_Baseline):
    """The frame's labelled positives, best grade first (ties keep the label order); score = grade. A frame
    without positives gives no detection."""

    needs_mask = False

    def skip_reason(self, frame: Frame) -> str | None:
        if len(frame.positives) == 0:
            return "no labelled positive (the oracle answers with the frame's own labels)"
        return super().skip_reason(frame)

    def detect(self, frame: Frame) -> Detections:
        pos = np.asarray(frame.positives, float).reshape(-1, 4, 2)
        if len(pos) == 0:
            return Detections.empty()
        grades = np.ones(len(pos)) if frame.grades is None else np.asarray(frame.grades, float)
        order = np.argsort(-grades, kind="stable")
        return Detections(corners=pos[order], scores=grades[order])
