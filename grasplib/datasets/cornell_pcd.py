"""Cornell point clouds ``pcdNNNN.txt`` (PCD v0.7 ascii): reading, writing, and recovering the camera.

The released clouds are in millimetres and not in the optical camera frame; :func:`point_cloud_camera` fits the
projection (or finds none, and takes the range), see :mod:`grasplib.datasets.cornell` for the depth conventions.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg

from ..camera import Intrinsics, depth_to_points, points_to_depth
from .cornell_common import IMAGE_SHAPE, CornellFormatError, _nominal_intrinsics, _parse_number, _read_bytes

PCD_FIELDS = ("x", "y", "z", "rgb", "index")
# A point cloud whose points already satisfy u = fx X/Z + cx, v = fy Y/Z + cy to this RMS (pixels) is taken
# to be in the optical camera frame and its depth is its z exactly; otherwise the camera pose is fitted (DLT).
OPTICAL_FRAME_RMS_PX = 0.75
# A fitted (DLT) camera that reprojects worse than this (pixels) is rejected; the depth is then the range.
MAX_FIT_RMS_PX = 2.0


def read_point_cloud(path: Path | str, shape: tuple[int, int] = IMAGE_SHAPE) -> tuple[np.ndarray, np.ndarray]:
    """Read a Cornell point cloud ``pcdNNNN.txt`` (PCD v0.7, ``DATA ascii``).

    The header (``FIELDS x y z rgb index``, ``POINTS n`` …) is optional; without one the columns are taken to
    be ``x y z rgb index``. Coordinates in the files are **millimetres** (the release's values are several
    hundred to about two thousand); they are returned in **metres**. The ``index`` column is the linear pixel
    index of the point in the ``shape`` image: ``row = index // shape[1]``, ``col = index % shape[1]``.

    Returns
    -------
    points : (N, 3) float32
        ``x, y, z`` in metres, in the file's own frame (see :func:`point_cloud_camera`); NaN rows are kept.
    pixel_index : (N,) int64
        Linear pixel index of each point, unique, in ``[0, rows·cols)``.

    Raises
    ------
    CornellFormatError
        A binary PCD, missing ``x y z index`` fields, a row with the wrong number of columns or a non-number,
        a ``POINTS`` count that disagrees with the rows (a truncated file), an index that is not an integer
        inside the image or that repeats.
    """
    path = Path(path)
    data = _read_bytes(path)
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as e:
        raise CornellFormatError(f"{path}: not an ascii PCD file (byte {e.start} is not ASCII)") from None
    lines = re.split(r"\r\n|\r|\n", text)
    fields: tuple[str, ...] = PCD_FIELDS
    declared_points: int | None = None
    first = len(lines)  # index of the first data line
    for k, raw in enumerate(lines):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        word, rest = line.split()[0].upper(), line.split()[1:]
        if _parse_number(line.split()[0]) is not None:  # a headerless file: the data start here
            first = k
            break
        if word == "FIELDS":
            fields = tuple(f.lower() for f in rest)
        elif word == "POINTS":
            if len(rest) != 1 or not rest[0].isdigit():
                raise CornellFormatError(f"{path} line {k + 1}: bad POINTS line {line!r}")
            declared_points = int(rest[0])
        elif word == "DATA":
            if rest != ["ascii"]:
                raise CornellFormatError(
                    f"{path} line {k + 1}: only 'DATA ascii' PCD files are read, got {line!r}"
                )
            first = k + 1
            break
        elif word not in ("VERSION", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT"):
            raise CornellFormatError(f"{path} line {k + 1}: unknown PCD header line {line!r}")
    missing = [f for f in ("x", "y", "z", "index") if f not in fields]
    if missing:
        raise CornellFormatError(f"{path}: the PCD FIELDS {' '.join(fields)!r} lack {', '.join(missing)}")
    ncols = len(fields)
    body = [ln for ln in lines[first:] if ln.strip()]
    tokens = " ".join(body).split()
    try:
        values = np.array(tokens, dtype=np.float64)
        ok = len(tokens) == ncols * len(body) and not np.any(np.isinf(values))
    except ValueError:
        ok = False
    if not ok:  # find the first bad row to name it
        for k, line in enumerate(lines[first:], start=first + 1):
            t = line.split()
            if t and (len(t) != ncols or any(_parse_number(x) is None for x in t)):
                raise CornellFormatError(
                    f"{path} line {k}: expected {ncols} numbers '{' '.join(fields)}', "
                    f"got {line.strip()[:80]!r}"
                )
        raise CornellFormatError(f"{path}: point data is not a table of {ncols} numbers per row")
    table = values.reshape(-1, ncols)
    if declared_points is not None and declared_points != len(table):
        raise CornellFormatError(
            f"{path}: the header says POINTS {declared_points} but the file holds {len(table)} rows "
            "(truncated?)"
        )
    index = table[:, fields.index("index")]
    n_pixels = int(shape[0]) * int(shape[1])
    bad = ~np.isfinite(index) | (index != np.round(index)) | (index < 0) | (index >= n_pixels)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        line_no = [j + 1 for j in range(first, len(lines)) if lines[j].strip()][k]
        raise CornellFormatError(
            f"{path} line {line_no}: pixel index {index[k]!r} is not an integer in [0, {n_pixels}) "
            f"for an image of {shape[0]}×{shape[1]}"
        )
    pixel_index = index.astype(np.int64)
    uniq, counts = np.unique(pixel_index, return_counts=True)
    if np.any(counts > 1):
        raise CornellFormatError(f"{path}: pixel index {int(uniq[counts > 1][0])} appears more than once")
    xyz = table[:, [fields.index("x"), fields.index("y"), fields.index("z")]]
    return (xyz / 1000.0).astype(np.float32), pixel_index


@dataclass(frozen=True)
class PointCloudCamera:
    """What :func:`point_cloud_camera` recovered: the intrinsics, the pose of the file frame in the camera,
    and the fit.

    ``rotation`` (3×3) and ``translation`` (3,) metres map a file point ``X`` to the optical camera frame ``R
    X + t``; ``frame`` is ``"optical"`` (identity, the file already satisfies the pinhole model) or
    ``"fitted"`` (direct linear transform) or ``"range"`` (no camera fits: depth = ``|X|``); ``rms_px`` the
    reprojection RMS error in pixels; ``points`` how many points were used.
    """

    K: Intrinsics
    rotation: np.ndarray
    translation: np.ndarray
    frame: str
    rms_px: float
    points: int


def _fit_pinhole(xyz: np.ndarray, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
    """Least squares ``u = fx X/Z + cx``, ``v = fy Y/Z + cy`` → ``(fx, fy, cx, cy)`` and the RMS residual
    (px)."""
    a, b = xyz[:, 0] / xyz[:, 2], xyz[:, 1] / xyz[:, 2]
    (fx, cx), *_ = np.linalg.lstsq(np.column_stack([a, np.ones_like(a)]), u, rcond=None)
    (fy, cy), *_ = np.linalg.lstsq(np.column_stack([b, np.ones_like(b)]), v, rcond=None)
    res = np.concatenate([fx * a + cx - u, fy * b + cy - v])
    return np.array([fx, fy, cx, cy]), float(np.sqrt(np.mean(res**2)))


def _fit_dlt(
    xyz: np.ndarray, u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Direct linear transform (Hartley & Zisserman §7.1, normalised) → ``K`` (3×3), ``R`` (3×3), ``t`` (3,),
    or ``None`` when the points do not determine the projection (e.g. all on one plane: the two smallest
    singular values of the DLT system are then alike)."""
    mean, scale = xyz.mean(0), np.sqrt(3) / np.mean(np.linalg.norm(xyz - xyz.mean(0), axis=1))
    T3 = np.diag([scale, scale, scale, 1.0])
    T3[:3, 3] = -scale * mean
    uv = np.column_stack([u, v])
    m2, s2 = uv.mean(0), np.sqrt(2) / np.mean(np.linalg.norm(uv - uv.mean(0), axis=1))
    T2 = np.array([[s2, 0, -s2 * m2[0]], [0, s2, -s2 * m2[1]], [0, 0, 1.0]])
    X = np.column_stack([xyz, np.ones(len(xyz))]) @ T3.T
    x = np.column_stack([uv, np.ones(len(uv))]) @ T2.T
    zeros = np.zeros_like(X)
    A = np.vstack([np.hstack([X, zeros, -x[:, :1] * X]), np.hstack([zeros, X, -x[:, 1:2] * X])])
    _, sv, vt = np.linalg.svd(A, full_matrices=False)
    if sv[-2] < 10 * sv[-1] + 1e-9 * sv[0]:
        return None
    P = vt[-1].reshape(3, 4)
    P = np.linalg.inv(T2) @ P @ T3
    if np.linalg.det(P[:, :3]) < 0:
        P = -P
    K, R = scipy.linalg.rq(P[:, :3])
    signs = np.diag(np.sign(np.diag(K)))
    K, R = K @ signs, signs @ R
    t = np.linalg.solve(K, P[:, 3])
    return K / K[2, 2], R, t


