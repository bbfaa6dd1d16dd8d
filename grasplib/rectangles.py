"""Grasping rectangles (Jiang, Moseson, Saxena 2011, §III): the one geometry convention of the project.

Convention — stated once here and pinned by ``tests/test_rectangles.py``:

* **Pixel axes.** ``x`` is the column, ``y`` the row, both in pixels; integer coordinates are pixel *centres*
  (OpenCV's convention), so pixel ``(row i, col j)`` covers ``[j-0.5, j+0.5] × [i-0.5, i+0.5]``. Image ``y`` points
  down.
* **Corners** ``(N, 4, 2)`` float arrays of ``(x, y)`` in the order of the Cornell label files. The edge
  ``v0→v1`` runs along the gripper's *closing direction* (its length is the opening width ``w``); the edges
  ``v1→v2`` and ``v3→v0`` are where the two gripper plates sit (their length is the jaw size ``h``). This is what the
  released labels show — e.g. ``pcd0100cpos.txt``'s ``v0→v1`` spans across the object, from the table on one side
  to the table on the other — and it is how ggcnn and GR-ConvNet read them; the sentence "the first two vertices are
  one gripper plate" found in some descriptions does not match the files. ``tests/test_cornell_convention.py``
  checks it on the real depth maps (the middle of ``v0→v1`` is nearer the camera than its ends).
* **Centre form** ``(N, 5)``: ``(x, y, theta, w, h)`` — centre, angle of the closing direction ``v0→v1`` measured
  from the ``+x`` axis towards ``+y`` (radians), opening width ``w`` and jaw size ``h`` (pixels). A parallel-jaw
  grasp is unchanged by a half turn, so ``theta`` is wrapped to ``[-pi/2, pi/2)``.
* **Jiang form** ``(N, 5)``: ``(r, c, n, m, theta)`` — the rectangle's upper-left pixel ``(r, c)`` and its size
  ``n`` rows × ``m`` columns in the image rotated by :func:`rotation` for its ``theta``. That rotation turns the
  closing direction into the ``+row`` axis, so the three horizontal strips of §IV-E (top jaw, middle, bottom jaw)
  are row ranges: ``n`` is the opening width and ``m`` the jaw size. Rows ``r .. r+n-1`` cover ``n`` pixels.
* **Units.** Pixels and radians here; metres only after :mod:`grasplib.camera` lifts a rectangle to 3-D.
"""

from __future__ import annotations

import numpy as np
import shapely

HALF_PI = np.pi / 2


def wrap_angle(theta: np.ndarray | float) -> np.ndarray:
    """Wrap grasp angles (radians) to ``[-pi/2, pi/2)``: a parallel-jaw grasp is symmetric under a half turn."""
    return (np.asarray(theta, dtype=float) + HALF_PI) % np.pi - HALF_PI


