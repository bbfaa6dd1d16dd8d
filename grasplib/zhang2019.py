"""Zhang, Li, Feng, Yang 2019: segmentation, morphological candidates and a random forest, registered by name.

* ``zhang2019-rf``: Algorithm 1's segmentation, Algorithm 2's candidate rectangles, §3.3.1's 4,032 features and a
  scikit-learn random forest (§3.3.2: bootstrap, unlimited depth, no pruning, ``k = 52`` trees, scikit-learn's
  other defaults); the candidates ranked by the forest's positive-class probability (the fraction of trees voting
  positive: its fully grown trees have pure leaves, so this is the majority vote's margin).
* ``zhang2019-svm``: the same with a linear SVM (§3.3.2 compares a linear and an RBF SVM, equally accurate
  offline). Linear, because its detection is one dot product per candidate — the paper drops the SVMs for their
  detection time, which is an RBF kernel's cost, not a linear one's. ``kernel="rbf"`` is the other. The features
  are standardised on the training set first; candidates are ranked by the decision function (Platt's
  probability is a monotone function of it, so the order is the same).
* ``zhang2019-no-rf``: Table 1's "No RF": one of Algorithm 2's candidates taken at random, no classifier.
* ``zhang2019-rf-candidates``: ``zhang2019-rf`` also trained on its own labelled candidates (``candidate_training``
  below; a departure from the paper, chosen on development folds).

Algorithm 1 (:func:`object_mask`, :func:`objects`). A frame with an empty-scene depth frame (the simulated renders)
is segmented as §3.2.1 says: the background depth minus the depth, thresholded at ``background_depth_m`` (steps 1–2).
A frame without one (real Cornell) takes its mask from :func:`grasplib.segmentation.segment` — the support surface
fitted to its depth and the colour difference to the release's background image (``plane+colour``), or the surface
alone (``plane``) — and ``Detections.meta["segmentation"]`` names the source. Step 3: the mask is convolved with the
5 × 5 all-ones filter and kept where the sum reaches ``smooth_min`` of 25 (a majority: the paper does not say where
it thresholds the convolution), then components under ``min_area_px`` = 100 pixels are removed (area opening).
Step 4: Felzenszwalb–Huttenlocher segmentation of the RGB image with Eq. 6's masked weights
(:mod:`grasplib.graph_segmentation`; FH's ``sigma`` = 0.8, ``min_size`` = 100 — the area opening's size — and
``k`` = 5000, since the paper gives neither). ``k`` was chosen on the simulated training images, single objects
with their ids, by the number of segments per object alone (never a grasp metric): from 500 up it falls, and
beyond 5000 it barely does; what remains are objects whose parts differ in colour, which no ``k`` of that range
joins. The mask pixels of every segment, when there are at least ``min_area_px`` of
them, are one object. (Not "the segments that are mostly mask": where the mask runs over the object's silhouette
onto a uniform background, Eq. 6's weights there are near zero and FH joins the object to the background
segment, whose mask pixels are still the object.)

Algorithm 2 (:func:`candidate_parts`, :func:`candidates`). Per object: its convex hull (OpenCV), expanded by the
all-ones ``(2 r + 1)²`` filter (a dilation, ``r`` = ``expand_px`` = 10 pixels: room for a finger). The text subtracts
the expanded hull from the object, which leaves nothing; taken here: the region of interest is the expanded hull
minus the object. It is split into parts where a finger could fall: every concavity (a component of hull minus
object, opened by 3 × 3, of at least ``min_part_px`` pixels) and the outer ring (expanded hull minus hull) cut into
``sectors`` = 8 equal angular sectors about the object's centroid, the first centred on its major principal axis.
The ring is what a convex object has and nothing else — one ring, no pair — and its opposite sectors give the grasps
across the object at four orientations. Each pair of part centres is a rectangle (Alg. 2 step 5): centre the
midpoint, closing direction the line's, opening ``w`` the centres' distance, jaw ``h = 0.4 w``; a pair is kept only
when the line between the centres crosses the object (``require_crossing``: the paper's "antipodal-like" pairs close
on the object; a pair of neighbouring sectors closes on air). Rectangles follow :mod:`grasplib.rectangles`.

Training (§3.3.2): the features of each frame's labelled positive (1) and negative (0) rectangles — the simulated
dataset's positives are its Good and Very Good grades — and nothing else. The labels are hand-drawn rectangles,
while detection ranks Algorithm 2's, of another shape; ``candidate_training=True`` (off: not the paper's) also
trains on each training frame's own candidates, positive when they pass both the rectangle and the Cornell metric
against its labels, negative when they fail both. Frames without depth are skipped and
counted. The forest and the SVMs are saved as arrays (:mod:`grasplib.learn.classifiers`) and always predicted from
them, never from a pickle.

``Detections.meta["timing_ms"]`` holds each detection's parts: ``segmentation`` (Algorithm 1; also split into
``segmentation_mask``, steps 1–3, and ``segmentation_graph``, step 4), ``candidates`` (Algorithm 2), ``features``
and ``classification``.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from . import graph_segmentation as gs
from . import rectangles as rect
from . import segmentation
from .detectors import Detections, Detector, register
from .features import zhang as F
from .frame import Frame, FrameError
from .learn import classifiers

JAW_RATIO = 0.4  # Zhang 2019 §3.2.2: h = 0.4 w
PARTS = ("segmentation", "candidates", "features", "classification")
# the segmentation's two steps: the mask (Alg. 1 steps 1–3) and the graph segmentation (step 4)
SEGMENTATION_PARTS = ("segmentation_mask", "segmentation_graph")


@dataclass(frozen=True)
class ZhangConfig:
    """Every knob of the Zhang 2019 detectors (the module docstring says what each does and where it is from)."""

    background_depth_m: float = segmentation.DEFAULT.background_depth_m
    smooth_px: int = 5  # Alg. 1 step 3: the 5 × 5 all-ones convolution
    smooth_min: int = 13  # … kept where it sums to at least this (a majority of 25)
    min_area_px: int = 100  # … area opening: components under 100 px removed
    k: float = 5000.0  # FH's k (0–255 intensities), chosen on the simulated training images (docstring)
    sigma: float = 0.8  # FH's smoothing
    min_size: int = 100  # FH's minimum component size
    expand_px: int = 10  # Alg. 2: the hull's expansion
    sectors: int = 8  # the outer ring's parts
    min_part_px: int = 50  # smallest concavity kept as a part
    require_crossing: bool = True
    candidate_training: bool = False  # also train on labelled Algorithm 2 candidates (docstring; not the paper's)
    n_trees: int = 52  # §3.3.2: k = 52
    kernel: str = "linear"  # zhang2019-svm
    C: float = 1.0  # scikit-learn's default

    def to_dict(self) -> dict:
        return asdict(self)


# ------------------------------------------------------------------------------------------ Algorithm 1


def clean_mask(mask: np.ndarray, config: ZhangConfig) -> np.ndarray:
    """Algorithm 1 step 3: the 5 × 5 all-ones convolution thresholded at ``smooth_min``, then area opening."""
    k = int(config.smooth_px)
    votes = cv2.boxFilter(mask.astype(np.float32), -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)
    return segmentation.drop_small(votes >= config.smooth_min - 0.5, config.min_area_px)


def object_mask(frame: Frame, config: ZhangConfig) -> tuple[np.ndarray, str]:
    """Algorithm 1 steps 1–3: the cleaned object mask ``H×W`` bool and its source (module docstring)."""
    if segmentation.has_background_depth(frame):
        raw, source = segmentation.background_subtraction(frame, config.background_depth_m), "background-depth"
    else:
        seg = segmentation.segment(frame)
        raw, source = seg.mask, seg.source
    return clean_mask(raw, config), source


def objects(frame: Frame, mask: np.ndarray, config: ZhangConfig) -> list[np.ndarray]:
    """Algorithm 1 step 4: the objects' pixel masks ``H×W`` bool (largest first) from FH segmentation with Eq. 6's
    weights on ``mask``."""
    if not mask.any():
        return []
    labels = gs.segment_eq6(frame.rgb, mask, config.k, config.sigma, config.min_size)
    n = int(labels.max()) + 1
    inside = np.bincount(labels[mask], minlength=n)
    keep = np.nonzero(inside >= config.min_area_px)[0]
    return [(labels == j) & mask for j in sorted(keep, key=lambda j: (-inside[j], j))]


# ------------------------------------------------------------------------------------------ Algorithm 2


def candidate_parts(obj: np.ndarray, config: ZhangConfig) -> np.ndarray:
    """The centres ``(P, 2)`` ``(x, y)`` of one object's candidate parts (module docstring): its concavities,
    then the outer ring's sectors. Empty for an empty mask."""
    ys, xs = np.nonzero(obj)
    if len(xs) == 0:
        return np.zeros((0, 2))
    r = int(config.expand_px)
    pad = r + 2
    y0, x0 = ys.min() - pad, xs.min() - pad
    h, w = ys.max() - y0 + pad + 1, xs.max() - x0 + pad + 1
    local = np.zeros((h, w), np.uint8)
    local[ys - y0, xs - x0] = 1
    hull = np.zeros_like(local)
    cv2.fillConvexPoly(hull, cv2.convexHull(np.column_stack([xs - x0, ys - y0]).astype(np.int32)), 1)
    expanded = cv2.dilate(hull, np.ones((2 * r + 1, 2 * r + 1), np.uint8)) if r > 0 else hull
    centres = []
    concave = cv2.morphologyEx(hull & (1 - local), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, lab, stats, cents = cv2.connectedComponentsWithStats(concave, connectivity=8)
    for j in range(1, n):
        if stats[j, cv2.CC_STAT_AREA] >= config.min_part_px:
            centres.append(cents[j] + [x0, y0])
    ring = (expanded > 0) & (hull == 0)
    ry, rx = np.nonzero(ring)
    if len(rx):
        c = np.array([xs.mean(), ys.mean()]) - [x0, y0]
        d = np.column_stack([xs - x0, ys - y0]) - c
        evals, evecs = np.linalg.eigh(d.T @ d)
        major = np.arctan2(evecs[1, 1], evecs[0, 1])
        step = 2 * np.pi / config.sectors
        phi = np.arctan2(ry - c[1], rx - c[0]) - major
        sector = np.floor(((phi + step / 2) % (2 * np.pi)) / step).astype(int) % config.sectors
        for j in range(config.sectors):
            sel = sector == j
            if sel.any():
                centres.append(np.array([rx[sel].mean(), ry[sel].mean()]) + [x0, y0])
    return np.array(centres, float).reshape(-1, 2)


def pair_rectangles(centres: np.ndarray) -> np.ndarray:
    """Alg. 2 step 5: every pair ``i < j`` of part centres as a rectangle ``(M, 5)``: centre the midpoint, closing
    direction the line's angle, ``w`` the distance, ``h = 0.4 w``."""
    c = np.asarray(centres, float).reshape(-1, 2)
    i, j = np.triu_indices(len(c), k=1)
    d = c[j] - c[i]
    w = np.hypot(d[:, 0], d[:, 1])
    mid = 0.5 * (c[i] + c[j])
    theta = rect.wrap_angle(np.arctan2(d[:, 1], d[:, 0]))
    return np.column_stack([mid, theta, w, JAW_RATIO * w])


def crosses(obj: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Whether the closing line of each rectangle ``(M, 5)`` (between its two plate centres) meets a pixel of
    ``obj``, sampled every half pixel."""
    p = np.asarray(params, float).reshape(-1, 5)
    out = np.zeros(len(p), bool)
    h, w = obj.shape
    for m, (x, y, th, wd, _) in enumerate(p):
        t = np.linspace(-0.5, 0.5, max(2, int(2 * wd) + 1))
        px = np.rint(x + t * wd * np.cos(th)).astype(int)
        py = np.rint(y + t * wd * np.sin(th)).astype(int)
        ok = (px >= 0) & (px < w) & (py >= 0) & (py < h)
        out[m] = bool(obj[py[ok], px[ok]].any())
    return out


def candidates(obj: np.ndarray, config: ZhangConfig) -> np.ndarray:
    """Algorithm 2 for one object: its candidate rectangles ``(M, 5)`` (centre form, pixels)."""
    rects = pair_rectangles(candidate_parts(obj, config))
    rects = rects[rects[:, 3] >= 2.0]  # two parts on one spot give no opening
    if config.require_crossing and len(rects):
        rects = rects[crosses(obj, rects)]
    return rects


# ------------------------------------------------------------------------------------------ detectors


class Zhang2019(Detector):
    """Shared pipeline of the three registered variants; a subclass sets :attr:`classifier`."""

    needs_depth = True
    classifier = "rf"

    def __init__(self, seed: int = 0, **config):
        super().__init__(seed)
        self.config = ZhangConfig(**config)
        self.model: dict[str, np.ndarray] = {}

    @classmethod
    def quick_config(cls) -> dict:
        return {"n_trees": 8}

    def skip_reason(self, frame: Frame) -> str | None:
        reason = super().skip_reason(frame)
        if reason is None and not segmentation.has_background_depth(frame):
            reason = segmentation.skip_reason(frame)
        return reason

    # ------------------------------------------------------------ the pipeline
    def proposals(self, frame: Frame) -> tuple[np.ndarray, str, dict]:
        """Algorithms 1 and 2 on ``frame``: candidates ``(N, 5)``, the mask's source and the two parts' times."""
        if frame.depth is None:
            raise FrameError(f"frame {frame.name!r}: no depth (Zhang 2019 needs depth)")
        t0 = time.perf_counter()
        mask, source = object_mask(frame, self.config)
        tm = time.perf_counter()
        objs = objects(frame, mask, self.config)
        t1 = time.perf_counter()
        rects = [candidates(o, self.config) for o in objs]
        cands = np.concatenate(rects) if rects else np.zeros((0, 5))
        t2 = time.perf_counter()
        return cands, source, {"segmentation": 1e3 * (t1 - t0), "candidates": 1e3 * (t2 - t1),
                               "segmentation_mask": 1e3 * (tm - t0), "segmentation_graph": 1e3 * (t1 - tm)}

    def score(self, X: np.ndarray) -> np.ndarray:
        """The classifier's score of feature rows ``X`` ``(N, 4032)``, higher is better."""
        raise NotImplementedError

    def detect(self, frame: Frame) -> Detections:
        """Algorithm 2's candidates of ``frame`` ranked by the classifier, best first (module docstring)."""
        self._require_fitted()
        cands, source, timing = self.proposals(frame)
        t0 = time.perf_counter()
        X = F.frame_features(frame, cands)
        t1 = time.perf_counter()
        scores = self.score(X) if len(cands) else np.zeros(0)
        t2 = time.perf_counter()
        timing.update(features=1e3 * (t1 - t0), classification=1e3 * (t2 - t1))
        det = Detections.ranked(rect.centre_to_corners(cands) if len(cands) else np.zeros((0, 4, 2)), scores)
        det.meta = {"segmentation": source, "candidates": len(cands),
                    "timing_ms": {k: round(timing[k], 3) for k in PARTS + SEGMENTATION_PARTS}}
        return det

    # ------------------------------------------------------------ training
    def training_set(self, frames: list[Frame]) -> tuple[np.ndarray, np.ndarray]:
        """Features ``(N, 4032)`` and labels ``(N,)`` (1 positive, 0 negative) of the frames' labelled rectangles;
        frames without depth are skipped and counted in :attr:`summary`."""
        X, y, skipped = [], [], 0
        for f in frames:
            if f.depth is None:
                skipped += 1
                continue
            pos = rect.corners_to_centre(f.positives) if len(f.positives) else np.zeros((0, 5))
            neg = rect.corners_to_centre(f.negatives) if len(f.negatives) else np.zeros((0, 5))
            if self.config.candidate_training and len(f.positives):
                more_pos, more_neg = self.labelled_candidates(f)
                pos, neg = np.concatenate([pos, more_pos]), np.concatenate([neg, more_neg])
            params = np.concatenate([pos, neg])
            if len(params) == 0:
                continue
            X.append(F.frame_features(f, params))
            y.append(np.r_[np.ones(len(pos)), np.zeros(len(neg))])
        X = np.concatenate(X) if X else np.zeros((0, F.N_FEATURES), np.float32)
        y = np.concatenate(y).astype(np.int64) if y else np.zeros(0, np.int64)
        self.summary = {"frames": len(frames), "frames_without_depth": skipped, "positives": int(y.sum()),
                        "negatives": int(len(y) - y.sum())}
        if len(np.unique(y)) < 2:
            raise ValueError(f"{self.name}: training needs labelled positive and negative rectangles on frames with "
                             f"depth; got {self.summary['positives']} positives and {self.summary['negatives']} "
                             f"negatives on {len(frames) - skipped} of {len(frames)} frames")
        return X, y

    def labelled_candidates(self, frame: Frame) -> tuple[np.ndarray, np.ndarray]:
        """A training frame's Algorithm 2 candidates ``(N, 5)`` that pass both the rectangle and the Cornell metric
        against its positives, and those that fail both (the rest are ambiguous and left out)."""
        from . import metrics

        try:
            cands = self.proposals(frame)[0]
        except FrameError:
            return np.zeros((0, 5)), np.zeros((0, 5))
        corners = rect.centre_to_corners(cands) if len(cands) else np.zeros((0, 4, 2))
        ok_r = np.array([metrics.rectangle_metric(c, frame.positives) for c in corners], bool)
        ok_c = np.array([metrics.cornell_metric(c, frame.positives) for c in corners], bool)
        return cands[ok_r & ok_c], cands[~ok_r & ~ok_c]

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        return dict(self.model), {"config": self.config.to_dict(), "seed": self.seed, "summary": self.summary}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict) -> Zhang2019:
        det = cls(seed=meta.get("seed", 0), **meta["config"])
        det.model = {k: np.asarray(v) for k, v in arrays.items()}
        det.summary = meta.get("summary", {})
        det.fitted = True
        return det


@register("zhang2019-rf")
class Zhang2019RF(Zhang2019):
    """Candidates ranked by a random forest's positive-class probability (Zhang 2019, "With RF")."""

    def fit(self, frames: list[Frame]) -> Zhang2019RF:
        from sklearn.ensemble import RandomForestClassifier

        X, y = self.training_set(frames)
        rf = RandomForestClassifier(n_estimators=self.config.n_trees, bootstrap=True, max_depth=None,
                                    random_state=self.seed, n_jobs=1).fit(X, y)
        self.model = classifiers.forest_arrays(rf)
        self.summary["nodes"] = int(len(self.model["left"]))
        self.fitted = True
        return self

    def score(self, X: np.ndarray) -> np.ndarray:
        return classifiers.forest_proba(self.model, X)


@register("zhang2019-rf-candidates")
class Zhang2019RFCandidates(Zhang2019RF):
    """``zhang2019-rf`` trained on its own candidates too (``candidate_training``, not the paper's): chosen on the
    development folds inside the real Cornell training folds (``evaluate … --inner 3``), never on a held-out
    image; the figures are in ``data/results``."""

    def __init__(self, seed: int = 0, **config):
        super().__init__(seed, **{"candidate_training": True, **config})


@register("zhang2019-svm")
class Zhang2019SVM(Zhang2019):
    """Candidates ranked by an SVM's decision function (linear by default; ``kernel="rbf"``)."""

    classifier = "svm"

    def fit(self, frames: list[Frame]) -> Zhang2019SVM:
        from sklearn.svm import SVC

        if self.config.kernel not in ("linear", "rbf"):
            raise ValueError(f"{self.name}: kernel {self.config.kernel!r}; known: 'linear', 'rbf'")
        X, y = self.training_set(frames)
        mu = X.mean(axis=0, dtype=np.float64)
        sd = X.std(axis=0, dtype=np.float64)
        sd[sd == 0] = 1.0
        svm = SVC(kernel=self.config.kernel, C=self.config.C, gamma="scale").fit((X - mu) / sd, y)
        self.model = {**classifiers.svm_arrays(svm), "mu": mu, "sd": sd}
        self.summary["support_vectors"] = int(svm.support_vectors_.shape[0])
        self.fitted = True
        return self

    def score(self, X: np.ndarray) -> np.ndarray:
        return classifiers.svm_decision(self.model, (np.asarray(X, float) - self.model["mu"]) / self.model["sd"])


@register("zhang2019-no-rf")
class Zhang2019NoRF(Zhang2019):
    """Table 1's "No RF": Algorithm 2's candidates in a random order, the first taken; nothing is learnt.

    The generator of a frame is ``default_rng([seed, frame.meta["seed"], crc32(frame name)])``, so a frame's draw
    does not depend on the frames before it.
    """

    classifier = "none"

    def __init__(self, seed: int = 0, **config):
        super().__init__(seed, **config)
        self.fitted = True

    @classmethod
    def quick_config(cls) -> dict:
        return {}

    def fit(self, frames: list[Frame]) -> Zhang2019NoRF:
        """Nothing to learn; returns ``self``."""
        return self

    def detect(self, frame: Frame) -> Detections:
        cands, source, timing = self.proposals(frame)
        key = [self.seed, int(frame.meta.get("seed", 0)), zlib.crc32(frame.name.encode())]
        scores = np.random.default_rng(key).random(len(cands))
        det = Detections.ranked(rect.centre_to_corners(cands) if len(cands) else np.zeros((0, 4, 2)), scores)
        det.meta = {"segmentation": source, "candidates": len(cands),
                    "timing_ms": {k: round(timing.get(k, 0.0), 3) for k in PARTS + SEGMENTATION_PARTS}}
        return det


# ------------------------------------------------------------------------------------------ §3.3.2 offline


def classified_right(det: Zhang2019, frames: list[Frame]) -> tuple[int, int]:
    """§3.3.2's offline test: how many of the labelled rectangles of ``frames`` (those with depth) ``det``
    classifies right, and how many there are. Positive when the forest's probability exceeds 0.5 (its
    ``predict``) or the SVM's decision function is positive."""
    X, y = det.training_set(frames)
    s = det.score(X)
    predicted = s > (0.5 if det.classifier == "rf" else 0.0)
    return int(np.count_nonzero(predicted == (y == 1))), len(y)


def offline_crossval(root, split_file, variants: dict[str, tuple[str, dict]] | None = None,
                     seed: int = 0) -> dict:
    """§3.3.2 and Fig. 8 on the labelled rectangles of a Cornell folder, fold by fold of ``split_file``: each
    variant (a registered name and its constructor keywords) trained on the other folds' labels, its accuracy
    the share of the held-out folds' labelled rectangles classified right (not a detection: no candidates)."""
    from . import detectors, evaluate, paths
    from .datasets import splits

    if variants is None:  # Fig. 8's number of trees, and the two SVMs of §3.3.2
        variants = {f"zhang2019-rf (k={k})": ("zhang2019-rf", {"n_trees": k}) for k in (2, 10, 26, 52, 110)}
        variants.update({"zhang2019-svm (linear)": ("zhang2019-svm", {"kernel": "linear"}),
                         "zhang2019-svm (rbf)": ("zhang2019-svm", {"kernel": "rbf"})})
    folds, _ = splits.read_splits(split_file)
    frames = {f.meta["image_id"]: f for f in evaluate.read_folder(root)}
    out = {"root": paths.relative(root), "split": paths.relative(split_file), "seed": seed, "variants": {}}
    for label, (name, config) in variants.items():
        right = total = 0
        for train_ids, test_ids in folds:
            det = detectors.create(name, seed=seed, **config).fit([frames[int(i)] for i in train_ids])
            r, n = classified_right(det, [frames[int(i)] for i in test_ids])
            right, total = right + r, total + n
        out["variants"][label] = {"right": right, "rectangles": total, "accuracy": round(right / total, 4)}
    return out
