"""Le, Kamm, Kara, Ng 2010 §III: contact-point candidates from the edge images of depth and intensity.

Contacts (:func:`contact_points`):

1. Edges: OpenCV's Canny (L2 gradient) on the intensity (RGB → grey) and on the depth scaled to 8 bits — the
   optical-axis depth (``Frame.depth_as("z")``) mapped linearly from its ``depth_percentiles`` (1st–99th
   percentile of the frame's valid readings, robust to a few stray ones) to 0–255 and clipped, missing readings
   filled with the nearest valid one so that holes add no edges of their own. Both images are Gaussian-blurred
   (``blur_px``) first; the union of the two edge maps is kept.
2. Restricted to the objects: the mask of :func:`grasplib.segmentation.segment` (or one given), dilated by
   ``mask_dilate_px`` so that the table side of a silhouette's depth edge is kept too; the whole frame when the
   frame has nothing to segment it by.
3. Only pixels with a depth reading within ``contact_window_px`` (:func:`grasplib.features.le.contact_points`:
   a contact's 3-D point is at the nearest depth there): the metric limits below need it.
4. Subsampled deterministically: on a grid of ``cell_px`` cells, the edge pixel nearest each cell's centre; then,
   beyond ``max_contacts``, farthest-point sampling in pixels from the first contact in raster order. The kept
   contacts are in raster order.

Candidates, with metric distances between the contacts' 3-D points:

* **Pairs** (:func:`pairs`, a parallel-jaw hand): two contacts ``min_opening_m``–``max_opening_m`` apart (a
  Panda's 5 mm – 8 cm). The equivalent rectangle (:mod:`grasplib.rectangles`) has its centre at the midpoint,
  its closing direction along the line, its opening the contacts' distance in pixels and its jaw
  ``jaw_fraction`` of that.
* **Triples** (:func:`triples`, a three-finger hand), ordered ``(a, b, lone)``: the same-side pair ``a, b``
  ``spread_m`` apart, its line tilted at most ``max_tilt_deg`` from square to the axis from the lone contact to
  the pair's midpoint, each of ``a`` and ``b`` at least ``triple_min_opening_m`` ahead of the lone contact along
  that axis (the lone contact opposes them), and no two contacts more than ``max_span_m`` apart (§III: "prune
  away any three points that are more than 10cm apart"). The rectangle runs from the lone contact to the pair's
  midpoint, its jaw the pair's spread in pixels or ``jaw_fraction`` of its length, whichever is larger.

Beyond ``max_pairs`` / ``max_triples`` valid candidates, evenly spaced ones of the list (in order of their contacts'
indices) are kept, so that every part of the object keeps some. Everything is deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from scipy import ndimage

from . import rectangles as rect
from . import segmentation
from .features import le as le_features
from .frame import Frame, FrameError


@dataclass(frozen=True)
class CandidateConfig:
    """Every threshold of the candidates (pixels, metres, 8-bit levels); see the module docstring."""

    canny_intensity: tuple[float, float] = (50.0, 150.0)  # Canny hysteresis thresholds on the grey image
    canny_depth: tuple[float, float] = (20.0, 60.0)  # … on the 8-bit depth
    depth_percentiles: tuple[float, float] = (1.0, 99.0)  # the depth range mapped to 0–255
    blur_px: int = 5  # Gaussian kernel before Canny (odd; 1 = none)
    mask_dilate_px: int = 3
    contact_window_px: int = 2
    cell_px: int = 4  # the subsampling grid
    max_contacts: int = 200
    min_opening_m: float = 0.005  # Panda
    max_opening_m: float = 0.08
    max_pairs: int = 2000
    spread_m: tuple[float, float] = (0.01, 0.06)  # a triple's same-side pair
    max_tilt_deg: float = 45.0
    triple_min_opening_m: float = 0.01
    max_span_m: float = 0.12
    max_triples: int = 2000
    jaw_fraction: float = 0.5


DEFAULT = CandidateConfig()
FINGERS = {"parallel": 2, "three-finger": 3}  # the contacts of a candidate for each hand


@dataclass
class Contacts:
    """A frame's contact points: ``xy`` ``(M, 2)`` pixels ``(x, y)``, ``points`` ``(M, 3)`` camera frame metres,
    ``meta`` counts along the way and the mask's source."""

    xy: np.ndarray
    points: np.ndarray
    meta: dict = field(default_factory=dict)


