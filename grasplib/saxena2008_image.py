"""Saxena, Wong, Ng 2008, Eq. 2's image term ``P(y = 1 | α, I)``: the grasping-point classifier of Saxena et al.
(2006a; Saxena, Driemeyer, Ng 2008, IJRR "Robotic grasping of novel objects using vision", §4), which scores each
image point, and the few best points with their 3-D positions, to which the configurations of the point-cloud term
(:mod:`grasplib.features.saxena`) are restricted ("Inference").

Features of a pixel, the protocol choices stated as :class:`ImageConfig` fields:

* **Filters**: the 17-filter bank of :mod:`grasplib.features.filters` — 6 oriented edges and 9 Laws masks on the
  intensity, the 2 colour averages on the chroma (:func:`~grasplib.features.filters.rgb_bank`); with
  ``use_depth`` (RGB-D) also the bank on the relative depth (:func:`~grasplib.features.filters.depth_bank`, the
  optical-axis depth filled by :func:`~grasplib.features.filters.fill_depth`).
* **Energies**: a patch's sum of absolute responses and sum of squared responses (Saxena's energies ``k = 1, 2``),
  taken as their mean over the ``patch_px × patch_px`` box (8 × 8) centred on the pixel — the sum over a patch of
  fixed size, divided by its area; ``cv2.boxFilter``, borders reflected.
* **Scales**: ``scales = (1, 3, 9)``: the image downsampled by each factor (area averaging) before filtering, the
  patch ``patch_px`` pixels of that image (8, 24 and 72 pixels of the frame).
* **Neighbourhood**: at the finest scale the pixel's patch and its neighbours in the ``(2n + 1)²`` grid of patches
  about it (``neighbours = n = 2``: 5 × 5, offsets of whole patches), at the coarser scales the pixel's patch; a
  neighbour off the image takes the nearest border pixel's patch. The IJRR paper's 459 features are
  ``17 × 27``: one energy over the same 27 patches (25 + 2); both energies give ``2 × 17 × 27 = 918`` per bank
  (1836 for RGB-D), in :func:`feature_names` order (bank, scale, patch offset, energy, filter).
* **Grid**: the pixels ``(stride_px // 2 + i · stride_px)`` of every row and column (``stride_px = 4``).

Training (:meth:`GraspPointClassifier.fit`), from each frame's labelled positive rectangles (corners
``(N, 4, 2)``, :mod:`grasplib.rectangles`): positives are the grid pixels within ``positive_radius_px`` (6) of a
positive rectangle's centre (centres off the image are left out), and always each centre's nearest grid pixel;
negatives are the grid pixels farther than ``negative_radius_px`` (24) from every positive centre,
``negatives_per_frame`` (300) of them drawn without replacement by the caller's ``rng``. Frames without positives
(or, RGB-D, without depth) are skipped and counted in :attr:`GraspPointClassifier.summary`. The learner is
scikit-learn's ``LogisticRegression`` (L2, ``C = 1``, ``class_weight="balanced"``, lbfgs, at most
``max_iter = 1000`` iterations) on features standardised by the training rows' mean and standard deviation (a
constant column gets scale 1). The fitted model is plain arrays (:meth:`~GraspPointClassifier.to_arrays`), for a
:mod:`grasplib.models` file; its probability is ``1 / (1 + exp(−(w · (x − μ) / s + b)))``. Grasp points
(:meth:`~GraspPointClassifier.top_points`) are ranked by the log-odds, which do not round to 1.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import NamedTuple

import cv2
import numpy as np
from scipy.spatial import cKDTree
from scipy.special import expit
from sklearn.linear_model import LogisticRegression

from . import rectangles as rect
from .camera import deproject
from .features import filters
from .frame import Frame, FrameError

ENERGIES = ("abs", "sq")
CHUNK = 4096  # grid pixels whose features are held at once by probability_map


@dataclass(frozen=True)
class ImageConfig:
    """Features, training pixels and learner of the image classifier (pixels; module docstring)."""

    patch_px: int = 8
    stride_px: int = 4
    scales: tuple[int, ...] = (1, 3, 9)
    neighbours: int = 2  # the (2n + 1)² patches about the pixel at the finest scale
    use_depth: bool = False
    positive_radius_px: float = 6.0
    negative_radius_px: float = 24.0
    negatives_per_frame: int = 300
    C: float = 1.0
    max_iter: int = 1000

    def __post_init__(self) -> None:
        ints = {"patch_px": 1, "stride_px": 1, "neighbours": 0, "negatives_per_frame": 1, "max_iter": 1}
        for k, low in ints.items():
            if int(getattr(self, k)) != getattr(self, k) or getattr(self, k) < low:
                raise ValueError(f"ImageConfig.{k} must be an integer ≥ {low}, got {getattr(self, k)!r}")
        if not self.scales or any(int(s) != s or s < 1 for s in self.scales) or self.scales[0] != 1:
            raise ValueError(f"ImageConfig.scales must be integer factors starting with 1, got {self.scales!r}")
        if not (self.C > 0 and 0 <= self.positive_radius_px < self.negative_radius_px):
            raise ValueError(f"ImageConfig: C must be positive and 0 ≤ positive_radius_px < negative_radius_px, got "
                             f"C={self.C!r}, radii {self.positive_radius_px!r}, {self.negative_radius_px!r}")

    @property
    def offsets(self) -> list[tuple[int, int]]:
        """The finest scale's patch offsets ``(d_row, d_col)`` in patches, row by row."""
        r = range(-self.neighbours, self.neighbours + 1)
        return [(a, b) for a in r for b in r]

    @property
    def banks(self) -> tuple[str, ...]:
        return ("rgb", "depth") if self.use_depth else ("rgb",)


