"""Jiang, Moseson, Saxena 2011: the one-step and two-step grasping-rectangle detectors (§IV), registered by name.

* ``jiang2011-one-step-rgb``: a linear SVM-rank model on the 255 spatial-histogram RGB features drives the exact
  fast search (§IV-D, IV-E) over 12 orientations (15° steps, §IV-G); its best rectangle is the answer.
* ``jiang2011-two-step-rgb``: the same first step returns the top ``T = 100`` distinct rectangles, which a second
  SVM-rank model on the 522 advanced RGB features re-ranks (§IV-F, IV-G).
* ``jiang2011-two-step-rgbd``: both steps also see depth — first step on ``2 × 255`` features (the bank on RGB and
  on relative depth), second on ``2 × 522`` (see :mod:`grasplib.features.jiang`).

Protocol choices (each stated in the model file's metadata):

* **Reduced grid.** Features and search run on the frame downsampled by ``scale`` (default 6: 640×480 → 106×80,
  rotated canvases of at most 133×133); rectangles are mapped back to full resolution.
* **Metric sizes** (``metric_sizes``, default on). The model records its training frames' resolution at the scene,
  ``pixels_per_metre`` (``K.fx / median z`` of each frame's depth, median over the training frames), and each frame,
  in training and at test, is downsampled by the integer nearest ``scale × frame / model`` pixels per metre (at
  least 1; :func:`grasplib.features.jiang.grid_scale`). So the grid, its features and the searched sizes (in grid
  pixels) mean the same metres on any camera: a model trained on 640×480 Cornell images searches a 1024×1024
  Jacquard view, nearly twice as many pixels per metre, at a factor of 11 instead of 6. A frame without depth (an
  RGB variant on an image without one) keeps ``scale``, and so does every frame of a model trained without depth
  or with ``metric_sizes=False``; a model file older than the knob has pixel-sized rectangles and keeps them.
* **Rectangle size.** Counts favour large rectangles, so the search is limited to the sizes of the training
  labels: opening width ``n`` and jaw size ``m`` between the 5 % and 95 % quantiles of the training positives
  (the gripper's opening limits of §IV-D, learnt from the labels; ``size_quantiles``), and for two-step RGB-D
  between the 10 % and 90 % quantiles. That prior was chosen on the development folds of the real Cornell images
  (object-wise 3-fold inside each training fold, never a held-out image; training seeds 0, 1, 2): 131.3 ± 4.0 of
  196 correct at the top by the rectangle metric and 155.7 ± 2.3 by the Cornell metric, against 125.0 ± 6.6 and
  141.3 ± 1.5 with 5–95 %, higher by both in every seed. Two-step RGB's 189 and 210 of 340 against 184 and 210
  (seed 0) is within the training's own randomness, so the RGB variants keep 5–95 %, as does the simulated
  dataset (:meth:`Jiang2011.dataset_config`). Within those limits the size preference is
  learnt: every pixel carries exactly one bin of each filter, so a per-pixel constant (a "−b per pixel" bias) lies
  in the span of the count features and SVM-rank fits it from rectangles of different sizes — hence the jittered
  negatives below, which include shrunk and enlarged copies of the positives.
* **Hand opening limits** (``opening_metres``, opt-in, default ``None``). A pair ``(lo, hi)`` in metres — what
  the parallel gripper can open to — replaces the label quantiles for the opening width ``n``: ``n`` runs from
  ``⌈lo · g⌉`` to ``⌊hi · g⌋`` grid pixels, ``g = pixels_per_metre / scale`` the model's grid resolution, so the
  same metres are searched on every camera; the jaw size ``m`` keeps its quantiles. The search needs ``n ≥ 3``
  (three strips), so an opening below three grid pixels (about 4 cm on the Cornell grid) is never searched,
  whatever ``lo``. It needs metric sizes: a model without ``pixels_per_metre`` (trained without depth or with
  ``metric_sizes=False``) refuses it.
* **Training data per image (first step).** Grades: labelled positives ``1`` (``1 + grade`` when the frame has
  grades), labelled negatives ``0``; plus ``random_negatives`` random rectangles (uniform centre, one of the 12
  angles, the size of a random positive × U(0.7, 1.4)) and ``jitter_negatives`` copies of positives shifted,
  rotated by 45–90° or rescaled (×0.4 or ×2.2), each kept only if it fails *both* the rectangle metric and the
  Cornell metric against every positive of the image.
* **Hard-example mining (first step).** The trained first step is run on each training image; of its top ``T``
  rectangles ``mined_per_image`` are sampled: those passing both metrics join the training set with grade 1,
  those failing Jiang's rectangle metric with grade 0 (the rest, passing the rectangle metric but not the Cornell
  metric, are ambiguous and not used); the model is refit. Mining by Jiang's metric, rather than dropping
  candidates that fail only it, teaches the first step that rectangles with jaws too long for the labels are
  wrong (on a development split of the simulated training objects, object-wise 3-fold, two-step RGB-D: top-1
  rectangle metric 59.4 % → 64.9 %, better in every fold, Cornell metric 69.0 % → 69.9 %). ``mining_rounds``
  (default 2) rounds. Without it the model separates the labels from random rectangles well but the search,
  which maximises over all rectangles, finds high-scoring false ones (on a 35/14-image trial split of folder 01,
  one-step RGB went from 7 % to 43 % by the rectangle metric).
* **Second step training.** One more mining pass with the final first step gives the candidates the second step
  will see: those passing both metrics get grade 1, failing the rectangle metric grade 0; the labelled positives
  get grade 2 and the labelled and sampled negatives grade 0.
* **Labels at angles between the 15° steps** are featurised at the nearest of the 12 orientations (≤ 7.5° off).
* Features are divided by their standard deviation on the training rectangles before SVM-rank (an exact rescaling
  of the per-pixel scores); ``C`` is chosen by grouped 3-fold cross-validation over the training images.
* **Depth kind.** An RGB-D model records whether its training depth was range (the Cornell ``d.tiff`` files) or z
  along the axis (point clouds, renders) and converts a frame of the other kind before its features
  (``Frame.depth_as``): the absolute depth statistics differ by about 1 % at the objects, enough to change the top
  rectangle of most real images (notebook 04 counts them).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from . import metrics, models
from . import rectangles as rect
from .detectors import Detections, Detector, register
from .features import jiang as J
from .frame import Frame, FrameError
from .learn.svm_rank import SVMRank, select_C
from .search import max_sum_rectangles

# Jiang 2011's published numbers (Tables I and II) are in grasplib.papers.


def outside_penalty(F: np.ndarray, valid: np.ndarray, n_max: int, m_max: int) -> float:
    """Score given to canvas pixels outside the image: ``1 + 2·n_max·m_max·max|F_valid|``.

    A rectangle holding one such pixel then scores below ``−n_max·m_max·max|F_valid|``, the lowest score of any
    rectangle inside the image, so the search never prefers it, and a cut at half the penalty removes exactly
    the rectangles that leave the image. (Kept small, unlike an arbitrary 1e6, so that the search's cumulative
    sums keep their precision.)
    """
    vmax = float(np.abs(F[:, valid]).max()) if valid.any() else 1.0
    return 1.0 + 2.0 * n_max * m_max * vmax


@dataclass(frozen=True)
class JiangConfig:
    """Every knob of the Jiang 2011 detectors (see the module docstring for what each does)."""

    scale: int = 6
    n_orientations: int = 12
    top: int = 100
    suppress: float = 0.5
    Cs: tuple[float, ...] = (1e-5, 1e-4, 1e-3, 1e-2)
    cv_folds: int = 3
    random_negatives: int = 20
    jitter_negatives: int = 10
    mined_per_image: int = 30
    mining_rounds: int = 2
    edge_pixels: int = 1000
    edge_views: int = 3
    size_quantiles: tuple[float, float] = (0.05, 0.95)  # two-step RGB-D: 10–90 % (see the module docstring)
    max_pairs_per_group: int = 400
    seed: int = 0
    metric_sizes: bool = True
    opening_metres: tuple[float, float] | None = None  # the hand's opening limits (m) instead of the quantiles

    def __post_init__(self):
        if self.opening_metres is not None:
            lo, hi = (float(v) for v in self.opening_metres)  # a JSON list from --config as well as a tuple
            if not 0 < lo <= hi:
                raise ValueError(f"opening_metres must be (lo, hi) metres with 0 < lo <= hi, got {self.opening_metres}")
            object.__setattr__(self, "opening_metres", (lo, hi))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["Cs"], d["size_quantiles"] = list(self.Cs), list(self.size_quantiles)
        if self.opening_metres is None:
            del d["opening_metres"]  # a model without the knob is written as before it
        else:
            d["opening_metres"] = list(self.opening_metres)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> JiangConfig:
        d = dict(d)
        d["Cs"], d["size_quantiles"] = tuple(d["Cs"]), tuple(d["size_quantiles"])
        d.setdefault("metric_sizes", False)  # a model file older than the knob: its sizes are pixels
        if d.get("opening_metres") is not None:
            d["opening_metres"] = tuple(d["opening_metres"])
        return cls(**d)


@dataclass
class _Candidates:
    """First-step output of one frame: boxes ``(K, 4)`` in their canvas, orientation index ``(K,)``, scores."""

    boxes: np.ndarray
    orient: np.ndarray
    scores: np.ndarray
    bins: dict = field(default_factory=dict)
    base: dict = field(default_factory=dict)


def _both_fail(corners: np.ndarray, positives: np.ndarray) -> bool:
    return not (metrics.rectangle_metric(corners, positives) or metrics.cornell_metric(corners, positives))


def _both_pass(corners: np.ndarray, positives: np.ndarray) -> bool:
    return metrics.rectangle_metric(corners, positives) and metrics.cornell_metric(corners, positives)


class Jiang2011(Detector):
    """Base class of the three registered variants; ``use_depth`` and ``two_step`` set by the subclasses."""

    name = "jiang2011"
    use_depth = False
    two_step = False
    defaults: dict = {}  # the variant's own defaults over JiangConfig's

    def __init__(self, **config):
        self.config = JiangConfig(**{**self.defaults, **config})
        super().__init__(self.config.seed)
        # what the training depth measured ("z" or "range"); frames of the other kind are converted to it
        self.depth_kind: str | None = None
        # the training frames' median resolution at the scene (px/m); None: rectangle sizes are pixels
        self.pixels_per_metre: float | None = None

    @property
    def needs_depth(self) -> bool:
        return self.use_depth

    @classmethod
    def quick_config(cls) -> dict:
        return {"mining_rounds": 1, "Cs": (1e-4, 1e-3), "random_negatives": 10, "jitter_negatives": 5,
                "mined_per_image": 15, "top": 30}

    @classmethod
    def dataset_config(cls, dataset: str) -> dict:
        """On the simulated dataset every variant keeps the wide 5–95 % size prior (two-step RGB-D's own default,
        10–90 %, was chosen on the real images' human labels): its physics labels span an object plus the
        labeller's margins and vary more in size, and on its development split a tighter prior (20–80 %) lost
        accuracy (notebook 04). Its committed results and model were made with it, and with rectangle sizes in
        pixels (``metric_sizes=False``): its renders come from one camera model, so metric sizes would change them
        only by rounding each frame's factor, and they are kept so until the simulated tables, the learning curve
        and the sim-trained model are remade together."""
        super().dataset_config(dataset)
        return {"size_quantiles": (0.05, 0.95), "metric_sizes": False} if dataset == "sim" else {}

    # ---------------------------------------------------------------- features
    def grid_scale(self, frame: Frame) -> int:
        """The frame's downsampling factor: ``scale``, or with metric sizes the one that gives its grid the
        model's resolution in pixels per metre (module docstring, "Metric sizes")."""
        if self.pixels_per_metre is None:
            return self.config.scale
        return J.grid_scale(self.config.scale, J.pixels_per_metre(frame), self.pixels_per_metre)

    def opening_range(self) -> tuple[int, int]:
        """The opening widths ``n`` (grid pixels) of the hand limits ``opening_metres`` at the model's grid
        resolution ``pixels_per_metre / scale`` (module docstring, "Hand opening limits")."""
        if self.config.opening_metres is None:
            raise ValueError(f"{self.name}: no opening_metres configured")
        if self.pixels_per_metre is None:
            raise ValueError(f"{self.name}: opening_metres needs metric sizes (training depth and "
                             "metric_sizes=True), but the model's rectangle sizes are pixels")
        lo, hi = self.config.opening_metres
        g = self.pixels_per_metre / self.config.scale
        n_lo = max(3, int(np.ceil(lo * g - 1e-9)))
        return n_lo, max(n_lo, int(np.floor(hi * g + 1e-9)))

    def _prepare(self, frame: Frame) -> J.Prepared:
        scale = self.grid_scale(frame)
        if self.use_depth and frame.has_depth and self.depth_kind not in (None, frame.depth_kind):
            # the depth as the model was trained on it (a z render for a model of range d.tiff files, or back)
            frame = replace(frame, depth=frame.depth_as(self.depth_kind), depth_kind=self.depth_kind)
        return J.prepare(frame, scale, self.use_depth)

    def _thetas(self) -> np.ndarray:
        return J.orientations(self.config.n_orientations)

    def _training_rectangles(self, frame: Frame, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dict]:
        """Labelled and sampled rectangles of one training frame: centre form ``(N, 5)``, grades ``(N,)``, counts."""
        cfg = self.config
        pos = frame.positives
        pos_c = rect.corners_to_centre(pos)
        grades = np.ones(len(pos)) if frame.grades is None else 1.0 + np.asarray(frame.grades, float)
        rects = [pos_c, rect.corners_to_centre(frame.negatives) if len(frame.negatives) else np.zeros((0, 5))]
        ys = [grades, np.zeros(len(frame.negatives))]
        h, w = frame.shape
        thetas = self._thetas()
        extra, tried = [], 0
        while len(extra) < cfg.random_negatives and tried < 5 * cfg.random_negatives:
            tried += 1
            k = rng.integers(len(pos_c))
            s = rng.uniform(0.7, 1.4)
            cand = np.array([rng.uniform(0, w), rng.uniform(0, h), thetas[rng.integers(len(thetas))],
                             pos_c[k, 3] * s, pos_c[k, 4] * s])
            if _both_fail(rect.centre_to_corners(cand)[0], pos):
                extra.append(cand)
        n_random = len(extra)
        tried = 0
        while len(extra) - n_random < cfg.jitter_negatives and tried < 5 * cfg.jitter_negatives:
            tried += 1
            cand = pos_c[rng.integers(len(pos_c))].copy()
            kind = rng.integers(3)
            if kind == 0:
                a = rng.uniform(0, 2 * np.pi)
                d = rng.uniform(0.6, 1.5) * max(cand[3], cand[4])
                cand[:2] += d * np.array([np.cos(a), np.sin(a)])
            elif kind == 1:
                cand[2] = rect.wrap_angle(cand[2] + rng.choice([-1, 1]) * np.radians(rng.uniform(45, 90)))
            else:
                f = rng.choice([0.4, 2.2])
                cand[3] *= f
                cand[4] *= f
            if _both_fail(rect.centre_to_corners(cand)[0], pos):
                extra.append(cand)
        rects.append(np.array(extra).reshape(-1, 5))
        ys.append(np.zeros(len(extra)))
        return np.concatenate(rects), np.concatenate(ys), {"random": n_random, "jitter": len(extra) - n_random}

    def _featurise(self, prep: J.Prepared, params: np.ndarray, advanced: bool
                   ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Fast (and advanced) features of full-resolution rectangles ``(N, 5)``; ``ok`` ``(N,)`` marks the ones
        inside the image (the others get zero rows and must be dropped)."""
        n_sets = 2 if self.use_depth else 1
        X1 = np.zeros((len(params), n_sets * J.N_FAST))
        X2 = np.zeros((len(params), n_sets * J.N_ADVANCED)) if advanced else None
        ok = np.zeros(len(params), bool)
        if len(params) == 0:
            return X1, X2, ok
        orient = J.nearest_orientation(params[:, 2], self.config.n_orientations)
        thetas = self._thetas()
        for k in np.unique(orient):
            v = J.view(prep, thetas[k])
            bins = J.bin_maps(v.responses, self.edges)
            for i in np.flatnonzero(orient == k):
                box = J.to_view_box(params[i], prep, v)
                if box is None:
                    continue
                r, c, n, m = box
                counts = J.strip_counts(bins, r, c, n, m)
                X1[i] = counts.ravel()
                if advanced:
                    X2[i] = J.advanced_features(counts, v.base[:, r : r + n, c : c + m], n)
                ok[i] = True
        return X1, X2, ok

    # ---------------------------------------------------------------- search
    def _first_step(self, prep: J.Prepared, keep_maps: bool) -> _Candidates:
        cfg = self.config
        boxes, orient, scores = [], [], []
        out = _Candidates(np.zeros((0, 4)), np.zeros(0, int), np.zeros(0))
        for k, theta in enumerate(self._thetas()):
            v = J.view(prep, theta)
            bins = J.bin_maps(v.responses, self.edges)
            F = J.score_maps(bins, self.w1)
            n_range = (self.n_range[0], min(self.n_range[1], v.shape[0]))
            m_range = (self.m_range[0], min(self.m_range[1], v.shape[1]))
            if n_range[0] > v.shape[0] or m_range[0] > v.shape[1]:
                continue
            penalty = outside_penalty(F, v.valid, n_range[1], m_range[1])
            F[:, ~v.valid] = -penalty
            # exact merge of the orientations into one top T: skip what cannot enter it, and anything that
            # covers a pixel outside the image
            floor = -penalty / 2
            found = sum(len(x) for x in scores)
            if found >= cfg.top:
                floor = max(floor, float(np.sort(np.concatenate(scores))[-cfg.top]))
            res = max_sum_rectangles(F, n_range, m_range, top=cfg.top, suppress=cfg.suppress, min_score=floor)
            res = res[res[:, 4] > -penalty / 2]
            boxes.append(res[:, :4])
            orient.append(np.full(len(res), k))
            scores.append(res[:, 4])
            if keep_maps:
                out.bins[k], out.base[k] = bins, v.base
        if boxes:
            b, o, s = np.concatenate(boxes), np.concatenate(orient), np.concatenate(scores)
            order = np.argsort(-s, kind="stable")[: cfg.top]
            out.boxes, out.orient, out.scores = b[order].astype(int), o[order], s[order]
        return out

    def _advanced(self, cands: _Candidates) -> np.ndarray:
        n_sets = 2 if self.use_depth else 1
        X = np.zeros((len(cands.scores), n_sets * J.N_ADVANCED))
        for i, ((r, c, n, m), k) in enumerate(zip(cands.boxes, cands.orient, strict=True)):
            counts = J.strip_counts(cands.bins[k], r, c, n, m)
            X[i] = J.advanced_features(counts, cands.base[k][:, r : r + n, c : c + m], n)
        return X

    def _to_centre(self, prep: J.Prepared, cands: _Candidates) -> np.ndarray:
        thetas = self._thetas()
        out = np.zeros((len(cands.scores), 5))
        for k in np.unique(cands.orient):
            sel = cands.orient == k
            out[sel] = J.from_view_boxes(cands.boxes[sel], prep, thetas[k])
        return out

    # ---------------------------------------------------------------- public API
    def _check_frame(self, frame: Frame) -> None:
        if self.use_depth and not frame.has_depth:
            raise FrameError(f"{self.name} needs depth, but frame {frame.name!r} has none")

    def fit(self, frames: list[Frame]) -> Jiang2011:
        """Train both steps on labelled frames (see the module docstring). Frames without depth (for an RGB-D
        variant) or without a positive label are skipped and counted in ``self.summary["skipped"]``."""
        cfg = self.config
        rng = np.random.default_rng(cfg.seed)
        skipped = {"no depth": 0, "no positive label": 0}
        usable = []
        for f in frames:
            if self.use_depth and not f.has_depth:
                skipped["no depth"] += 1
            elif len(f.positives) == 0:
                skipped["no positive label"] += 1
            else:
                usable.append(f)
        if not usable:
            raise FrameError(f"{self.name}: no usable training frame among {len(frames)} (skipped: {skipped})")
        if self.use_depth:  # the training frames' kind; a mixed set is trained on z
            kinds = {f.depth_kind for f in usable}
            self.depth_kind = kinds.pop() if len(kinds) == 1 else "z"
        ppm = [J.pixels_per_metre(f) for f in usable] if cfg.metric_sizes else []
        ppm = [p for p in ppm if p is not None]
        self.pixels_per_metre = float(np.median(ppm)) if ppm else None
        if cfg.opening_metres is not None:
            self.opening_range()  # fail before the training work when the model cannot convert metres
        preps = [self._prepare(f) for f in usable]
        # bin edges: quantiles of filter responses at a few random orientations of every training frame
        thetas = self._thetas()
        samples = []
        for p in preps:
            for k in rng.choice(len(thetas), size=min(cfg.edge_views, len(thetas)), replace=False):
                samples.append(J.sample_responses(J.view(p, thetas[k]), cfg.edge_pixels, rng))
        self.edges = J.fit_bin_edges(np.concatenate(samples))
        # size limits from the positives, in reduced-grid pixels (each frame's own grid)
        pos = np.concatenate([rect.corners_to_centre(f.positives)[:, 3:5] / p.scale
                              for f, p in zip(usable, preps, strict=True)])
        q = np.quantile(pos, cfg.size_quantiles, axis=0)
        self.n_range = (max(3, int(np.floor(q[0, 0]))), max(3, int(np.ceil(q[1, 0]))))
        self.m_range = (max(1, int(np.floor(q[0, 1]))), max(1, int(np.ceil(q[1, 1]))))
        if cfg.opening_metres is not None:
            self.n_range = self.opening_range()
        # first-step training set
        X1, X2, Y, G = [], [], [], []
        n_outside, n_extra = 0, {"random": 0, "jitter": 0}
        for g, (f, p) in enumerate(zip(usable, preps, strict=True)):
            params, y, extra = self._training_rectangles(f, rng)
            for key in n_extra:
                n_extra[key] += extra[key]
            x1, x2, ok = self._featurise(p, params, self.two_step)
            n_outside += int((~ok).sum())
            X1.append(x1[ok])
            Y.append(y[ok])
            G.append(np.full(int(ok.sum()), g))
            if self.two_step:
                X2.append(x2[ok])
        X1, Y, G = np.concatenate(X1), np.concatenate(Y), np.concatenate(G)
        X2 = np.concatenate(X2) if self.two_step else None
        self.summary = {"frames": len(usable), "skipped": skipped, "rectangles_outside_image": n_outside,
                        "sampled_negatives": n_extra, "size_quantiles": list(cfg.size_quantiles),
                        "n_range": list(self.n_range), "m_range": list(self.m_range),
                        "pixels_per_metre": None if self.pixels_per_metre is None else round(self.pixels_per_metre, 2),
                        "grid_scales": {str(k): int(v) for k, v in
                                        zip(*np.unique([p.scale for p in preps], return_counts=True), strict=True)}}
        if cfg.opening_metres is not None:
            self.summary["opening_metres"] = list(cfg.opening_metres)
        self._fit_step1(X1, Y, G)
        # hard-example mining: run the search on the training images, add its candidates, refit (see docstring)
        mined_rows = []
        for rnd in range(cfg.mining_rounds + (1 if self.two_step else 0)):
            last = rnd == cfg.mining_rounds
            x1, x2, y, g, counts = self._mine(usable, preps, rng, advanced=self.two_step)
            if last:  # the extra pass only feeds the second step, with the final first-step model
                mined_rows.append((x2, y, g))
                break
            X1, Y, G = np.concatenate([X1, x1]), np.concatenate([Y, y]), np.concatenate([G, g])
            if self.two_step:
                X2 = np.concatenate([X2, x2])
            self.summary[f"mining_round_{rnd + 1}"] = counts
            self._fit_step1(X1, Y, G)
        if self.two_step:
            x2, y, g = mined_rows[0]
            self.summary["mining_step2"] = counts
            # second step: hand positives above mined correct candidates above everything incorrect
            Y2 = np.where(Y > 0, Y + 1, 0.0)
            self._fit_step2(np.concatenate([X2, x2]), np.concatenate([Y2, y]), np.concatenate([G, g]))
        return self

    def _fit_step1(self, X1, Y, G) -> None:
        cfg = self.config
        self.sigma1 = X1.std(axis=0) + 1e-6
        C1, cv1 = select_C(X1 / self.sigma1, Y, G, cfg.Cs, cfg.cv_folds, cfg.max_pairs_per_group, cfg.seed)
        m1 = SVMRank(C1, cfg.max_pairs_per_group, cfg.seed).fit(X1 / self.sigma1, Y, G)
        n_filters = X1.shape[1] // (J.N_STRIPS * J.N_BINS)
        self.w1 = (m1.coef_ / self.sigma1).reshape(J.N_STRIPS, n_filters, J.N_BINS)
        self.summary["step1"] = {"C": C1, "cv_pairwise_accuracy": {str(k): round(v, 4) for k, v in cv1.items()},
                                 "rows": int(len(Y)), "pairs": m1.n_pairs_}
        self.fitted = True

    def _fit_step2(self, X2, Y2, G2) -> None:
        cfg = self.config
        self.mu2, self.sigma2 = X2.mean(axis=0), X2.std(axis=0) + 1e-6
        Z = (X2 - self.mu2) / self.sigma2
        C2, cv2_ = select_C(Z, Y2, G2, cfg.Cs, cfg.cv_folds, cfg.max_pairs_per_group, cfg.seed)
        m2 = SVMRank(C2, cfg.max_pairs_per_group, cfg.seed).fit(Z, Y2, G2)
        self.w2 = m2.coef_
        self.summary["step2"] = {"C": C2, "cv_pairwise_accuracy": {str(k): round(v, 4) for k, v in cv2_.items()},
                                 "rows": int(len(Y2)), "pairs": m2.n_pairs_}

    def _mine(self, frames, preps, rng, advanced: bool):
        """Run the current first step on each training frame and sample ``mined_per_image`` of its top ``T``:
        grade 1 if the rectangle passes both metrics, 0 if it fails the rectangle metric, dropped otherwise."""
        cfg = self.config
        X1, X2, Ys, Gs = [], [], [], []
        counts = {"correct": 0, "incorrect": 0, "ambiguous": 0}
        for g, (f, p) in enumerate(zip(frames, preps, strict=True)):
            cands = self._first_step(p, keep_maps=True)
            if len(cands.scores) == 0:
                continue
            pick = np.sort(rng.choice(len(cands.scores), size=min(cfg.mined_per_image, len(cands.scores)),
                                      replace=False))
            sub = _Candidates(cands.boxes[pick], cands.orient[pick], cands.scores[pick], cands.bins, cands.base)
            corners = rect.centre_to_corners(self._to_centre(p, sub))
            grade = np.full(len(pick), np.nan)
            for i, cnr in enumerate(corners):
                if _both_pass(cnr, f.positives):
                    grade[i] = 1.0
                    counts["correct"] += 1
                elif not metrics.rectangle_metric(cnr, f.positives):
                    grade[i] = 0.0
                    counts["incorrect"] += 1
                else:
                    counts["ambiguous"] += 1
            keep = np.flatnonzero(np.isfinite(grade))
            n_sets = 2 if self.use_depth else 1
            x1 = np.zeros((len(keep), n_sets * J.N_FAST))
            for row, i in enumerate(keep):
                x1[row] = J.strip_counts(sub.bins[sub.orient[i]], *sub.boxes[i]).ravel()
            X1.append(x1)
            if advanced:
                X2.append(self._advanced(_Candidates(sub.boxes[keep], sub.orient[keep], sub.scores[keep],
                                                     sub.bins, sub.base)))
            Ys.append(grade[keep])
            Gs.append(np.full(len(keep), g))
        cat = np.concatenate
        return cat(X1), (cat(X2) if advanced else None), cat(Ys), cat(Gs), counts

    def detect(self, frame: Frame) -> Detections:
        """Ranked rectangles of ``frame``, best first: the first step's top ``T`` (re-ranked by the second step)."""
        self._require_fitted()
        self._check_frame(frame)
        prep = self._prepare(frame)
        cands = self._first_step(prep, keep_maps=self.two_step)
        scores = cands.scores
        if self.two_step and len(scores):
            scores = ((self._advanced(cands) - self.mu2) / self.sigma2) @ self.w2
            order = np.argsort(-scores, kind="stable")
            cands = _Candidates(cands.boxes[order], cands.orient[order], cands.scores[order])
            scores = scores[order]
        corners = rect.centre_to_corners(self._to_centre(prep, cands)) if len(scores) else np.zeros((0, 4, 2))
        return Detections(corners=corners, scores=np.asarray(scores, float), meta={"grid_scale": prep.scale})

    def score_rectangles(self, frame: Frame, params: np.ndarray) -> np.ndarray:
        """The learnt score of given rectangles ``params`` ``(N, 5)`` (centre form, frame pixels): the second
        step's for a two-step model, the first step's otherwise, each rectangle snapped to the nearest of the
        model's orientations as the search sees it; ``-inf`` for one that leaves the image (or the grid)."""
        self._require_fitted()
        self._check_frame(frame)
        prep = self._prepare(frame)
        X1, X2, ok = self._featurise(prep, np.asarray(params, float).reshape(-1, 5), advanced=self.two_step)
        s = ((X2 - self.mu2) / self.sigma2) @ self.w2 if self.two_step else X1 @ self.w1.ravel()
        return np.where(ok, s, -np.inf)

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        arrays = {"edges": self.edges, "w1": self.w1, "sigma1": self.sigma1,
                  "n_range": np.array(self.n_range), "m_range": np.array(self.m_range)}
        if self.two_step:
            arrays.update(w2=self.w2, mu2=self.mu2, sigma2=self.sigma2)
        meta = {"config": self.config.to_dict(), "summary": self.summary}
        if self.use_depth:
            meta["depth_kind"] = self.depth_kind
        if self.pixels_per_metre is not None:
            meta["pixels_per_metre"] = self.pixels_per_metre
        return arrays, meta

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict) -> Jiang2011:
        det = cls(**JiangConfig.from_dict(meta["config"]).__dict__)
        det.edges, det.w1, det.sigma1 = arrays["edges"], arrays["w1"], arrays["sigma1"]
        det.n_range, det.m_range = tuple(int(v) for v in arrays["n_range"]), tuple(int(v) for v in arrays["m_range"])
        if cls.two_step:
            det.w2, det.mu2, det.sigma2 = arrays["w2"], arrays["mu2"], arrays["sigma2"]
        det.summary = meta.get("summary", {})
        det.depth_kind = meta.get("depth_kind")  # absent (an older file): frames are taken as they come
        if det.config.metric_sizes:  # absent: sizes in pixels (an older file, or trained without depth)
            det.pixels_per_metre = meta.get("pixels_per_metre")
        return det


@register("jiang2011-one-step-rgb")
class OneStepRGB(Jiang2011):
    """First step only, RGB features (Table I, column "One-step RGB")."""

    use_depth, two_step = False, False


@register("jiang2011-two-step-rgb")
class TwoStepRGB(Jiang2011):
    """Two-step cascade on RGB features (Table I, "Two-step RGB")."""

    use_depth, two_step = False, True


@register("jiang2011-two-step-rgbd")
class TwoStepRGBD(Jiang2011):
    """Two-step cascade on RGB and depth features (Table I, "Two-step RGBD")."""

    use_depth, two_step = True, True
    defaults = {"size_quantiles": (0.10, 0.90)}  # chosen on the real development folds (module docstring)


VARIANTS = {cls.name: cls for cls in (OneStepRGB, TwoStepRGB, TwoStepRGBD)}


def load(path: Path | str) -> Jiang2011:
    """Load a saved Jiang 2011 detector of whichever variant the file holds."""
    method = models.method_of(path)
    if method not in VARIANTS:
        raise models.ModelFormatError(f"{path} holds a model of method {method!r}, not a Jiang 2011 variant "
                                      f"({', '.join(sorted(VARIANTS))})")
    return VARIANTS[method].load(path)
