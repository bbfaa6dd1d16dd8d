"""The 17-filter bank of Jiang 2011 §IV-E (after Saxena et al. 2008 [2, 36]) and the channels it runs on.

Six oriented edge filters and nine Laws masks are applied to the intensity channel, two averaging filters to the two
colour (chroma) channels: 17 responses per pixel. For the RGB-D variant the same bank runs on depth: the 15 edge and
Laws filters on the normalised depth, and the two averaging filters on the normalised depth at two scales (a depth
map has one channel, so the two "colour" averages become a fine and a coarse local mean of the relative depth).

Channels
--------
* Intensity and chroma: OpenCV's YCrCb of the RGB image, each scaled to ``[0, 1]`` (float32).
* Depth: missing readings (NaN, ``≤ 0`` or non-finite) are filled with the value of the nearest valid pixel
  (Euclidean distance transform, :func:`fill_depth`); the filled depth is then made *relative*,
  ``(depth − median valid depth) × 100`` — centimetres from the scene's median depth (for a table-top view, roughly
  the table) — so that the bank sees shape, not the camera's distance. See :func:`normalise_depth`.

Filters (all ``cv2.filter2D`` correlations, border replicated, responses signed)
--------------------------------------------------------------------------------
* ``edge_0 … edge_150``: 5×5 first derivatives of a Gaussian (σ = 1 px) steered to 0°, 30°, …, 150° — the six
  orientations of the Nevatia–Babu masks Saxena uses. Signed, so together they distinguish the twelve directions of a
  step edge (a dark-to-bright edge at the top of a strip differs from one at its bottom).
* ``laws_L3L3 … laws_S3S3``: the nine 3×3 Laws masks, outer products of ``L3 = [1, 2, 1]`` (level),
  ``E3 = [−1, 0, 1]`` (edge) and ``S3 = [−1, 2, −1]`` (spot); ``L3L3`` is normalised to sum 1 (a local mean).
* ``avg_Cr``, ``avg_Cb`` (RGB) / ``avg_fine``, ``avg_coarse`` (depth): the ``L3L3 / 16`` local mean of the chroma
  channels; on depth, the ``L3L3 / 16`` mean and a 7×7 box mean of the relative depth.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

EDGE_ANGLES_DEG = (0, 30, 60, 90, 120, 150)
LAWS_1D = {"L3": np.array([1.0, 2.0, 1.0]), "E3": np.array([-1.0, 0.0, 1.0]), "S3": np.array([-1.0, 2.0, -1.0])}
RGB_FILTER_NAMES = (
    [f"edge_{a}" for a in EDGE_ANGLES_DEG]
    + [f"laws_{a}{b}" for a in LAWS_1D for b in LAWS_1D]
    + ["avg_Cr", "avg_Cb"]
)
DEPTH_FILTER_NAMES = RGB_FILTER_NAMES[:15] + ["avg_fine", "avg_coarse"]
N_FILTERS = 17
DEPTH_SCALE = 100.0  # metres → centimetres for the relative depth channel


def edge_kernels(size: int = 5, sigma: float = 1.0) -> list[np.ndarray]:
    """The six oriented edge kernels ``(size, size)`` float32: derivative of a Gaussian along 0°, 30°, …, 150°.

    Angle ``a`` is measured from the ``+x`` (column) axis towards ``+y`` (row); each kernel has zero sum and unit
    L1 norm, so a unit step edge across the kernel's direction gives a response of order one.
    """
    half = size // 2
    y, x = np.mgrid[-half : half + 1, -half : half + 1].astype(float)
    g = np.exp(-(x**2 + y**2) / (2 * sigma**2))
    out = []
    for a in np.radians(EDGE_ANGLES_DEG):
        k = (x * np.cos(a) + y * np.sin(a)) * g
        k -= k.mean()
        out.append((k / np.abs(k).sum()).astype(np.float32))
    return out


def laws_kernels() -> list[np.ndarray]:
    """The nine 3×3 Laws masks (float32) in the order ``L3L3, L3E3, L3S3, E3L3, …, S3S3`` (row vector ⊗ column).

    ``L3L3`` is scaled to sum 1 (a local mean); the others are used as they are (each sums to 0).
    """
    out = []
    for a in LAWS_1D.values():
        for b in LAWS_1D.values():
            k = np.outer(a, b)
            out.append((k / k.sum() if k.sum() != 0 else k).astype(np.float32))
    return out


_EDGE = edge_kernels()
_LAWS = laws_kernels()
_AVG3 = (np.outer(LAWS_1D["L3"], LAWS_1D["L3"]) / 16.0).astype(np.float32)
_AVG7 = np.full((7, 7), 1.0 / 49.0, dtype=np.float32)


def _correlate(img: np.ndarray, k: np.ndarray) -> np.ndarray:
    return cv2.filter2D(img, cv2.CV_32F, k, borderType=cv2.BORDER_REPLICATE)


def rgb_channels(rgb: np.ndarray) -> np.ndarray:
    """RGB uint8 ``(H, W, 3)`` → ``(3, H, W)`` float32 ``[Y, Cr, Cb]`` in ``[0, 1]`` (OpenCV's YCrCb)."""
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be H×W×3, got shape {rgb.shape}")
    ycc = cv2.cvtColor(np.ascontiguousarray(rgb, dtype=np.uint8), cv2.COLOR_RGB2YCrCb)
    return np.moveaxis(ycc.astype(np.float32) / 255.0, 2, 0)


def fill_depth(depth: np.ndarray) -> tuple[np.ndarray, int]:
    """Fill missing depth (NaN, non-finite or ``≤ 0``) with the nearest valid pixel's depth.

    Parameters
    ----------
    depth : (H, W) float array, metres.

    Returns
    -------
    filled : (H, W) float32, metres, every pixel valid.
    n_missing : int, how many pixels were filled.

    Raises ``ValueError`` when no pixel is valid (nothing to fill from).
    """
    d = np.asarray(depth, dtype=np.float32)
    bad = ~np.isfinite(d) | (d <= 0)
    n_missing = int(bad.sum())
    if n_missing == 0:
        return d.copy(), 0
    if n_missing == d.size:
        raise ValueError(f"depth map {d.shape} has no valid pixel to fill from")
    idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
    return d[tuple(idx)].astype(np.float32), n_missing


def normalise_depth(filled: np.ndarray) -> np.ndarray:
    """Relative depth ``(filled − median(filled)) × 100`` (centimetres from the median depth), float32 ``(H, W)``."""
    return ((filled - np.median(filled)) * DEPTH_SCALE).astype(np.float32)


def _oriented_and_laws(img: np.ndarray) -> list[np.ndarray]:
    return [_correlate(img, k) for k in _EDGE] + [_correlate(img, k) for k in _LAWS]


def rgb_bank(channels: np.ndarray) -> np.ndarray:
    """The 17 responses ``(17, H, W)`` float32 of ``[Y, Cr, Cb]`` channels ``(3, H, W)`` (order:
    :data:`RGB_FILTER_NAMES`): 6 edges and 9 Laws masks on ``Y``, the local mean of ``Cr`` and of ``Cb``."""
    y, cr, cb = (np.ascontiguousarray(c, dtype=np.float32) for c in channels)
    return np.stack(_oriented_and_laws(y) + [_correlate(cr, _AVG3), _correlate(cb, _AVG3)])


def depth_bank(rel_depth: np.ndarray) -> np.ndarray:
    """The 17 responses ``(17, H, W)`` float32 of a relative depth map (order :data:`DEPTH_FILTER_NAMES`)."""
    d = np.ascontiguousarray(rel_depth, dtype=np.float32)
    return np.stack(_oriented_and_laws(d) + [_correlate(d, _AVG3), _correlate(d, _AVG7)])
