"""Object segmentation of a frame: which pixels belong to objects, and from which evidence.

Every method that needs the objects' pixels (the baselines' centroid and candidates, Zhang 2019's segmentation,
point-cloud methods) asks :func:`segment`, which returns the mask together with the *source* it came from, so a
table can say how each frame was segmented. The sources, in the order :func:`segment` tries them:

``"background-depth"``
    Zhang 2019 §3.1, Eq. 6: a pixel is an object pixel when it is nearer than the empty-scene depth frame
    (``frame.background.depth``) by more than ``background_depth_m``. The simulated renders have such a frame.
``"object-ids"``
    The frame's per-pixel object ids (``frame.object_ids > 0``), when it has them and no background depth.
``"plane+colour"``
    Depth and an RGB background image (the real Cornell images of ``01/``): the pixels of either source below —
    high enough above the support surface, or different enough from the background image — inside both
    sources' support regions. The colour finds what is too flat or too dark for the depth, the depth what is as
    white as the table.
``"plane"``
    Depth only: the support surface fitted to the depth; object pixels stand more than ``object_height_m`` above
    it on the camera's side, inside the support's image region.
``"colour"``
    An RGB background image only (the real Cornell images of ``10/``, which have no depth): colour background
    subtraction inside the support region seen in the background image.

The support surface (:func:`support_height`). The depth is converted to the optical-axis kind
(``frame.depth_as("z")``: the shared Cornell ``d.tiff`` files hold the range) and deprojected through
:mod:`grasplib.camera`. A plane is found by RANSAC (:func:`fit_plane_ransac`, inlier band ``ransac_inlier_m``),
refined by least squares and oriented so that the camera is on its positive side. The deprojected Cornell table is
not flat to the sensor's noise — it bows by centimetres across the image (the release gives no intrinsics and its
point clouds are not in the optical frame) — so the height above the plane is corrected by a robust least-squares
polynomial of degree ``surface_degree`` in the pixel coordinates, refitted on the pixels within
``surface_inlier_m`` of it (:func:`fit_surface`). The support's image region is the convex hull of the largest
connected set of pixels within ``surface_inlier_m`` of the surface (the table top: the wall behind it, which also
stands above the plane, and the floor below lie outside), shrunk by ``support_margin_px``. Object pixels are those
whose height, smoothed by a ``height_smoothing_px`` box filter, lies between ``object_height_m`` and
``max_height_m``; components lying along the region's edge (median distance to it under ``edge_band_px``), where the
table's edge bends away from the fitted surface, are dropped. An object overhanging the table's edge in the image
is therefore clipped or missed.

Colour background subtraction (:func:`colour_difference`). Both images are blurred (``colour_blur`` px Gaussian),
the background is scaled per channel by the ratio of the two images' medians (the release's exposures differ by a
few per cent), and a pixel's difference is its largest absolute channel difference (0–255). Object pixels differ
by more than ``colour_threshold``. The support region seen in the background image
(:func:`support_region_from_background`) is the largest connected set of pixels brighter than its Otsu threshold
(the white table and the board behind it), closed and hole-filled, so that people and boxes moving beside the table
between the two shots are not objects. What :func:`segment` derives from a background image alone (this region,
its blurred channels and their medians) is kept for the last few background images it saw, matched by content:
the frames of a dataset share a few.

Every mask is cleaned by a 3×3 morphological opening (except object ids) and loses its connected components
smaller than ``min_pixels``.

How the thresholds (:class:`SegmentationConfig`) were chosen: from the noise of the empty table and of the
background difference, and by eye on overlays of the shared images ``0100``–``0148`` and ``1000``–``1034`` — which
are also the images the baselines are evaluated on (they learn nothing, so every image is a test image) — never by
a grasp metric. ``object_height_m`` (8 mm) lies just above the spread of the smoothed height on the empty
table, away from the objects (a degree-4 surface leaves a narrower spread there than degree 2); ``colour_threshold``
(40) lies above the background difference of the empty table, even under folder ``10/``'s uneven lighting, and well
below that of the objects. ``background_depth_m`` (6 mm) is the simulated renders' threshold, unchanged.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import cv2
import numpy as np

from .camera import deproject
from .frame import Frame, FrameError

#: every source a mask can come from, with what it means (tables print these)
SOURCES = {
    "background-depth": "depth background subtraction against the empty-scene depth frame (Zhang 2019 Eq. 6)",
    "object-ids": "the frame's per-pixel object ids",
    "plane+colour": "height above the support surface fitted to the depth, or colour background subtraction, "
                    "inside both sources' support regions",
    "plane": "height above the support surface fitted to the depth",
    "colour": "colour background subtraction against the empty-scene RGB image",
}
METHODS = ("auto", *SOURCES)


@dataclass(frozen=True)
class SegmentationConfig:
    """Every threshold of :func:`segment` (metres, pixels, 0–255 colour levels); see the module docstring for
    how each was chosen."""

    background_depth_m: float = 0.006  # Zhang Eq. 6 threshold on depth background subtraction
    min_pixels: int = 30  # smallest connected component kept
    ransac_inlier_m: float = 0.03  # RANSAC plane inlier band (wide: the table bows)
    ransac_iterations: int = 200
    ransac_points: int = 5000  # points sampled for RANSAC and the surface fit
    surface_degree: int = 4  # polynomial correction of the plane, in pixel coordinates
    surface_inlier_m: float = 0.01  # support pixels: within this of the fitted surface
    height_smoothing_px: int = 7  # box filter of the height before it is thresholded
    object_height_m: float = 0.008  # object pixels by depth: this far above the surface (smoothed)
    max_height_m: float = 0.5  # higher than this above the support is not an object on it
    support_margin_px: int = 20  # the support's region is shrunk by this (its edges bend away)
    edge_band_px: float = 20.0  # a component whose median distance to the region's edge is less lies along it
    colour_threshold: float = 40.0  # largest channel difference to the background image
    colour_blur: int = 5  # Gaussian blur (odd, pixels) before the colour difference
    seed: int = 0  # RANSAC's generator: a frame's mask does not depend on the frames before it


DEFAULT = SegmentationConfig()


@dataclass
class Segmentation:
    """The object mask of a frame and how it was found.

    ``mask`` bool ``H×W``; ``source`` one of :data:`SOURCES`; ``detail`` JSON-ready numbers of the fit (the
    plane's normal and offset, the support's share of the image, the surface residual) or empty.
    """

    mask: np.ndarray
    source: str
    detail: dict = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------- which source


def has_background_depth(frame: Frame) -> bool:
    """Whether ``frame`` and its empty-scene background both have depth (what :func:`background_subtraction`
    needs)."""
    return frame.background is not None and frame.background.depth is not None and frame.depth is not None


def background_subtraction(frame: Frame, threshold: float) -> np.ndarray:
    """The raw depth background subtraction (Zhang 2019 Eq. 6): pixels ``H×W`` bool nearer than the empty scene by
    more than ``threshold`` metres, both readings valid; the two depths compared in the frame's own kind."""
    bg, d = frame.background.depth_as(frame.depth_kind), frame.depth
    with np.errstate(invalid="ignore"):
        return np.isfinite(bg) & np.isfinite(d) & (bg - d > threshold)