def angle_difference(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Smallest difference between grasp angles modulo ``pi``, in ``[0, pi/2]`` radians (broadcasts)."""
    return np.abs(wrap_angle(np.asarray(a, dtype=float) - np.asarray(b, dtype=float)))


def _as_corners(corners: np.ndarray) -> np.ndarray:
    c = np.asarray(corners, dtype=float)
    if c.ndim == 2:
        c = c[None]
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise ValueError(f"rectangle corners must have shape (N, 4, 2), got {np.shape(corners)}")
    return c


def _as_params(params: np.ndarray) -> np.ndarray:
    p = np.asarray(params, dtype=float)
    if p.ndim == 1:
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 5:
        raise ValueError(f"rectangle parameters must have shape (N, 5), got {np.shape(params)}")
    return p


def corners_to_centre(corners: np.ndarray) -> np.ndarray:
    """Corners ``(N, 4, 2)`` → centre form ``(N, 5)`` ``(x, y, theta, w, h)``.

    The centre is the mean of the four vertices, ``theta`` and ``w`` come from ``v0→v1`` and ``h`` from ``v1→v2``
    (hand-labelled corners are near-rectangles; this is the rectangle they describe).
    """
    c = _as_corners(corners)
    closing = c[:, 1] - c[:, 0]
    centre = c.mean(axis=1)
    theta = wrap_angle(np.arctan2(closing[:, 1], closing[:, 0]))
    w = np.linalg.norm(closing, axis=1)
    h = np.linalg.norm(c[:, 2] - c[:, 1], axis=1)
    return np.column_stack([centre, theta, w, h])


def centre_to_corners(params: np.ndarray) -> np.ndarray:
    """Centre form ``(N, 5)`` → corners ``(N, 4, 2)`` with ``v0→v1`` along the closing direction."""
    p = _as_params(params)
    x, y, theta, w, h = p.T
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)  # closing direction
    v = np.stack([-np.sin(theta), np.cos(theta)], axis=1)  # along the plates
    hw, hh = (w / 2)[:, None], (h / 2)[:, None]
    ctr = np.stack([x, y], axis=1)
    return np.stack([ctr - u * hw - v * hh, ctr + u * hw - v * hh, ctr + u * hw + v * hh, ctr - u * hw + v * hh], 1)


def rotation(theta: float, image_shape: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, int]]:
    """The image rotation of Jiang §IV-G for grasp angle ``theta``: closing direction → ``+row``.

    Returns ``(A, (rows, cols))``: a ``2×3`` affine map from original pixel ``(x, y)`` to rotated pixel ``(x', y')``
    (usable as is with ``cv2.warpAffine(img, A, (cols, rows))``) and the shape of the rotated canvas, large enough
    to hold the whole image; the image centre maps to the canvas centre.
    """
    rows, cols = int(image_shape[0]), int(image_shape[1])
    alpha = HALF_PI - float(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    rot = np.array([[ca, -sa], [sa, ca]])
    box = np.array([[-0.5, -0.5], [cols - 0.5, -0.5], [cols - 0.5, rows - 0.5], [-0.5, rows - 0.5]]) @ rot.T
    extent = box.max(axis=0) - box.min(axis=0)
    out_cols, out_rows = (int(np.ceil(e - 1e-6)) for e in extent)
    src_c = np.array([(cols - 1) / 2, (rows - 1) / 2])
    dst_c = np.array([(out_cols - 1) / 2, (out_rows - 1) / 2])
    return np.column_stack([rot, dst_c - rot @ src_c]), (out_rows, out_cols)


def _apply(affine: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ affine[:, :2].T + affine[:, 2]


def to_jiang(params: np.ndarray, image_shape: tuple[int, ...]) -> np.ndarray:
    """Centre form ``(N, 5)`` → Jiang form ``(N, 5)`` ``(r, c, n, m, theta)`` in each rectangle's rotated image."""
    p = _as_params(params)
    out = np.empty_like(p)
    for i, (x, y, theta, w, h) in enumerate(p):
        theta = float(wrap_angle(theta))
        affine, _ = rotation(theta, image_shape)
        cx, cy = _apply(affine, np.array([x, y]))
        out[i] = (cy - (w - 1) / 2, cx - (h - 1) / 2, w, h, theta)
    return out


def from_jiang(jiang: np.ndarray, image_shape: tuple[int, ...]) -> np.ndarray:
    """Jiang form ``(N, 5)`` ``(r, c, n, m, theta)`` → centre form ``(N, 5)``; the inverse of :func:`to_jiang`."""
    j = _as_params(jiang)
    out = np.empty_like(j)
    for i, (r, c, n, m, theta) in enumerate(j):
        affine, _ = rotation(theta, image_shape)
        centre_rot = np.array([c + (m - 1) / 2, r + (n - 1) / 2])
        inv = np.linalg.inv(affine[:, :2])
        x, y = inv @ (centre_rot - affine[:, 2])
        out[i] = (x, y, wrap_angle(theta), n, m)
    return out


def polygons(corners: np.ndarray) -> np.ndarray:
    """Shapely polygons ``(N,)`` of rectangle corners; the convex hull, so that any vertex order is valid."""
    return shapely.convex_hull(shapely.polygons(_as_corners(corners)))


def area(corners: np.ndarray) -> np.ndarray:
    """Exact area ``(N,)`` in square pixels of each quadrilateral (convex hull of its corners)."""
    return shapely.area(polygons(corners))


def intersection_area(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Exact intersection areas ``(N, M)`` of every rectangle of ``a`` ``(N, 4, 2)`` with every one of ``b``.

    Convex polygon intersection (GEOS through shapely), not rasterisation.
    """
    pa, pb = polygons(a), polygons(b)
    return shapely.area(shapely.intersection(pa[:, None], pb[None, :]))


def iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Jaccard index ``(N, M)``: ``|A ∩ B| / |A ∪ B|`` for every pair of ``a`` ``(N, 4, 2)`` and ``b`` ``(M, 4, 2)``."""
    inter = intersection_area(a, b)
    union = area(a)[:, None] + area(b)[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, inter / union, 0.0)


def coverage(predicted: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Jiang's overlap ``(N, M)``: ``|G ∩ G*| / |G|``, the fraction of each predicted ``G`` inside each label ``G*``."""
    inter = intersection_area(predicted, labels)
    a = area(predicted)[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(a > 0, inter / a, 0.0)