@dataclass
class Candidates:
    """Candidates of ``F`` contacts: ``contacts`` ``(N, F, 2)`` pixels, ``points`` ``(N, F, 3)`` metres,
    ``params`` ``(N, 5)`` and ``corners`` ``(N, 4, 2)`` their equivalent rectangles, ``meta`` counts."""

    contacts: np.ndarray
    points: np.ndarray
    params: np.ndarray
    corners: np.ndarray
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.contacts)


def depth_8bit(z: np.ndarray, percentiles: tuple[float, float] = DEFAULT.depth_percentiles) -> np.ndarray:
    """Depth ``z`` (NaN missing) as uint8: ``percentiles`` of the valid readings → 0 and 255, clipped, holes
    filled with the nearest valid reading."""
    valid = np.isfinite(z)
    lo, hi = np.percentile(z[valid], percentiles)
    hi = max(hi, lo + 1e-3)
    idx = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
    filled = z[tuple(idx)]
    return np.clip(np.rint((filled - lo) / (hi - lo) * 255), 0, 255).astype(np.uint8)


def edge_map(frame: Frame, z: np.ndarray, config: CandidateConfig = DEFAULT) -> np.ndarray:
    """The union of Canny's edges of the 8-bit depth and of the intensity, ``H×W`` bool."""
    grey = cv2.cvtColor(np.ascontiguousarray(frame.rgb), cv2.COLOR_RGB2GRAY)
    d8 = depth_8bit(z, config.depth_percentiles)
    k = int(config.blur_px)
    if k > 1:
        grey, d8 = cv2.GaussianBlur(grey, (k, k), 0), cv2.GaussianBlur(d8, (k, k), 0)
    e = cv2.Canny(grey, *config.canny_intensity, L2gradient=True) > 0
    return e | (cv2.Canny(d8, *config.canny_depth, L2gradient=True) > 0)


def _object_region(frame: Frame, mask: np.ndarray | None, dilate: int) -> tuple[np.ndarray | None, str]:
    if mask is None:
        if not segmentation.has_object_mask(frame):
            return None, "none"
        try:
            seg = segmentation.segment(frame)
        except FrameError:  # e.g. too few readings to fit a support: no mask, not an unusable frame
            return None, "none"
        mask, source = seg.mask, seg.source
    else:
        mask, source = np.asarray(mask, bool), "given"
        if mask.shape != frame.shape:
            raise FrameError(f"frame {frame.name!r}: mask shape {mask.shape} does not match the image {frame.shape}")
    if dilate > 0:
        mask = cv2.dilate(mask.astype(np.uint8), np.ones((2 * dilate + 1,) * 2, np.uint8)) > 0
    return mask, source


def _farthest(xy: np.ndarray, k: int) -> np.ndarray:
    """Indices of ``k`` points of ``xy`` chosen by farthest-point sampling from the first."""
    chosen = [0]
    d = np.sum((xy - xy[0]) ** 2, axis=1)
    for _ in range(k - 1):
        i = int(np.argmax(d))
        chosen.append(i)
        d = np.minimum(d, np.sum((xy - xy[i]) ** 2, axis=1))
    return np.sort(np.array(chosen))