def _has_background_rgb(frame: Frame) -> bool:
    return frame.background is not None and frame.background.rgb.shape == frame.rgb.shape


def available_sources(frame: Frame) -> list[str]:
    """The sources of :data:`SOURCES` that ``frame`` has the inputs for, in :func:`segment`'s order."""
    have = {
        "background-depth": has_background_depth(frame),
        "object-ids": frame.object_ids is not None,
        "plane+colour": frame.depth is not None and _has_background_rgb(frame),
        "plane": frame.depth is not None,
        "colour": _has_background_rgb(frame),
    }
    return [s for s in SOURCES if have[s]]


def source_of(frame: Frame, method: str = "auto") -> str | None:
    """The source :func:`segment` would use for ``frame`` (``method`` ``"auto"`` or a named source), or None
    when the frame lacks its inputs."""
    if method not in METHODS:
        raise ValueError(f"unknown segmentation method {method!r}; known: {', '.join(METHODS)}")
    have = available_sources(frame)
    if method == "auto":
        return have[0] if have else None
    return method if method in have else None


def skip_reason(frame: Frame, method: str = "auto") -> str | None:
    """Why ``frame`` cannot be segmented by ``method`` (the evaluation counts skipped frames by this), or None."""
    if source_of(frame, method) is not None:
        return None
    if method == "auto":
        return "no object mask (needs depth, a background image or object ids)"
    return f"no object mask by {method!r} (the frame lacks its inputs)"