def point_cloud_camera(
    points: np.ndarray, pixel_index: np.ndarray, shape: tuple[int, int] = IMAGE_SHAPE, max_points: int = 20000
) -> tuple[np.ndarray, PointCloudCamera]:
    """Depth map (optical-axis distance) and intrinsics from a point cloud whose points know their pixel.

    If the points already satisfy the pinhole model in their own frame (``u = fx·X/Z + cx``, ``v = fy·Y/Z +
    cy`` by least squares, RMS ≤ ``OPTICAL_FRAME_RMS_PX``) — as the clouds :func:`write_frame` writes do — the
    depth is their ``z`` exactly (:func:`grasplib.camera.points_to_depth`). Otherwise (the released Cornell
    clouds are not in the optical frame) the projection ``P = K [R | t]`` is fitted by the normalised DLT on
    up to ``max_points`` evenly spaced points and the depth is the optical ``z`` of ``R X + t``. If the points
    do not determine a projection (all on one plane) or the fit leaves more than ``MAX_FIT_RMS_PX`` of RMS
    error, the depth is the range ``|X|`` (ggcnn's conversion, as in the shared ``d.tiff``) and ``K`` the
    nominal Kinect v1 intrinsics scaled to ``shape``, flagged ``frame = "range"``. Points with a non-finite
    coordinate are ignored.

    Returns
    -------
    depth : (rows, cols) float32
        Metres along the optical axis (the range for ``frame == "range"``); NaN at pixels without a point.
    camera : PointCloudCamera
        Intrinsics (skew dropped), pose, which model was used and its reprojection RMS in pixels.
    """
    pts = np.asarray(points, dtype=np.float64)
    idx = np.asarray(pixel_index, dtype=np.int64)
    ok = np.all(np.isfinite(pts), axis=1)
    pts, idx = pts[ok], idx[ok]
    if len(pts) < 6:
        raise CornellFormatError(
            f"a point cloud needs at least 6 finite points to fit a camera, got {len(pts)}"
        )
    u, v = (idx % shape[1]).astype(float), (idx // shape[1]).astype(float)
    step = max(1, len(pts) // max_points)
    sub = slice(None, None, step)
    rows, cols = int(shape[0]), int(shape[1])
    if np.all(pts[:, 2] > 0):
        params, rms = _fit_pinhole(pts[sub], u[sub], v[sub])
        if rms <= OPTICAL_FRAME_RMS_PX:
            K = Intrinsics(*(float(p) for p in params), width=cols, height=rows)
            depth = points_to_depth(np.asarray(points)[ok], idx, shape)
            return depth, PointCloudCamera(K, np.eye(3), np.zeros(3), "optical", rms, int(len(pts[sub])))
    fit = _fit_dlt(pts[sub], u[sub], v[sub])
    rms = float("inf")
    if fit is not None:
        Km, R, t = fit
        cam = pts @ R.T + t
        proj = cam[sub] @ Km.T
        with np.errstate(divide="ignore", invalid="ignore"):
            res = np.concatenate([proj[:, 0] / proj[:, 2] - u[sub], proj[:, 1] / proj[:, 2] - v[sub]])
        rms = float(np.sqrt(np.mean(res**2))) if np.all(cam[:, 2] > 0) else float("inf")
    if not rms <= MAX_FIT_RMS_PX:
        depth = points_to_depth(np.linalg.norm(pts, axis=1, keepdims=True) * [0, 0, 1], idx, shape)
        K = _nominal_intrinsics((rows, cols))
        return depth, PointCloudCamera(K, np.eye(3), np.zeros(3), "range", rms, int(len(pts[sub])))
    K = Intrinsics(
        float(Km[0, 0]), float(Km[1, 1]), float(Km[0, 2]), float(Km[1, 2]), width=cols, height=rows
    )
    depth = points_to_depth(cam, idx, shape)
    return depth, PointCloudCamera(K, R, t, "fitted", rms, int(len(pts[sub])))


def format_point_cloud(depth: np.ndarray, K: Intrinsics) -> str:
    """Depth ``H×W`` float32 metres → PCD v0.7 ascii text in the optical camera frame, millimetres.

    One row ``x y z rgb index`` per pixel with a finite, positive depth (others are omitted, so they read back
    as NaN); ``rgb`` is 0 as in the release; numbers in ``repr`` precision, so the depth read back through
    :func:`read_point_cloud` and :func:`point_cloud_camera` equals ``depth`` bit for bit.
    """
    depth = np.asarray(depth, dtype=np.float32)
    valid = np.isfinite(depth) & (depth > 0)
    idx = np.flatnonzero(valid.ravel())
    pts = depth_to_points(depth.astype(np.float64), K).reshape(-1, 3)[idx] * 1000.0
    n = len(idx)
    header = (
        "# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\nTYPE F F F F U\n"
        f"COUNT 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n"
    )
    rows = "".join(
        f"{x!r} {y!r} {z!r} 0 {i}\n" for (x, y, z), i in zip(pts.tolist(), idx.tolist(), strict=True)
    )
    return header + rows
