"""Jiang 2011's rectangle features: the 255 spatial-histogram features (§IV-E) and the 522 advanced ones (§IV-F).

Per pixel, each of the 17 filter responses (:mod:`grasplib.features.filters`) falls into one of ``N_BINS = 5``
bins; the bin edges are the 20/40/60/80 % quantiles of that filter's responses on the training images (fitted by
:func:`fit_bin_edges`, stored in the model). A pixel's feature is the one-hot code of its 17 bins. A rectangle's
first-step feature vector is, for each of its three horizontal strips (top jaw, middle, bottom jaw — the rows
given by :func:`grasplib.search.strip_bounds`, so that features and search agree exactly), the bin *counts* of every
filter: ``3 strips × 17 filters × 5 bins = 255`` per channel set, laid out ``(strip, filter, bin)``. Counts are
sums over pixels, so Eq. 3 holds exactly and the linear score is a sum of per-pixel scores ``F_t`` (Fig. 4).

Channel sets: ``rgb`` (the bank on intensity and chroma) and, for RGB-D, ``depth`` (the bank on relative depth); an
RGB-D rectangle has ``2 × 255 = 510`` first-step features.

The advanced features of one channel set (§IV-F), 522 in all, for strip bin counts ``φ_T, φ_M, φ_B``:

* the 255 bin counts themselves;
* per filter and bin (85 each): ``p_T / (p_M + ε)``, ``p_B / (p_M + ε)``, ``p_T·p_B / (p_M + ε)`` on the strips'
  normalised histograms ``p = φ / (pixels in the strip)``, ``ε = RATIO_EPS = 0.05`` — 255 features;
* 12 statistics of the channel set's base image in the three strips (absolute depth in metres for ``depth``; the
  intensity ``Y`` in ``[0, 1]`` for ``rgb``, which has no depth): the mean and the median of each strip (6), and
  for the means and for the medians the ratios ``s_T / s_M``, ``s_B / s_M`` and ``s_T·s_B / s_M²`` (6; for depth
  means the last is Fig. 5's ``d_nl = d1·d3/d2²``), denominators ``+ STAT_EPS = 1e-3``.

``255 + 3·85 + 12 = 522``. An RGB-D rectangle has ``2 × 522 = 1044`` second-step features.

Geometry: features are computed on a reduced grid (the frame downsampled by an integer ``scale`` with area
averaging) rotated for each of the orientations (:func:`grasplib.rectangles.rotation`, ``cv2.warpAffine`` with
replicated borders); pixels of the rotated canvas that fall outside the image are marked invalid. A detector picks
each frame's ``scale`` with :func:`grid_scale`, so that grids of frames from different cameras have the same
resolution in pixels per metre at the scene (:func:`pixels_per_metre`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .. import rectangles as rect
from ..frame import Frame, FrameError
from ..search import strip_bounds
from . import filters

N_BINS = 5
N_STRIPS = 3
N_FILTERS = filters.N_FILTERS
N_FAST = N_STRIPS * N_FILTERS * N_BINS  # 255 per channel set
N_ADVANCED = N_FAST + 3 * N_FILTERS * N_BINS + 12  # 522 per channel set
RATIO_EPS = 0.05
STAT_EPS = 1e-3
QUANTILES = (0.2, 0.4, 0.6, 0.8)


def orientations(n: int = 12) -> np.ndarray:
    """``n`` grasp angles (radians) evenly spaced over ``[−π/2, π/2)``: 15° steps for ``n = 12`` (§IV-G)."""
    return -np.pi / 2 + np.pi * np.arange(n) / n


def nearest_orientation(theta: np.ndarray, n: int = 12) -> np.ndarray:
    """Index ``(N,)`` of the orientation of :func:`orientations` nearest each angle (modulo π)."""
    grid = orientations(n)
    d = rect.angle_difference(np.asarray(theta, float)[:, None], grid[None, :])
    return np.argmin(d, axis=1)


def pixels_per_metre(frame: Frame) -> float | None:
    """The frame's resolution at the scene, pixels per metre: ``K.fx / median z`` over its valid depth (z along
    the optical axis, converted from range when the frame holds range). ``None`` without depth or valid depth."""
    z = frame.depth_as("z")
    if z is None:
        return None
    z = z[np.isfinite(z) & (z > 0)]
    if z.size == 0:
        return None
    return float(frame.K.fx / np.median(z))


def grid_scale(scale: int, frame_ppm: float | None, model_ppm: float | None) -> int:
    """The integer downsampling factor that gives a frame of ``frame_ppm`` pixels per metre the grid resolution a
    model trained at ``model_ppm`` had with ``scale``: the integer nearest ``scale · frame_ppm / model_ppm``
    (halves round up), at least 1. ``scale`` itself when either resolution is unknown (a frame without depth, a
    model with pixel-sized rectangles)."""
    if frame_ppm is None or model_ppm is None:
        return int(scale)
    return max(1, int(np.floor(scale * frame_ppm / model_ppm + 0.5)))


@dataclass
class Prepared:
    """A frame reduced for feature extraction.

    ``scale`` the integer downsampling factor; ``shape`` the reduced ``(rows, cols)``; ``full_shape`` the frame's;
    ``channels`` ``(C, rows, cols)`` float32: ``Y, Cr, Cb`` and, with depth, the relative depth (cm) and the absolute
    filled depth (m); ``use_depth``; ``n_depth_filled`` how many full-resolution depth pixels were filled.
    """

    scale: int
    shape: tuple[int, int]
    full_shape: tuple[int, int]
    channels: np.ndarray
    use_depth: bool
    n_depth_filled: int = 0


def prepare(frame: Frame, scale: int, use_depth: bool) -> Prepared:
    """Downsample ``frame`` by ``scale`` (area averaging) and compute its channels (see :class:`Prepared`).

    Raises ``ValueError`` naming the frame when ``use_depth`` is set and the frame has no (valid) depth.
    """
    h, w = frame.shape
    size = (max(1, w // scale), max(1, h // scale))
    small = cv2.resize(frame.rgb, size, interpolation=cv2.INTER_AREA)
    chans = [filters.rgb_channels(small)]
    n_filled = 0
    if use_depth:
        if frame.depth is None:
            raise FrameError(f"frame {frame.name!r} has no depth map; an RGB-D method needs one")
        try:
            filled, n_filled = filters.fill_depth(frame.depth)
        except ValueError as e:
            raise FrameError(f"frame {frame.name!r}: {e}") from e
        d = cv2.resize(filled, size, interpolation=cv2.INTER_AREA)
        chans.append(np.stack([filters.normalise_depth(d), d]))
    return Prepared(scale, (size[1], size[0]), (h, w), np.concatenate(chans).astype(np.float32), use_depth, n_filled)


@dataclass
class View:
    """One orientation of a prepared frame: the rotated canvas and what the features need of it.

    ``theta`` the grasp angle (radians); ``shape`` the canvas ``(rows, cols)``; ``responses`` ``(S·17, rows, cols)``
    float32 filter responses (channel sets in order ``rgb``, ``depth``); ``base`` ``(S, rows, cols)`` float32 base
    images for the statistics (``Y``; absolute depth); ``valid`` ``(rows, cols)`` bool, inside the image.
    """

    theta: float
    shape: tuple[int, int]
    responses: np.ndarray
    base: np.ndarray
    valid: np.ndarray


def view(prep: Prepared, theta: float) -> View:
    """Rotate the prepared frame for grasp angle ``theta`` and apply the filter bank(s) in the rotated frame."""
    affine, (rows, cols) = rect.rotation(theta, prep.shape)

    def warp(chans):  # one channel at a time
        return np.stack([cv2.warpAffine(c, affine, (cols, rows), flags=cv2.INTER_LINEAR,
                                        borderMode=cv2.BORDER_REPLICATE) for c in chans])

    valid = _valid_mask(float(theta), prep.shape)
    ycc = warp(prep.channels[:3])
    responses = [filters.rgb_bank(ycc)]
    base = [ycc[0]]
    if prep.use_depth:
        dep = warp(prep.channels[3:5])
        responses.append(filters.depth_bank(dep[0]))
        base.append(dep[1])
    return View(float(theta), (rows, cols), np.concatenate(responses), np.stack(base), valid)


_VALID_CACHE: dict = {}


def _valid_mask(theta: float, shape: tuple[int, int]) -> np.ndarray:
    """Pixels of the rotated canvas that fall inside the image (nearest-neighbour warp of ones), cached."""
    key = (round(theta, 12), tuple(shape))
    if key not in _VALID_CACHE:
        affine, (rows, cols) = rect.rotation(theta, shape)
        ones = np.ones(shape, np.uint8)
        mask = cv2.warpAffine(ones, affine, (cols, rows), flags=cv2.INTER_NEAREST, borderValue=0).astype(bool)
        mask.flags.writeable = False
        if len(_VALID_CACHE) > 256:
            _VALID_CACHE.clear()
        _VALID_CACHE[key] = mask
    return _VALID_CACHE[key]


def sample_responses(v: View, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` random valid pixels' responses ``(n, S·17)`` of a view (with replacement), for fitting bin edges."""
    idx = np.flatnonzero(v.valid.ravel())
    pick = rng.choice(idx, size=n, replace=True)
    return v.responses.reshape(v.responses.shape[0], -1)[:, pick].T