def has_object_mask(frame: Frame) -> bool:
    """Whether :func:`segment` can find ``frame``'s objects by some source."""
    return source_of(frame) is not None


# ---------------------------------------------------------------------------------------------- the sources


def segment(frame: Frame, method: str = "auto", config: SegmentationConfig = DEFAULT) -> Segmentation:
    """The object mask of ``frame`` and the source it came from (module docstring).

    ``method`` ``"auto"`` takes the first source of :data:`SOURCES` the frame has inputs for; a named source is
    used as it is. Raises :class:`grasplib.frame.FrameError` naming the frame when it has the inputs of no (or not
    of that) source, or a depth map with too few valid readings to fit a support.
    """
    source = source_of(frame, method)
    if source is None:
        raise FrameError(f"frame {frame.name!r}: {skip_reason(frame, method)}")
    detail: dict = {}
    if source == "background-depth":
        mask = _open(background_subtraction(frame, config.background_depth_m))
    elif source == "object-ids":
        mask = np.asarray(frame.object_ids) > 0
    elif source == "colour":
        region = _background_region(frame.background.rgb)
        mask = _open(region & _frame_colour_change(frame, config))
        detail = {"support_share": round(float(region.mean()), 4)}
    else:  # "plane" or "plane+colour"
        height, region, detail = support_height(frame, config)
        k = int(config.height_smoothing_px)
        smooth = cv2.blur(np.nan_to_num(height).astype(np.float32), (k, k)) if k > 1 else np.nan_to_num(height)
        mask = (smooth > config.object_height_m) & (smooth < config.max_height_m)
        if source == "plane+colour":
            mask |= _frame_colour_change(frame, config)
            region = region & _background_region(frame.background.rgb)
        mask = drop_along_edge(_open(region & mask), region, config.edge_band_px)
    return Segmentation(drop_small(mask, config.min_pixels), source, detail)


def object_mask(frame: Frame, threshold: float = DEFAULT.background_depth_m,
                min_pixels: int = DEFAULT.min_pixels) -> np.ndarray:
    """Object pixels ``H×W`` bool of ``frame`` by :func:`segment`'s first available source; ``threshold`` is the
    depth background subtraction's (Zhang 2019 Eq. 6, metres). Raises :class:`grasplib.frame.FrameError` when
    nothing can segment the frame."""
    config = SegmentationConfig(background_depth_m=threshold, min_pixels=min_pixels)
    return segment(frame, config=config).mask


def _open(mask: np.ndarray) -> np.ndarray:
    return cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)) > 0


def drop_small(mask: np.ndarray, min_pixels: int) -> np.ndarray:
    """``mask`` without its 8-connected components of fewer than ``min_pixels`` pixels."""
    m = mask.astype(np.uint8)
    out = np.zeros(m.shape, bool)
    x0, y0, bw, bh = cv2.boundingRect(m)  # every component lies inside the mask's bounding box
    if bw == 0:
        return out
    box = (slice(y0, y0 + bh), slice(x0, x0 + bw))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m[box], connectivity=8)
    small = np.nonzero(stats[1:, cv2.CC_STAT_AREA] < min_pixels)[0] + 1
    if len(small) > 64:  # many specks: one lookup over the box beats a cut-out per speck
        keep = np.ones(n, bool)
        keep[0] = False
        keep[small] = False
        out[box] = keep[labels]
        return out
    sub = out[box]
    sub[...] = labels > 0
    for j in small:  # clear each small component inside its own bounding box only
        x, y, w, h = stats[j, :4]
        sub[y:y + h, x:x + w] &= labels[y:y + h, x:x + w] != j
    return out