def feature_names(config: ImageConfig = ImageConfig()) -> tuple[str, ...]:
    """The names of the ``D`` columns of :func:`pixel_features` (module docstring's order)."""
    names = []
    for bank in config.banks:
        filt = filters.RGB_FILTER_NAMES if bank == "rgb" else filters.DEPTH_FILTER_NAMES
        for s in config.scales:
            offs = config.offsets if s == config.scales[0] else [(0, 0)]
            names += [f"{bank}_s{s}_p{a:+d}{b:+d}_{e}_{f}" for a, b in offs for e in ENERGIES for f in filt]
    return tuple(names)


def grid(shape: tuple[int, int], stride_px: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid's pixel rows ``(H',)`` and columns ``(W',)`` (int64) of an image of ``shape`` ``(H, W)``."""
    h, w = shape
    return np.arange(stride_px // 2, h, stride_px), np.arange(stride_px // 2, w, stride_px)


# ------------------------------------------------------------------------------------------------ features
@dataclass(frozen=True)
class Energies:
    """A frame's patch energies: per bank and scale a ``(34, h_s, w_s)`` float32 map (``ENERGIES × 17`` filters)
    of the image downsampled by the scale; ``shape`` the frame's ``(H, W)``."""

    name: str
    shape: tuple[int, int]
    maps: dict[tuple[str, int], np.ndarray]


def _energy(bank: np.ndarray, patch_px: int) -> np.ndarray:
    k = (patch_px, patch_px)
    return np.stack([cv2.boxFilter(np.abs(bank[i]), -1, k) for i in range(len(bank))]
                    + [cv2.boxFilter(bank[i] * bank[i], -1, k) for i in range(len(bank))])


def _reduced(img: np.ndarray, factor: int) -> np.ndarray:
    if factor == 1:
        return img
    h, w = img.shape[:2]
    return cv2.resize(img, (max(1, round(w / factor)), max(1, round(h / factor))), interpolation=cv2.INTER_AREA)


def energies(frame: Frame, config: ImageConfig = ImageConfig()) -> Energies:
    """The patch energies of ``frame`` (module docstring). Raises :class:`~grasplib.frame.FrameError` naming a
    frame without (valid) depth when ``config.use_depth``."""
    maps = {}
    for s in config.scales:
        maps["rgb", s] = _energy(filters.rgb_bank(filters.rgb_channels(_reduced(frame.rgb, s))), config.patch_px)
    if config.use_depth:
        if frame.depth is None:
            raise FrameError(f"frame {frame.name!r}: no depth (the RGB-D grasping-point classifier needs depth)")
        try:
            filled, _ = filters.fill_depth(frame.depth_as("z"))
        except ValueError as e:
            raise FrameError(f"frame {frame.name!r}: {e}") from e
        rel = filters.normalise_depth(filled)
        for s in config.scales:
            maps["depth", s] = _energy(filters.depth_bank(_reduced(rel, s)), config.patch_px)
    return Energies(frame.name, frame.shape, maps)


def _check_pixels(rows, cols, shape: tuple[int, int], name: str) -> tuple[np.ndarray, np.ndarray]:
    r, c = np.asarray(rows), np.asarray(cols)
    integers = np.issubdtype(r.dtype, np.integer) and np.issubdtype(c.dtype, np.integer)
    if r.ndim != 1 or r.shape != c.shape or not integers:
        raise ValueError(f"frame {name!r}: rows and cols must be integer arrays of one shape (M,), got "
                         f"{r.dtype} {r.shape} and {c.dtype} {c.shape}")
    off = (r < 0) | (r >= shape[0]) | (c < 0) | (c >= shape[1])
    if off.any():
        i = int(np.argmax(off))
        raise ValueError(f"frame {name!r}: pixel (row {r[i]}, col {c[i]}) is off the {shape[1]}×{shape[0]} image "
                         f"({int(off.sum())} pixel(s))")
    return r.astype(np.int64), c.astype(np.int64)


def pixel_features(en: Energies, rows, cols, config: ImageConfig = ImageConfig()) -> np.ndarray:
    """The ``(M, D)`` float32 features (columns :func:`feature_names`) of the pixels ``rows``, ``cols``
    (``(M,)`` integers) of a frame's :func:`energies`. ``ValueError`` for pixels off the image."""
    r, c = _check_pixels(rows, cols, en.shape, en.name)
    h, w = en.shape
    P = config.patch_px
    cols_out = []
    for bank in config.banks:
        for s in config.scales:
            E = en.maps[bank, s]
            if s == config.scales[0]:
                for a, b in config.offsets:
                    cols_out.append(E[:, np.clip(r + a * P, 0, h - 1), np.clip(c + b * P, 0, w - 1)])
            else:  # the pixel's centre in the reduced image
                hs, ws = E.shape[1:]
                rs = np.clip(np.rint((r + 0.5) * hs / h - 0.5).astype(np.int64), 0, hs - 1)
                cs = np.clip(np.rint((c + 0.5) * ws / w - 0.5).astype(np.int64), 0, ws - 1)
                cols_out.append(E[:, rs, cs])
    return np.concatenate(cols_out, axis=0).T.astype(np.float32, copy=False)


def training_pixels(frame: Frame, config: ImageConfig, rng: np.random.Generator
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A frame's training pixels ``(rows, cols, labels)`` ``(M,)`` (module docstring): its positives, then
    ``negatives_per_frame`` negatives drawn by ``rng``; empty when the frame has no positive on the image."""
    rows, cols = grid(frame.shape, config.stride_px)
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    pts = np.column_stack([cc.ravel(), rr.ravel()]).astype(float)  # (x = col, y = row)
    h, w = frame.shape
    centres = rect.corners_to_centre(frame.positives)[:, :2] if len(frame.positives) else np.zeros((0, 2))
    centres = centres[(centres[:, 0] >= -0.5) & (centres[:, 0] <= w - 0.5) & (centres[:, 1] >= -0.5)
                      & (centres[:, 1] <= h - 0.5)]
    if len(centres) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
    dist, _ = cKDTree(centres).query(pts)
    pos = dist <= config.positive_radius_px
    pos[cKDTree(pts).query(centres)[1]] = True
    neg = np.flatnonzero(dist > config.negative_radius_px)
    neg = np.sort(rng.choice(neg, size=min(config.negatives_per_frame, len(neg)), replace=False))
    chosen = np.concatenate([np.flatnonzero(pos), neg])
    labels = np.concatenate([np.ones(int(pos.sum()), np.int64), np.zeros(len(neg), np.int64)])
    return pts[chosen, 1].astype(np.int64), pts[chosen, 0].astype(np.int64), labels


# ------------------------------------------------------------------------------------------------ classifier
class ProbabilityMap(NamedTuple):
    """``prob`` ``(H', W')`` float64 grasping-point probabilities at the grid pixels ``rows`` ``(H',)`` ×
    ``cols`` ``(W',)``."""

    prob: np.ndarray
    rows: np.ndarray
    cols: np.ndarray


@dataclass(frozen=True)
class GraspPoints:
    """The most probable grasping points of a frame, best first (by log-odds): ``pixels`` ``(K, 2)``
    ``(x = col, y = row)``, ``probability`` ``(K,)``, ``points`` ``(K, 3)`` camera frame, metres; ``without_depth``
    how many grid pixels were left out for having no valid depth."""

    pixels: np.ndarray
    probability: np.ndarray
    points: np.ndarray
    without_depth: int


class GraspPointClassifier:
    """Saxena et al.'s grasping-point classifier (module docstring)."""

    def __init__(self, config: ImageConfig = ImageConfig()):
        self.config = config
        self.coef: np.ndarray | None = None
        self.intercept = 0.0
        self.mean: np.ndarray | None = None
        self.scale: np.ndarray | None = None
        self.summary: dict = {}

    @property
    def n_features(self) -> int:
        return len(feature_names(self.config))

    @property
    def fitted(self) -> bool:
        return self.coef is not None

    def _require_fitted(self) -> None:
        if not self.fitted:
            raise RuntimeError("GraspPointClassifier is not fitted: call fit(frames, rng) or build it with "
                               "GraspPointClassifier.from_arrays(...)")

    # ---------------------------------------------------------------- training
    def fit(self, frames: list[Frame], rng: np.random.Generator) -> GraspPointClassifier:
        """Fit on ``frames``' labelled positives (module docstring), negatives drawn by ``rng``. Raises
        ``ValueError`` when no frame gives both classes."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        Xs, ys, skipped = [], [], {"without_positives": 0, "without_depth": 0}
        for f in frames:
            if self.config.use_depth and not f.has_depth:
                skipped["without_depth"] += 1
                continue
            r, c, y = training_pixels(f, self.config, rng)
            if not y.any():
                skipped["without_positives"] += 1
                continue
            Xs.append(pixel_features(energies(f, self.config), r, c, self.config))
            ys.append(y)
        y = np.concatenate(ys) if ys else np.zeros(0, np.int64)
        if not y.any() or y.all():
            raise ValueError(f"GraspPointClassifier.fit: the {len(frames)} frame(s) give {int(y.sum())} positive and "
                             f"{int((y == 0).sum())} negative pixel(s) (skipped: {skipped}); both classes are needed")
        X = np.concatenate(Xs).astype(np.float64)
        mu, sd = X.mean(axis=0), X.std(axis=0)
        sd = np.where(sd > 1e-12, sd, 1.0)
        lr = LogisticRegression(C=self.config.C, class_weight="balanced", max_iter=self.config.max_iter)
        lr.fit((X - mu) / sd, y)
        self.coef, self.intercept = lr.coef_.ravel().astype(np.float64), float(lr.intercept_[0])
        self.mean, self.scale = mu, sd
        self.summary = {"frames": len(Xs), "skipped": skipped, "positives": int(y.sum()),
                        "negatives": int((y == 0).sum()), "iterations": int(np.max(lr.n_iter_))}
        return self

    # ---------------------------------------------------------------- inference
    def decision(self, X: np.ndarray) -> np.ndarray:
        """The log-odds ``w · (x − μ) / s + b`` ``(M,)`` of feature rows ``X`` ``(M, D)``."""
        self._require_fitted()
        X = np.asarray(X, np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_features:
            raise ValueError(f"features must have shape (M, {self.n_features}), got {X.shape}")
        return ((X - self.mean) / self.scale) @ self.coef + self.intercept

    def probability(self, X: np.ndarray) -> np.ndarray:
        """``P(y = 1 | x)`` ``(M,)`` of feature rows ``X`` ``(M, D)``."""
        return expit(self.decision(X))

    def decision_map(self, frame: Frame) -> ProbabilityMap:
        """:meth:`probability_map`'s log-odds (no rounding to 0 or 1: it ranks every pixel)."""
        self._require_fitted()
        en = energies(frame, self.config)
        rows, cols = grid(frame.shape, self.config.stride_px)
        rr, cc = (a.ravel() for a in np.meshgrid(rows, cols, indexing="ij"))
        out = np.concatenate([self.decision(pixel_features(en, rr[i:i + CHUNK], cc[i:i + CHUNK], self.config))
                              for i in range(0, len(rr), CHUNK)]) if len(rr) else np.zeros(0)
        return ProbabilityMap(out.reshape(len(rows), len(cols)), rows, cols)

    def probability_map(self, frame: Frame) -> ProbabilityMap:
        """The grasping-point probability of every grid pixel of ``frame`` (RGB alone unless ``use_depth``)."""
        logit, rows, cols = self.decision_map(frame)
        return ProbabilityMap(expit(logit), rows, cols)

    def top_points(self, frame: Frame, k: int, min_separation_px: float, allowed: np.ndarray | None = None
                   ) -> GraspPoints:
        """The ``k`` most probable grid pixels with a valid depth (and, given ``allowed`` ``(H, W)`` bool, where it
        is true), each at least ``min_separation_px`` from every better one (greedy non-maximum suppression), with
        their 3-D points (``frame.depth_as("z")``, ``frame.K``). Fewer when fewer pixels are left. Raises
        :class:`~grasplib.frame.FrameError` naming a frame without depth."""
        _check_points(frame, k, min_separation_px)
        logit, rows, cols = self.decision_map(frame)
        return _separated_points(frame, logit.ravel(), rows, cols, k, min_separation_px, allowed)

    # ---------------------------------------------------------------- arrays
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The model as numeric arrays: ``coef``, ``intercept``, ``mean``, ``scale`` and every :class:`ImageConfig`
        field as ``config_<name>``."""
        self._require_fitted()
        out = {"coef": self.coef.copy(), "intercept": np.array([self.intercept]), "mean": self.mean.copy(),
               "scale": self.scale.copy()}
        for f in fields(ImageConfig):
            out[f"config_{f.name}"] = np.atleast_1d(np.asarray(getattr(self.config, f.name)))
        return out

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> GraspPointClassifier:
        """The classifier of :meth:`to_arrays`' arrays; ``ValueError`` naming a missing or mis-shaped array."""
        missing = [k for k in ("coef", "intercept", "mean", "scale", *(f"config_{f.name}" for f in
                                                                      fields(ImageConfig))) if k not in arrays]
        if missing:
            raise ValueError(f"GraspPointClassifier arrays: missing {', '.join(missing)}")
        kw = {}
        for f in fields(ImageConfig):
            v = np.asarray(arrays[f"config_{f.name}"])
            kw[f.name] = tuple(int(x) for x in v) if f.name == "scales" else type(f.default)(v.ravel()[0].item())
        clf = cls(ImageConfig(**kw))
        d = clf.n_features
        for k, shape in (("coef", (d,)), ("mean", (d,)), ("scale", (d,)), ("intercept", (1,))):
            a = np.asarray(arrays[k], np.float64)
            if a.shape != shape or not np.isfinite(a).all():
                raise ValueError(f"GraspPointClassifier arrays: {k} must be {shape} and finite for the "
                                 f"configuration's {d} features, got {a.shape}")
        clf.coef, clf.mean, clf.scale = (np.asarray(arrays[k], np.float64).copy() for k in ("coef", "mean", "scale"))
        clf.intercept = float(np.asarray(arrays["intercept"]).ravel()[0])
        return clf


def uniform_points(frame: Frame, k: int, min_separation_px: float, stride_px: int, rng: np.random.Generator,
                   allowed: np.ndarray | None = None) -> GraspPoints:
    """``k`` grid pixels drawn uniformly among those with a valid depth (and ``allowed``), separated as
    :meth:`GraspPointClassifier.top_points` separates its points: the seed points of a detector without the image
    term. Their probability is 1 (the image term left out of the score)."""
    _check_points(frame, k, min_separation_px)
    rows, cols = grid(frame.shape, stride_px)
    order = rng.permutation(len(rows) * len(cols))
    rank = np.empty(len(order))
    rank[order] = -np.arange(len(order), dtype=float)  # the draw's order as a score, first best
    points = _separated_points(frame, rank, rows, cols, k, min_separation_px, allowed)
    return replace(points, probability=np.ones(len(points.pixels)))


def _check_points(frame: Frame, k: int, min_separation_px: float) -> None:
    if int(k) != k or k < 1 or not min_separation_px >= 0:
        raise ValueError(f"top_points: k must be a positive integer and min_separation_px ≥ 0, got k={k!r}, "
                         f"min_separation_px={min_separation_px!r}")
    if frame.depth is None:
        raise FrameError(f"frame {frame.name!r}: no depth (grasping points need their 3-D positions)")


def _separated_points(frame: Frame, score: np.ndarray, rows: np.ndarray, cols: np.ndarray, k: int,
                      min_separation_px: float, allowed: np.ndarray | None) -> GraspPoints:
    """The best-``score`` grid pixels (``score`` the log-odds, raveled over ``rows × cols``) with a valid depth and
    ``allowed``, after greedy suppression within ``min_separation_px``; probability ``expit(score)``."""
    rr, cc = (a.ravel() for a in np.meshgrid(rows, cols, indexing="ij"))
    z = np.asarray(frame.depth_as("z"), np.float64)[rr, cc]
    valid = np.isfinite(z) & (z > 0)
    ok = valid.copy()
    if allowed is not None:
        allowed = np.asarray(allowed, bool)
        if allowed.shape != frame.shape:
            raise ValueError(f"top_points: allowed must have the frame's shape {frame.shape}, got {allowed.shape}")
        ok &= allowed[rr, cc]
    cand = np.flatnonzero(ok)
    cand = cand[np.argsort(-score[cand], kind="stable")]  # by log-odds: probabilities near 1 tie in float
    xy = np.column_stack([cc[cand], rr[cand]]).astype(float)
    keep, alive = [], np.ones(len(cand), bool)
    while len(keep) < k and alive.any():
        i = int(np.argmax(alive))  # the best candidate not suppressed
        keep.append(i)
        alive &= np.hypot(*(xy - xy[i]).T) >= min_separation_px
        alive[i] = False
    keep = np.array(keep, np.int64)
    sel = cand[keep]
    return GraspPoints(xy[keep], expit(score[sel]), deproject(cc[sel], rr[sel], z[sel], frame.K), int((~valid).sum()))