def fit_bin_edges(samples: np.ndarray) -> np.ndarray:
    """Bin edges ``(S·17, 4)`` float32: the 20/40/60/80 % quantiles of each filter's sampled responses ``(N, S·17)``."""
    return np.quantile(np.asarray(samples, float), QUANTILES, axis=0).T.astype(np.float32)


def bin_maps(responses: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Per-pixel bin index ``(S·17, rows, cols)`` uint8 in ``0..4``: the number of edges below each response."""
    if responses.shape[0] != edges.shape[0]:
        raise ValueError(f"{responses.shape[0]} filter responses but bin edges for {edges.shape[0]} filters")
    out = np.zeros(responses.shape, np.uint8)
    for k in range(edges.shape[1]):
        out += responses > edges[:, k, None, None]
    return out


def one_hot(bins: np.ndarray) -> np.ndarray:
    """Per-pixel one-hot features ``(S·17·5, rows, cols)`` uint8 (index ``filter·5 + bin``) — the ``φ_i(I(x, y))``
    of Eq. 3 before the strip split."""
    f = bins.shape[0]
    out = np.zeros((f, N_BINS) + bins.shape[1:], np.uint8)
    np.put_along_axis(out, bins[:, None].astype(np.intp), 1, axis=1)
    return out.reshape((f * N_BINS,) + bins.shape[1:])


def strip_counts(bins: np.ndarray, r: int, c: int, n: int, m: int) -> np.ndarray:
    """Bin counts ``(3, S·17, 5)`` float64 of the three strips of rectangle rows ``r..r+n-1``, cols ``c..c+m-1``.

    Computed directly from the bin maps (a histogram per strip): the rectangle's first-step feature vector,
    ``.ravel()`` gives the ``(strip, filter, bin)`` layout of length ``S·255``.
    """
    f = bins.shape[0]
    a, b = strip_bounds(int(n))
    sub = bins[:, r : r + n, c : c + m].astype(np.intp) + (N_BINS * np.arange(f))[:, None, None]
    out = np.empty((N_STRIPS, f * N_BINS))
    for t, (lo, hi) in enumerate(((0, a), (a, b), (b, n))):
        out[t] = np.bincount(sub[:, lo:hi].ravel(), minlength=f * N_BINS)
    return out.reshape(N_STRIPS, f, N_BINS)


def score_maps(bins: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Per-pixel scores ``F_1, F_2, F_3`` ``(3, rows, cols)`` float64: ``F_t(x) = Σ_i w_{t,i} φ_i(x)`` (Eq. 3).

    ``weights`` ``(3, S·17, 5)`` (strip, filter, bin): pixel ``x`` in strip ``t`` scores
    ``Σ_f weights[t, f, bins[f, x]]``. Filters are taken three at a time: their joint bin code (0..124) indexes a
    table of summed weights, so one table look-up adds three filters' weights (the same sum, fewer passes).
    """
    f = bins.shape[0]
    if weights.shape != (N_STRIPS, f, N_BINS):
        raise ValueError(f"weights must have shape {(N_STRIPS, f, N_BINS)}, got {weights.shape}")
    out = np.zeros((N_STRIPS,) + bins.shape[1:])
    k = 0
    while k < f:
        g = min(3, f - k)
        code = bins[k].astype(np.int16)
        lut = weights[:, k]
        for j in range(1, g):
            code = code * N_BINS + bins[k + j]
            lut = (lut[..., :, None] + weights[:, k + j].reshape((N_STRIPS,) + (1,) * j + (N_BINS,)))
        lut = lut.reshape(N_STRIPS, -1)
        for t in range(N_STRIPS):
            out[t] += lut[t].take(code)
        k += g
    return out


def _strip_stats(base: np.ndarray, a: int, b: int, n: int) -> np.ndarray:
    """Mean and median of the base image in each strip, and their ratios (the 12 statistics, see module doc)."""
    stats = np.empty((2, 3))
    for t, (lo, hi) in enumerate(((0, a), (a, b), (b, n))):
        part = base[lo:hi] if hi > lo else base[a:b]  # n < 3: an empty jaw strip takes the middle's statistics
        flat = np.sort(part, axis=None)
        stats[0, t] = flat.mean()
        half = len(flat) // 2
        stats[1, t] = flat[half] if len(flat) % 2 else 0.5 * (flat[half - 1] + flat[half])
    sT, sM, sB = stats.T
    ratios = np.stack([sT / (sM + STAT_EPS), sB / (sM + STAT_EPS), sT * sB / (sM * sM + STAT_EPS)])  # (3, 2)
    return np.concatenate([stats[0], stats[1], ratios.T.ravel()])


def advanced_features(counts: np.ndarray, base_patch: np.ndarray, n: int) -> np.ndarray:
    """The 522 advanced features per channel set (§IV-F) of one rectangle, ``(S·522,)`` float64.

    Parameters
    ----------
    counts : (3, S·17, 5) strip bin counts from :func:`strip_counts`.
    base_patch : (S, n, m) the base images under the rectangle (``Y``; absolute depth in metres).
    n : int, the rectangle's rows (for the strip split).
    """
    a, b = strip_bounds(int(n))
    m = base_patch.shape[2]
    sizes = np.array([a, b - a, n - b], float) * m
    p = counts / np.maximum(sizes, 1.0)[:, None, None]
    pT, pM, pB = p
    ratios = np.stack([pT / (pM + RATIO_EPS), pB / (pM + RATIO_EPS), pT * pB / (pM + RATIO_EPS)])  # (3, S·17, 5)
    n_sets = base_patch.shape[0]
    out = []
    for s in range(n_sets):
        fs = slice(s * N_FILTERS, (s + 1) * N_FILTERS)
        out += [counts[:, fs].ravel(), ratios[:, fs].ravel(), _strip_stats(base_patch[s], a, b, n)]
    return np.concatenate(out)


def feature_names(use_depth: bool, advanced: bool) -> list[str]:
    """Names of the features, in the order of :func:`strip_counts` ``.ravel()`` or :func:`advanced_features`."""
    sets = [("rgb", filters.RGB_FILTER_NAMES)] + ([("depth", filters.DEPTH_FILTER_NAMES)] if use_depth else [])
    strips = ("T", "M", "B")
    if not advanced:
        return [f"{s}:{name}:b{k}:{t}" for t in strips for s, names in sets for name in names for k in range(N_BINS)]
    out = []
    stat_base = {"rgb": "Y", "depth": "depth"}
    for s, names in sets:
        out += [f"{s}:{name}:b{k}:{t}" for t in strips for name in names for k in range(N_BINS)]
        for ratio in ("T/M", "B/M", "T*B/M"):
            out += [f"{s}:{name}:b{k}:{ratio}" for name in names for k in range(N_BINS)]
        base = stat_base[s]
        out += [f"{s}:{base}:{stat}:{t}" for stat in ("mean", "median") for t in strips]
        out += [f"{s}:{base}:{stat}:{ratio}" for stat in ("mean", "median") for ratio in ("T/M", "B/M", "T*B/M2")]
    return out


def to_view_box(params: np.ndarray, prep: Prepared, v: View) -> tuple[int, int, int, int] | None:
    """A full-resolution rectangle (centre form, one row) → integer ``(r, c, n, m)`` in view ``v``'s canvas, its
    angle snapped to ``v.theta``; ``None`` when the box does not lie inside the image (any invalid pixel)."""
    s = prep.scale
    x, y, _, w, h = np.asarray(params, float)
    small = np.array([[(x - (s - 1) / 2) / s, (y - (s - 1) / 2) / s, v.theta, w / s, h / s]])
    r, c, n, m, _ = rect.to_jiang(small, prep.shape)[0]
    n_i, m_i = max(3, int(round(n))), max(1, int(round(m)))
    r_i = int(round(r + (n - n_i) / 2))
    c_i = int(round(c + (m - m_i) / 2))
    rows, cols = v.shape
    if r_i < 0 or c_i < 0 or r_i + n_i > rows or c_i + m_i > cols:
        return None
    if not v.valid[r_i : r_i + n_i, c_i : c_i + m_i].all():
        return None
    return r_i, c_i, n_i, m_i


def from_view_boxes(boxes: np.ndarray, prep: Prepared, theta: float) -> np.ndarray:
    """Integer boxes ``(K, 4)`` ``(r, c, n, m)`` of the canvas for ``theta`` → full-resolution centre form ``(K, 5)``.

    Inverse of :func:`to_view_box` up to rounding: :func:`grasplib.rectangles.from_jiang` on the reduced grid, then
    ``x = s·x' + (s − 1)/2`` (area-averaging pixel centres), ``w = s·n``, ``h = s·m``.
    """
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    if len(boxes) == 0:
        return np.zeros((0, 5))
    j = np.column_stack([boxes, np.full(len(boxes), theta)])
    p = rect.from_jiang(j, prep.shape)
    s = prep.scale
    p[:, 0] = s * p[:, 0] + (s - 1) / 2
    p[:, 1] = s * p[:, 1] + (s - 1) / 2
    p[:, 3] *= s
    p[:, 4] *= s
    return p


def strip_pixels(image: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pixels of one full-resolution rectangle's three strips (top jaw, middle, bottom jaw), for figures.

    ``image`` ``(H, W)`` float; ``params`` one rectangle in centre form. The image is rotated by the rectangle's
    own angle (bilinear, :func:`grasplib.rectangles.rotation`), the rectangle rounded to whole pixels of the
    rotated image and split by :func:`grasplib.search.strip_bounds`. Returns three 1-D float arrays (empty when
    the rectangle leaves the image).
    """
    img = np.asarray(image, np.float32)
    x, y, theta, w, h = np.asarray(params, float)
    affine, (rows, cols) = rect.rotation(theta, img.shape)
    rot = cv2.warpAffine(img, affine, (cols, rows), flags=cv2.INTER_LINEAR, borderValue=np.nan)
    r, c, n, m, _ = rect.to_jiang(np.array([[x, y, theta, w, h]]), img.shape)[0]
    n_i, m_i = max(3, int(round(n))), max(1, int(round(m)))
    r_i, c_i = int(round(r + (n - n_i) / 2)), int(round(c + (m - m_i) / 2))
    if r_i < 0 or c_i < 0 or r_i + n_i > rows or c_i + m_i > cols:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    patch = rot[r_i : r_i + n_i, c_i : c_i + m_i]
    a, b = strip_bounds(n_i)
    return tuple(p.ravel().astype(float) for p in (patch[:a], patch[a:b], patch[b:]))