def drop_along_edge(mask: np.ndarray, region: np.ndarray, band: float) -> np.ndarray:
    """``mask`` without the components whose median distance (pixels) to the edge of ``region`` is below
    ``band``: slivers along the support's edge, where the fitted surface leaves the bent table edge."""
    if band <= 0 or not mask.any():
        return mask
    inside = np.pad(region, 1).astype(np.uint8)
    dist = cv2.distanceTransform(inside, cv2.DIST_L2, 5)[1:-1, 1:-1]
    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    # every component's median at once: the mask's distances sorted by component, then by distance
    lab, d = labels[labels > 0], dist[labels > 0]
    order = np.lexsort((d, lab))
    lab, d = lab[order], d[order]
    count = np.bincount(lab, minlength=n)[1:]
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    lo, hi = d[start + (count - 1) // 2], d[start + count // 2]
    median = np.where(count % 2 == 1, lo, (lo + hi) / np.float32(2))  # np.median's mean of the middle two
    keep = np.zeros(n, bool)
    keep[1:] = median >= band
    return keep[labels]


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected component of ``mask`` (an empty mask stays empty)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def convex_region(mask: np.ndarray) -> np.ndarray:
    """The filled convex hull of ``mask``'s pixels (an empty mask stays empty)."""
    out = np.zeros(mask.shape, np.uint8)
    # the hull's vertices are extreme pixels, all on the outer contours: the hull of those is the hull of all
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if contours:
        cv2.fillConvexPoly(out, cv2.convexHull(np.concatenate(contours)), 1)
    return out > 0


def largest_filled(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected component of ``mask`` with its holes filled (an empty mask stays empty)."""
    big = largest_component(mask)
    if not big.any():
        return big
    # the holes: background pixels not 4-connected to the image border through background
    outside = np.pad(~big, 1, constant_values=True).astype(np.uint8)
    cv2.floodFill(outside, None, (0, 0), 2)
    return big | (outside[1:-1, 1:-1] != 2)


# ------------------------------------------------------------------------------------------ support surface


def fit_plane_ransac(points: np.ndarray, rng: np.random.Generator, inlier: float,
                     iterations: int) -> tuple[np.ndarray, float, np.ndarray]:
    """The plane with the most of ``points`` ``(N, 3)`` (metres) within ``inlier`` of it, by RANSAC, refined by
    least squares on those inliers.

    Returns ``(normal (3,), offset, inliers (N,) bool)`` with ``normal · p + offset`` the signed distance of
    ``p``, oriented so that the origin (the camera centre) is on the positive side. Raises ``ValueError`` for
    fewer than 3 points or when no three of them span a plane.
    """
    p = np.asarray(points, float)
    if len(p) < 3:
        raise ValueError(f"a plane needs at least 3 points, got {len(p)}")
    # every hypothesis drawn first (the generator's draws as one at a time), then all scored in one product
    triples = np.array([rng.choice(len(p), 3, replace=False) for _ in range(int(iterations))], np.int64)
    a, b, c = (p[triples[:, i]] for i in range(3)) if len(triples) else (np.zeros((0, 3)),) * 3
    normal = np.cross(b - a, c - a)
    norm = np.linalg.norm(normal, axis=1)
    ok = norm >= 1e-12
    if not ok.any():
        raise ValueError("no three of the points span a plane (all collinear)")
    normal, a = normal[ok] / norm[ok, None], a[ok]
    offset = -np.einsum("ij,ij->i", normal, a)
    counts = np.empty(len(normal), np.int64)
    for i in range(0, len(normal), 50):  # in blocks: a (50, N) distance matrix at a time
        d = normal[i:i + 50] @ p.T
        counts[i:i + 50] = np.count_nonzero(np.abs(d + offset[i:i + 50, None]) < inlier, axis=1)
    best = int(np.argmax(counts))  # the first of the most inliers, as a sequential loop keeps it
    n, off = normal[best], float(offset[best])
    inliers = np.abs(p @ n + off) < inlier
    centre = p[inliers].mean(axis=0)
    n = np.linalg.svd(p[inliers] - centre, full_matrices=False)[2][-1]  # least-squares normal of the inliers
    off = -float(n @ centre)
    if off < 0:
        n, off = -n, -off
    return n, off, np.abs(p @ n + off) < inlier


def _scaled(u: np.ndarray, v: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates ``(u = col, v = row)`` scaled to about [-1, 1]."""
    return ((np.asarray(u, float) - (shape[1] - 1) / 2) / (shape[1] / 2),
            (np.asarray(v, float) - (shape[0] - 1) / 2) / (shape[0] / 2))


def _exponents(degree: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(degree + 1) for j in range(degree + 1 - i)]


def _poly_design(u: np.ndarray, v: np.ndarray, degree: int, shape: tuple[int, int]) -> np.ndarray:
    """Monomials ``u^i v^j`` (``i + j <= degree``) of pixel coordinates scaled to [-1, 1], ``(N, terms)``."""
    su, sv = _scaled(u, v, shape)
    pu, pv = [np.ones_like(su)], [np.ones_like(sv)]
    for _ in range(degree):  # the powers by products: a float power per monomial costs more than the fit
        pu.append(pu[-1] * su)
        pv.append(pv[-1] * sv)
    return np.column_stack([pu[i] * pv[j] for i, j in _exponents(degree)])


def _poly_image(coef: np.ndarray, degree: int, shape: tuple[int, int]) -> np.ndarray:
    """The polynomial of :func:`_poly_design` with coefficients ``coef`` at every pixel, ``H×W``."""
    su, sv = _scaled(np.arange(shape[1]), np.arange(shape[0]), shape)
    C = np.zeros((degree + 1, degree + 1))
    for c, (i, j) in zip(coef, _exponents(degree), strict=True):
        C[i, j] = c
    return (sv[:, None] ** np.arange(degree + 1)) @ C.T @ (su[:, None] ** np.arange(degree + 1)).T


def fit_surface(u: np.ndarray, v: np.ndarray, h: np.ndarray, shape: tuple[int, int], degree: int,
                inlier: float, start: float) -> tuple[np.ndarray, np.ndarray]:
    """Robust least-squares polynomial ``h ≈ f(u, v)`` of ``degree`` over pixels ``(u, v)``: fitted to the points
    with ``|h| < start``, then refitted twice to those within ``inlier`` of the fit, shrinking the band from
    ``start`` to ``inlier``. Returns the coefficients and the final inliers."""
    keep = np.abs(h) < start
    design = _poly_design(u, v, degree, shape)
    for band in (start, 0.5 * (start + inlier), inlier, inlier):
        if np.count_nonzero(keep) < 3 * (degree + 1) ** 2:
            break
        d = design[keep]  # least squares by the normal equations: 15 unknowns, well-conditioned on [-1, 1]²
        coef = np.linalg.solve(d.T @ d, d.T @ h[keep])
        keep = np.abs(h - design @ coef) < band
    else:
        return coef, keep
    raise ValueError(f"too few support points ({np.count_nonzero(keep)}) to fit a surface of degree {degree}")


def support_height(frame: Frame, config: SegmentationConfig = DEFAULT) -> tuple[np.ndarray, np.ndarray, dict]:
    """Height of every pixel above the support surface (module docstring), on the camera's side.

    Returns ``height`` float ``H×W`` metres (NaN without depth), ``region`` bool ``H×W`` the support's image
    region (holes filled), and ``detail`` (``plane_normal``, ``plane_offset_m``, ``support_share``,
    ``surface_residual_m`` the median absolute residual of the support pixels among the fit's sampled pixels,
    ``ransac_points`` of them: a diagnostic, not worth a selection over the whole image). Raises
    :class:`grasplib.frame.FrameError` naming the frame when it has no depth or too few valid depth pixels.
    """
    if frame.depth is None:
        raise FrameError(f"frame {frame.name!r}: no depth, no support surface to fit")
    z = frame.depth_as("z")
    valid = np.isfinite(z) & (z > 0)
    flat = np.flatnonzero(valid)
    if len(flat) < 3 * (config.surface_degree + 1) ** 2:
        raise FrameError(f"frame {frame.name!r}: {len(flat)} valid depth pixels, too few to fit a support")
    rng = np.random.default_rng(config.seed)
    sample = np.sort(rng.choice(len(flat), min(len(flat), config.ransac_points), replace=False))
    sv, su = np.divmod(flat[sample], z.shape[1])
    pts = deproject(su, sv, z[sv, su], frame.K)
    n, off, _ = fit_plane_ransac(pts, rng, config.ransac_inlier_m, config.ransac_iterations)
    coef, _ = fit_surface(su, sv, pts @ n + off, z.shape, config.surface_degree,
                          config.surface_inlier_m, config.ransac_inlier_m)
    # n · p + off with p = z (ray of the pixel): the ray's n-component is a column term plus a row term, so no
    # H×W×3 point cloud is made
    K = frame.K
    ray = (n[0] * (np.arange(z.shape[1]) - K.cx) / K.fx)[None, :] + (n[1] * (np.arange(z.shape[0]) - K.cy)
                                                                      / K.fy)[:, None] + n[2]
    height = np.where(valid, z * ray, np.nan)
    height += off - _poly_image(coef, config.surface_degree, z.shape)
    with np.errstate(invalid="ignore"):
        on_support = np.abs(height) < config.surface_inlier_m
    region = convex_region(largest_component(on_support))
    if config.support_margin_px > 0:
        m = 2 * int(config.support_margin_px) + 1
        region = cv2.erode(region.astype(np.uint8), np.ones((m, m), np.uint8)) > 0
    residual = np.abs(height[sv, su])
    residual = residual[residual < config.surface_inlier_m]
    detail = {
        "plane_normal": [round(float(x), 4) for x in n],
        "plane_offset_m": round(off, 4),
        "support_share": round(float(region.mean()), 4),
        "surface_residual_m": round(float(np.median(residual)), 4) if len(residual) else None,
    }
    return height, region, detail


# ------------------------------------------------------------------------------------------------- colour


def colour_difference(rgb: np.ndarray, background: np.ndarray, blur: int = DEFAULT.colour_blur) -> np.ndarray:
    """Per-pixel colour difference ``H×W`` float (0–255) of ``rgb`` to the empty-scene ``background`` (both
    uint8 ``H×W×3``): both blurred by a ``blur``-pixel Gaussian (odd; 1 = none), the background scaled per
    channel by the ratio of the two images' medians, then the largest absolute channel difference."""
    if rgb.shape != background.shape:
        raise ValueError(f"image {rgb.shape} and background {background.shape} differ in shape")
    if blur > 1:
        rgb, background = (cv2.GaussianBlur(x, (blur, blur), 0) for x in (rgb, background))
    a, b = rgb.astype(float), background.astype(float)
    gain = np.median(a.reshape(-1, 3), axis=0) / np.maximum(np.median(b.reshape(-1, 3), axis=0), 1.0)
    return np.abs(a - b * gain).max(axis=2)


def colour_change(rgb: np.ndarray, background: np.ndarray, blur: int = DEFAULT.colour_blur,
                  threshold: float = DEFAULT.colour_threshold) -> np.ndarray:
    """Pixels ``H×W`` bool whose :func:`colour_difference` exceeds ``threshold``, the same pixels, computed from
    256 × 256 tables: the medians from histograms and, per channel, whether each (pixel, background) pair of
    levels differs by more than ``threshold``, in the same float64 arithmetic."""
    if rgb.shape != background.shape:
        raise ValueError(f"image {rgb.shape} and background {background.shape} differ in shape")
    return _colour_change(_channels(rgb, blur), _channels(background, blur), threshold)


def _channels(image: np.ndarray, blur: int) -> tuple[list[np.ndarray], np.ndarray]:
    """What :func:`colour_change` needs of one image: its blurred channels and their medians."""
    if blur > 1:
        image = cv2.GaussianBlur(image, (blur, blur), 0)
    image = np.ascontiguousarray(image, np.uint8)
    return list(cv2.split(image)), _medians(image)


def _colour_change(image: tuple[list[np.ndarray], np.ndarray], background: tuple[list[np.ndarray], np.ndarray],
                   threshold: float) -> np.ndarray:
    (channels, median), (bg_channels, bg_median) = image, background
    gain = median / np.maximum(bg_median, 1.0)
    levels = np.arange(256, dtype=float)
    out = np.zeros(channels[0].shape, bool)
    for c, (a, b) in enumerate(zip(channels, bg_channels, strict=True)):
        close = np.abs(levels[:, None] - levels[None, :] * gain[c]) <= threshold  # [pixel level, background level]
        if close.any(axis=0).all():
            # for each background level the pixel levels within the threshold form one interval: two lookups
            lo = np.argmax(close, axis=0).astype(np.uint8)
            hi = (255 - np.argmax(close[::-1], axis=0)).astype(np.uint8)
            out |= (a < cv2.LUT(b, lo)) | (a > cv2.LUT(b, hi))
        else:
            out |= np.take(~close.ravel(), (a.astype(np.intp) << 8) | b)
    return out


def _frame_colour_change(frame: Frame, config: SegmentationConfig) -> np.ndarray:
    """:func:`colour_change` of ``frame`` against its background image, whose part is kept (:func:`_of_background`)."""
    bg, blur = frame.background.rgb, config.colour_blur
    if frame.rgb.shape != bg.shape:
        raise ValueError(f"image {frame.rgb.shape} and background {bg.shape} differ in shape")
    parts = _of_background(bg, f"channels-{blur}", lambda b: _channels(b, blur))
    return _colour_change(_channels(frame.rgb, blur), parts, config.colour_threshold)


def _background_region(background: np.ndarray) -> np.ndarray:
    """:func:`support_region_from_background`, kept per background image (read-only)."""
    return _of_background(background, "region", support_region_from_background)


# what :func:`segment` derived from the empty-scene images it saw last (the frames of a dataset share a few)
_SEEN: OrderedDict[tuple, tuple[np.ndarray, dict]] = OrderedDict()
_SEEN_MAX = 16


def _of_background(image: np.ndarray, name: str, compute):
    """``compute(image)`` for an empty-scene image, computed once per image content: found by a sparse sample of
    the image and confirmed by comparing it whole, so another image never gets its result. Arrays are returned
    read-only."""
    key = (image.shape, image.dtype.str, np.ascontiguousarray(image).reshape(-1)[::4099].tobytes())
    entry = _SEEN.get(key)
    if entry is None or not np.array_equal(entry[0], image):
        entry = _SEEN[key] = (image.copy(), {})
        while len(_SEEN) > _SEEN_MAX:
            _SEEN.popitem(last=False)
    _SEEN.move_to_end(key)
    if name not in entry[1]:
        value = compute(image)
        for a in (value if isinstance(value, tuple) else (value,)):
            for x in (a if isinstance(a, list) else [a]):
                x.flags.writeable = False
        entry[1][name] = value
    return entry[1][name]


def _medians(image: np.ndarray) -> np.ndarray:
    """``np.median`` of each channel of a uint8 ``H×W×3`` image, from its histograms (exact)."""
    n = image.shape[0] * image.shape[1]
    out = np.empty(3)
    for c in range(3):
        cum = np.cumsum(cv2.calcHist([image], [c], None, [256], [0, 256]).ravel().astype(np.int64))
        lo, hi = np.searchsorted(cum, [(n - 1) // 2, n // 2], side="right")  # the middle order statistics
        out[c] = 0.5 * (lo + hi)
    return out


def support_region_from_background(background: np.ndarray) -> np.ndarray:
    """The support's image region seen in an empty-scene RGB image ``H×W×3`` uint8: the largest connected set of
    pixels brighter than the image's Otsu threshold, closed by a 15×15 square and hole-filled."""
    gray = cv2.cvtColor(np.ascontiguousarray(background), cv2.COLOR_RGB2GRAY)
    _, bright = cv2.threshold(gray, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    bright = cv2.morphologyEx(bright, cv2.MORPH_CLOSE, np.ones((15, 15), np.uint8)) > 0
    return largest_filled(bright)


# ------------------------------------------------------------------------------------- shape of a mask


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