def contact_points(frame: Frame, config: CandidateConfig = DEFAULT, mask: np.ndarray | None = None) -> Contacts:
    """The frame's contact points (module docstring, steps 1–4). Raises :class:`FrameError` naming the frame
    without (valid) depth."""
    z = le_features.depth_z(frame, "Le 2010's candidates")
    edges = edge_map(frame, z, config)
    meta = {"edge_pixels": int(edges.sum())}
    region, meta["mask_source"] = _object_region(frame, mask, config.mask_dilate_px)
    if region is not None:
        edges &= region
    near = le_features.nearest_depth_map(z, config.contact_window_px)
    edges &= np.isfinite(near)
    meta["edge_pixels_kept"] = int(edges.sum())
    rows, cols = np.nonzero(edges)  # raster order
    cell = int(config.cell_px)
    key = (rows // cell) * (frame.shape[1] // cell + 1) + cols // cell
    d2 = (rows % cell - (cell - 1) / 2) ** 2 + (cols % cell - (cell - 1) / 2) ** 2
    order = np.lexsort((d2, key))  # by cell, then nearest the centre, then raster order (stable)
    _, first = np.unique(key[order], return_index=True)
    pick = np.sort(order[first])
    xy = np.column_stack([cols[pick], rows[pick]]).astype(float)
    meta["grid_contacts"] = len(xy)
    if len(xy) > config.max_contacts:
        xy = xy[_farthest(xy, config.max_contacts)]
    meta["contacts"] = len(xy)
    return Contacts(xy, le_features.contact_points(near, frame.K, xy), meta)


def _cap(n: int, cap: int) -> np.ndarray:
    """Evenly spaced indices of ``min(n, cap)`` of ``n`` items."""
    if n <= cap:
        return np.arange(n)
    return np.unique(np.rint(np.linspace(0, n - 1, cap)).astype(int))


def _rectangles(start: np.ndarray, end: np.ndarray, jaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = end - start
    params = np.column_stack([(start + end) / 2, rect.wrap_angle(np.arctan2(d[:, 1], d[:, 0])),
                              np.hypot(d[:, 0], d[:, 1]), jaw])
    return params, rect.centre_to_corners(params) if len(params) else np.zeros((0, 4, 2))


def _configured(config: CandidateConfig, overrides: dict) -> CandidateConfig:
    return replace(config, **overrides) if overrides else config


def pairs(frame: Frame, config: CandidateConfig = DEFAULT, contacts: Contacts | None = None,
          mask: np.ndarray | None = None, **overrides) -> Candidates:
    """Contact pairs of ``frame`` (module docstring); ``overrides`` replace fields of ``config`` (e.g.
    ``max_opening_m=0.1``); ``contacts`` reuses :func:`contact_points`' output."""
    cfg = _configured(config, overrides)
    cp = contacts if contacts is not None else contact_points(frame, cfg, mask)
    P = cp.points
    dist = np.linalg.norm(P[:, None] - P[None], axis=2)
    i, j = np.nonzero(np.triu((dist >= cfg.min_opening_m) & (dist <= cfg.max_opening_m), 1))
    keep = _cap(len(i), cfg.max_pairs)
    meta = {**cp.meta, "valid": len(i), "kept": len(keep)}
    i, j = i[keep], j[keep]
    c = np.stack([cp.xy[i], cp.xy[j]], axis=1)
    w = np.hypot(*(c[:, 1] - c[:, 0]).T)
    params, corners = _rectangles(c[:, 0], c[:, 1], cfg.jaw_fraction * w)
    return Candidates(c, np.stack([P[i], P[j]], axis=1), params, corners, meta)


def triples(frame: Frame, config: CandidateConfig = DEFAULT, contacts: Contacts | None = None,
            mask: np.ndarray | None = None, chunk: int = 1024, **overrides) -> Candidates:
    """Contact triples ``(a, b, lone)`` of ``frame`` (module docstring); ``overrides`` replace fields of
    ``config`` (e.g. ``max_span_m=0.1``); ``contacts`` reuses :func:`contact_points`' output."""
    cfg = _configured(config, overrides)
    cp = contacts if contacts is not None else contact_points(frame, cfg, mask)
    P = cp.points
    m = len(P)
    dist = np.linalg.norm(P[:, None] - P[None], axis=2)
    a, b = np.nonzero(np.triu((dist >= cfg.spread_m[0]) & (dist <= cfg.spread_m[1]), 1))
    found = []
    sin_tilt = np.sin(np.radians(cfg.max_tilt_deg))
    for s in range(0, len(a), chunk):  # spread pairs × every lone contact, a block at a time
        aa, bb = a[s:s + chunk, None], b[s:s + chunk, None]
        k = np.arange(m)[None, :]
        axis = (P[aa] + P[bb]) / 2 - P[k]  # (S, M, 3)
        length = np.linalg.norm(axis, axis=2)
        with np.errstate(invalid="ignore", divide="ignore"):
            u = axis / length[..., None]
            ahead_a = np.einsum("smk,smk->sm", P[aa] - P[k], u)
            ahead_b = np.einsum("smk,smk->sm", P[bb] - P[k], u)
            tilt = np.abs(np.einsum("smk,smk->sm", P[bb] - P[aa], u)) / dist[aa, bb]
        ok = (k != aa) & (k != bb) & (length > 0) & (ahead_a >= cfg.triple_min_opening_m) \
            & (ahead_b >= cfg.triple_min_opening_m) & (tilt <= sin_tilt) \
            & (dist[aa, k] <= cfg.max_span_m) & (dist[bb, k] <= cfg.max_span_m) & (dist[aa, bb] <= cfg.max_span_m)
        si, ki = np.nonzero(ok)
        found.append(np.column_stack([a[s + si], b[s + si], ki]))
    t = np.concatenate(found) if found else np.zeros((0, 3), int)
    keep = _cap(len(t), cfg.max_triples)
    meta = {**cp.meta, "valid": len(t), "kept": len(keep)}
    t = t[keep]
    c = cp.xy[t] if len(t) else np.zeros((0, 3, 2))
    mid = (c[:, 0] + c[:, 1]) / 2
    length = np.hypot(*(mid - c[:, 2]).T)
    jaw = np.maximum(np.hypot(*(c[:, 1] - c[:, 0]).T), cfg.jaw_fraction * length)
    params, corners = _rectangles(c[:, 2], mid, jaw)
    return Candidates(c, P[t] if len(t) else np.zeros((0, 3, 3)), params, corners, meta)


def pair_candidates(frame: Frame, contacts, config: CandidateConfig = DEFAULT) -> Candidates:
    """Given contact pairs ``(N, 2, 2)`` (pixels) as :func:`pairs` makes its candidates: their 3-D points (the
    nearest depth within ``contact_window_px``) and equivalent rectangles."""
    c = np.asarray(contacts, float).reshape(-1, 2, 2)
    near = le_features.nearest_depth_map(le_features.depth_z(frame, "Le 2010's candidates"),
                                         config.contact_window_px)
    P = le_features.contact_points(near, frame.K, c.reshape(-1, 2)).reshape(-1, 2, 3)
    params, corners = _rectangles(c[:, 0], c[:, 1], config.jaw_fraction * np.hypot(*(c[:, 1] - c[:, 0]).T))
    return Candidates(c, P, params, corners, {})


def executed_params(cands: Candidates, fx: float, margin_m: float | None = None) -> np.ndarray:
    """The pairs' rectangles ``(N, 5)`` as the parallel gripper executes them: opened by ``margin_m`` (default the
    simulated dataset's antipodal margin, :class:`grasplib.candidates.CandidateConfig`) beyond each contact, in
    pixels at the contacts' mean depth, so that the plates close onto the contacts rather than land on them."""
    from .candidates import CandidateConfig

    params = np.array(cands.params, float).reshape(-1, 5)
    if len(params) == 0:
        return params
    margin = CandidateConfig().margin if margin_m is None else float(margin_m)
    with np.errstate(invalid="ignore"):
        z = np.nanmean(np.asarray(cands.points, float)[:, :, 2], axis=1)
    params[:, 3] += 2 * margin * fx / z
    return params


def centres(cands: Candidates) -> np.ndarray:
    """Each candidate's centre ``(N, 2)`` pixels: a pair's rectangle centre (its midpoint), a triple's centroid."""
    if cands.contacts.shape[1] == 2:
        return cands.params[:, :2]
    return cands.contacts.mean(axis=1) if len(cands) else np.zeros((0, 2))


def stratified(centres: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices (sorted) of ``n`` of the points ``centres`` ``(N, 2)``: ordered along their principal axis, cut
    into ``n`` equal-count strata, one drawn per stratum; all of them when ``N <= n``."""
    m = len(centres)
    if m <= n:
        return np.arange(m)
    c = np.asarray(centres, float) - np.mean(centres, axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    axis = vecs[:, -1] * np.sign(vecs[np.argmax(np.abs(vecs[:, -1])), -1])  # a fixed sign: fixed strata order
    order = np.argsort(c @ axis, kind="stable")
    return np.sort([s[rng.integers(len(s))] for s in np.array_split(order, n)])
