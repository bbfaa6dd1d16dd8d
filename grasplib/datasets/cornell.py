"""The Cornell grasping dataset (Jiang, Moseson, Saxena 2011): reader and writer for its folder layout.

Layout of a root (the official release, and what :func:`write_frame` produces)::

    ROOT/NN/pcdNNNNr.png      RGB, 640×480 in the release      (folder NN holds the ids NN00–NN99)
    ROOT/NN/pcdNNNNcpos.txt   positive rectangles: 4 lines ``x y`` each (x = column, y = row, pixels)
    ROOT/NN/pcdNNNNcneg.txt   negative rectangles, same format
    ROOT/NN/pcdNNNN.txt       optional point cloud, PCD v0.7 ascii ``x y z rgb index`` in millimetres
    ROOT/NN/pcdNNNNd.tiff     optional depth, float32 metres (not an original file: derived by later work)
    ROOT/backgrounds/pcdbXXXXr.png   empty-scene RGB images
    ROOT/z.txt                ``image_id object_id object_name background``, one line per labelled rectangle
    ROOT/backgroundMapping.txt  ``pcdNNNNr.png pcdb_XXXXr.png``, one line per image

A flat folder (``ROOT/pcdNNNNr.png`` …) is accepted too. Corners follow :mod:`grasplib.rectangles` (``v0→v1``
is the closing direction). Everything malformed raises :class:`CornellFormatError`, whose message names the
file, the line when there is one, and the problem; rectangles with a NaN vertex (present in the full release)
are not an error: they are skipped and reported as ``(path, line, reason)``.

Depth conventions found in the data (see ``tests/test_cornell.py``): the released point clouds are in
millimetres, and not in the optical camera frame — the one line of ``pcd0100.txt`` quoted publicly, ``1924.064
-647.111 -119.4176 0 25547``, has its largest coordinate in ``x`` (roughly the viewing direction) for a pixel
in the top-right of the image. The ``d.tiff`` files of ``../shared/data/cornell`` hold the Euclidean norm
``sqrt(x²+y²+z²)/1000`` of those points (ggcnn's conversion; at that pixel they equal it to float32
precision), i.e. the *range* from the camera, not the optical-axis depth ``z`` that :mod:`grasplib.camera`
assumes (range exceeds depth by up to 26 % at the corners with Kinect intrinsics). :func:`read_frame` returns
the depth as stored and says which it is in ``Frame.depth_kind``: ``"range"`` for such a ``d.tiff``, ``"z"`` for
a point cloud (:func:`point_cloud_camera` recovers the optical-axis depth and the intrinsics from a cloud in
either frame) and for a ``d.tiff`` that :func:`write_frame` tagged so. A detector converts to the kind it was
trained on (``Frame.depth_as``), so a model trained on these ``d.tiff`` files reads the release's point clouds
alike.
"""

from __future__ import annotations

import io
import os
import re
import tempfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import scipy.linalg
import tifffile

from ..camera import DEPTH_KINDS, KINECT_V1, Intrinsics, depth_to_points, points_to_depth
from ..frame import Frame

IMAGE_SHAPE = (480, 640)  # rows, cols of the Cornell release
PCD_FIELDS = ("x", "y", "z", "rgb", "index")
# A point cloud whose points already satisfy u = fx X/Z + cx, v = fy Y/Z + cy to this RMS (pixels) is taken
# to be in the optical camera frame and its depth is its z exactly; otherwise the camera pose is fitted (DLT).
OPTICAL_FRAME_RMS_PX = 0.75
# A fitted (DLT) camera that reprojects worse than this (pixels) is rejected; the depth is then the range.
MAX_FIT_RMS_PX = 2.0
# What an untagged d.tiff holds: the range |X| of each point (ggcnn's conversion, as in ../shared/data/cornell).
DTIFF_DEFAULT_KIND = "range"

Skipped = tuple[str, int, str]  # (file, line, reason)


class CornellFormatError(ValueError):
    """Malformed Cornell-layout input; the message names the file, the line (when there is one) and the
    problem."""


# ---------------------------------------------------------------------------------------------------- helpers

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NAN = re.compile(r"[+-]?nan", re.IGNORECASE)
_ID_RE = re.compile(r"pcd(\d{4})r\.png")


def _read_bytes(path: Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as e:
        raise CornellFormatError(f"{path}: cannot read ({e.strerror or e})") from None


def _text_lines(data: bytes, path: Path) -> list[str]:
    """ASCII text split on CRLF, LF or CR."""
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as e:
        raise CornellFormatError(
            f"{path}: not ASCII text (byte {e.start} is 0x{data[e.start]:02x})"
        ) from None
    return re.split(r"\r\n|\r|\n", text)


def _parse_number(token: str) -> float | None:
    """A decimal number or NaN; ``None`` for anything else (inf, words, ``1_0``)."""
    if _NUMBER.fullmatch(token):
        value = float(token)
        return value if np.isfinite(value) else None  # '1e999' overflows to inf
    if _NAN.fullmatch(token):
        return float("nan")
    return None


def _stem(image_id: int) -> str:
    if not 0 <= int(image_id) <= 9999:
        raise ValueError(f"a Cornell image id has four digits (0–9999), got {image_id}")
    return f"pcd{int(image_id):04d}"


def _folder_name(image_id: int) -> str:
    return f"{int(image_id) // 100:02d}"


def _relative(path: Path, root: Path) -> str:
    try:
        return Path(path).relative_to(root).as_posix()
    except ValueError:
        return Path(path).as_posix()


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then ``os.replace`` it: never a half-written
    file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


# ------------------------------------------------------------------------------------------------- rectangles


def read_rectangles(path: Path | str) -> tuple[np.ndarray, list[Skipped]]:
    """Read a ``cpos.txt`` / ``cneg.txt`` label file.

    Four lines ``x y`` per rectangle (x = column, y = row, pixels; the vertex order of the file, which is the
    corner order of :mod:`grasplib.rectangles`, Jiang 2011 §III). CRLF, LF or CR line ends; blank lines (e.g.
    trailing ones) are ignored; the line numbers reported count every line of the file from 1.

    Returns
    -------
    corners : (N, 4, 2) float64
        The rectangles without any NaN vertex, in file order.
    skipped : list of (file, line, reason)
        One entry per rectangle with a NaN vertex (the full release holds some); ``line`` is its first vertex
        line.

    Raises
    ------
    CornellFormatError
        Non-ASCII bytes, a line that is not two numbers, an infinite value, or a vertex count that is not a
        multiple of 4 (the message names the file and the line of the incomplete rectangle).
    """
    path = Path(path)
    vertices: list[tuple[float, float]] = []
    line_of: list[int] = []
    for no, line in enumerate(_text_lines(_read_bytes(path), path), start=1):
        tokens = line.split()
        if not tokens:
            continue
        values = [_parse_number(t) for t in tokens] if len(tokens) == 2 else [None]
        if any(v is None for v in values):
            raise CornellFormatError(f"{path} line {no}: expected two numbers 'x y', got {line.strip()!r}")
        vertices.append((values[0], values[1]))
        line_of.append(no)
    n = len(vertices)
    if n % 4:
        first = line_of[n - n % 4]
        raise CornellFormatError(
            f"{path} line {first}: incomplete rectangle — {n} vertex lines is not a multiple of 4 "
            f"(the rectangle starting at line {first} has {n % 4} vertices)"
        )
    corners = np.array(vertices, dtype=np.float64).reshape(-1, 4, 2)
    has_nan = np.isnan(corners).any(axis=(1, 2))
    skipped = [
        (
            str(path),
            line_of[4 * i],
            f"NaN vertex in the rectangle on lines {line_of[4 * i]}–{line_of[4 * i + 3]}",
        )
        for i in np.flatnonzero(has_nan)
    ]
    return corners[~has_nan], skipped


def format_rectangles(corners: np.ndarray) -> str:
    """Corners ``(N, 4, 2)`` → label-file text, four ``x y`` lines per rectangle, numbers in ``repr``
    precision so :func:`read_rectangles` reads back the same float64 values bit for bit. Non-finite corners
    raise ValueError."""
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    if not np.all(np.isfinite(c)):
        raise ValueError("rectangle corners must be finite to be written (NaN would be skipped on reading)")
    return "".join(f"{x!r} {y!r}\n" for x, y in c.reshape(-1, 2).tolist())


# ------------------------------------------------------------------------------------------------ point cloud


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


# ------------------------------------------------------------------------------------------- images and depth


def _read_png(path: Path) -> np.ndarray:
    """An 8-bit PNG → uint8 ``H×W×3`` RGB; a missing, truncated or undecodable file raises
    CornellFormatError."""
    data = _read_bytes(path)
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        raise CornellFormatError(f"{path}: not a PNG file (bad signature)")
    if data.rfind(b"IEND") < len(data) - 64:
        raise CornellFormatError(f"{path}: truncated PNG (no IEND chunk at the end, {len(data)} bytes)")
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise CornellFormatError(f"{path}: corrupt PNG (OpenCV cannot decode it)")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def _encode_png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError(f"OpenCV could not encode an image of shape {rgb.shape} as PNG")
    return buf.tobytes()


def read_depth_tiff(path: Path | str, shape: tuple[int, int] | None = None) -> tuple[np.ndarray, str]:
    """A ``d.tiff`` depth map → float32 metres ``H×W`` (non-finite and non-positive values become NaN, missing)
    and its kind (:data:`grasplib.camera.DEPTH_KINDS`): what the file's tifffile metadata says (``"depth"``, as
    :func:`write_frame` writes it), else ``"range"``, the convention of the ``d.tiff`` files later work made
    from the release's point clouds (see the module docstring).

    ``shape`` (rows, cols), when given, is the shape the map must have (the RGB image's). An unreadable TIFF,
    an integer or multi-channel image, a wrong shape or an unknown kind raises :class:`CornellFormatError`
    naming the file.
    """
    path = Path(path)
    data = _read_bytes(path)
    try:
        with tifffile.TiffFile(io.BytesIO(data)) as tf:
            depth = tf.asarray()
            meta = tf.shaped_metadata or ({},)
    except Exception as e:  # noqa: BLE001 — tifffile/imagecodecs raise many types, all meaning "corrupt"
        raise CornellFormatError(f"{path}: unreadable TIFF ({type(e).__name__}: {e})") from None
    if depth.size == 0:
        raise CornellFormatError(f"{path}: unreadable TIFF (no image data)")
    if depth.ndim != 2 or depth.dtype.kind != "f":
        raise CornellFormatError(
            f"{path}: expected a 2-D float depth map in metres, got {depth.dtype} {depth.shape}"
        )
    if shape is not None and depth.shape != tuple(shape):
        raise CornellFormatError(
            f"{path}: depth shape {depth.shape} does not match the RGB image {tuple(shape)}"
        )
    kind = meta[0].get("depth", DTIFF_DEFAULT_KIND)
    if kind not in DEPTH_KINDS:
        raise CornellFormatError(f"{path}: depth kind {kind!r} in the TIFF metadata is not one of {DEPTH_KINDS}")
    depth = depth.astype(np.float32)
    depth[~(np.isfinite(depth) & (depth > 0))] = np.nan
    return depth, kind


def _encode_tiff(depth: np.ndarray, kind: str) -> bytes:
    buf = io.BytesIO()
    tifffile.imwrite(buf, np.asarray(depth, dtype=np.float32), metadata={"depth": kind})
    return buf.getvalue()


# ------------------------------------------------------------------------------------------------------ index


@dataclass(frozen=True)
class IndexEntry:
    """What ``z.txt`` / ``backgroundMapping.txt`` say about one image (``None`` where they say nothing).

    ``object_id`` is an int in the release; any other token (e.g. a simulated clutter scene's name) is kept as
    a str.
    """

    object_id: int | str | None
    object_name: str | None
    background: str | None  # e.g. "pcdb_0013"


def read_index(root: Path | str) -> dict[int, IndexEntry]:
    """Read ``ROOT/z.txt`` and ``ROOT/backgroundMapping.txt`` (either may be absent) → ``{image_id:
    IndexEntry}``.

    ``z.txt`` has one line ``image_id object_id object_name background`` per labelled rectangle (the
    background column may be absent); the lines of one image must agree. ``backgroundMapping.txt`` has
    ``pcdNNNNr.png pcdb_XXXXr.png`` per image; where both files name a background they must agree.
    """
    root = Path(root)
    entries: dict[int, IndexEntry] = {}
    z = root / "z.txt"
    if z.exists():
        for no, line in enumerate(_text_lines(_read_bytes(z), z), start=1):
            t = line.split()
            if not t:
                continue
            if len(t) not in (3, 4) or not t[0].isdigit():
                raise CornellFormatError(
                    f"{z} line {no}: expected 'image_id object_id object_name background', "
                    f"got {line.strip()!r}"
                )
            object_id = int(t[1]) if re.fullmatch(r"-?\d+", t[1]) else t[1]
            e = IndexEntry(object_id, t[2], t[3] if len(t) == 4 else None)
            old = entries.setdefault(int(t[0]), e)
            if old != e:
                raise CornellFormatError(
                    f"{z} line {no}: image {t[0]} was listed before as {old}, now as {e}"
                )
    bm = root / "backgroundMapping.txt"
    if bm.exists():
        for no, line in enumerate(_text_lines(_read_bytes(bm), bm), start=1):
            t = line.split()
            if not t:
                continue
            m = _ID_RE.fullmatch(t[0]) if len(t) == 2 else None
            if m is None or not t[1].endswith("r.png"):
                raise CornellFormatError(
                    f"{bm} line {no}: expected 'pcdNNNNr.png pcdb_XXXXr.png', got {line.strip()!r}"
                )
            image_id, background = int(m.group(1)), t[1][: -len("r.png")]
            old = entries.get(image_id, IndexEntry(None, None, None))
            if old.background not in (None, background):
                raise CornellFormatError(
                    f"{bm} line {no}: image {image_id:04d} has background {background}, "
                    f"z.txt says {old.background}"
                )
            entries[image_id] = IndexEntry(old.object_id, old.object_name, background)
    return entries


@dataclass(frozen=True)
class IndexRow:
    """One image's line for :func:`write_index`."""

    image_id: int
    object_id: int | str
    object_name: str
    background: str | None = None


def write_index(root: Path | str, rows: Iterable[IndexRow | tuple]) -> None:
    """Write ``ROOT/z.txt`` and (when some row has a background) ``ROOT/backgroundMapping.txt``, atomically.

    ``rows`` are :class:`IndexRow` or tuples ``(image_id, object_id, object_name[, background])``, one per
    image (the release repeats a line per rectangle; :func:`read_index` reads either). ``object_id`` is an int
    (the release) or a str token (read back as a str unless it is all digits). Names and ids must be non-empty
    printable ASCII without whitespace; ``background`` is a name like ``"pcdb_0002"`` whose image
    :func:`write_background` writes. Lines are sorted by image id.
    """
    root = Path(root)
    rows = sorted((r if isinstance(r, IndexRow) else IndexRow(*r) for r in rows), key=lambda r: r.image_id)
    ids = [r.image_id for r in rows]
    if len(set(ids)) != len(ids):
        raise ValueError("write_index: an image id appears in more than one row")
    z_lines, bm_lines = [], []
    for r in rows:
        for name in (str(r.object_id), r.object_name, r.background):
            if name is not None and not re.fullmatch(r"[!-~]+", name):
                raise ValueError(
                    f"write_index: ids and names must be non-empty printable ASCII without whitespace, "
                    f"got {name!r} (image {r.image_id})"
                )
        stem = _stem(r.image_id)
        tail = f" {r.background}" if r.background is not None else ""
        z_lines.append(f"{stem[3:]} {r.object_id} {r.object_name}{tail}\n")
        if r.background is not None:
            bm_lines.append(f"{stem}r.png {r.background}r.png\n")
    _atomic_write(root / "z.txt", "".join(z_lines).encode("ascii"))
    if bm_lines:
        _atomic_write(root / "backgroundMapping.txt", "".join(bm_lines).encode("ascii"))


def _background_candidates(root: Path, name: str) -> list[Path]:
    compact = name.replace("_", "")
    return [
        root / "backgrounds" / f"{compact}r.png",
        root / "backgrounds" / f"{name}r.png",
        root / f"{compact}r.png",
        root / f"{name}r.png",
    ]


def write_background(root: Path | str, name: str, rgb: np.ndarray) -> Path:
    """Write the empty-scene image ``name`` (e.g. ``"pcdb_0002"``) as ``ROOT/backgrounds/pcdb0002r.png``."""
    path = _background_candidates(Path(root), name)[0]
    _atomic_write(path, _encode_png(rgb))
    return path


# ----------------------------------------------------------------------------------------------------- frames


def scan(root: Path | str) -> list[int]:
    """Sorted image ids of a Cornell-layout root: ``ROOT/NN/pcdNNNNr.png`` (folder ``NN`` = id // 100) or a
    flat ``ROOT/pcdNNNNr.png``. An image in the wrong ``NN`` folder or present twice raises
    CornellFormatError."""
    root = Path(root)
    if not root.is_dir():
        raise CornellFormatError(f"{root}: not a folder")
    found: dict[int, Path] = {}
    for p in sorted(root.glob("pcd[0-9][0-9][0-9][0-9]r.png")) + sorted(
        root.glob("*/pcd[0-9][0-9][0-9][0-9]r.png")
    ):
        image_id = int(_ID_RE.fullmatch(p.name).group(1))
        if p.parent != root and p.parent.name != _folder_name(image_id):
            raise CornellFormatError(
                f"{p}: image {image_id:04d} belongs in folder {_folder_name(image_id)}/ (Cornell layout), "
                f"not {p.parent.name}/"
            )
        if image_id in found:
            raise CornellFormatError(f"{p}: image {image_id:04d} also exists as {found[image_id]}")
        found[image_id] = p
    return sorted(found)


def _image_folder(root: Path, image_id: int) -> Path:
    stem = _stem(image_id)
    for folder in (root / _folder_name(image_id), root):
        if (folder / f"{stem}r.png").exists():
            return folder
    raise CornellFormatError(f"{root / _folder_name(image_id) / (stem + 'r.png')}: missing RGB image")


def _nominal_intrinsics(shape: tuple[int, int]) -> Intrinsics:
    """Kinect v1 nominal intrinsics, scaled to an image of another size."""
    rows, cols = shape
    if (rows, cols) == (KINECT_V1.height, KINECT_V1.width):
        return KINECT_V1
    sx, sy = cols / KINECT_V1.width, rows / KINECT_V1.height
    return Intrinsics(KINECT_V1.fx * sx, KINECT_V1.fy * sy, (cols - 1) / 2, (rows - 1) / 2, cols, rows)


def read_frame(root: Path | str, image_id: int, index: dict[int, IndexEntry] | None = None) -> Frame:
    """Read one image of a Cornell-layout root as a :class:`~grasplib.frame.Frame`.

    ``rgb`` from ``pcdNNNNr.png`` (BGR → RGB). ``depth`` float32 metres from ``pcdNNNNd.tiff`` when present
    (``depth_kind`` from its metadata, untagged = ``"range"``: :func:`read_depth_tiff`), else from the point
    cloud ``pcdNNNN.txt`` (optical-axis depth, ``"z"``: :func:`point_cloud_camera`), else ``None``.
    ``K`` fitted to the point cloud when there is one, else the nominal Kinect v1 intrinsics
    (:data:`camera.KINECT_V1`). ``positives`` / ``negatives`` from ``cpos.txt`` / ``cneg.txt`` (an absent file
    means none; it is listed in ``meta["missing"]``). ``background`` the empty-scene Frame (RGB only) named by
    ``index`` (default :func:`read_index` of ``root``) when its image exists.

    ``meta``: ``image_id``, ``object_id``, ``object_name``, ``background`` (name or None), ``sources`` (file
    role → path relative to ``root``, None if absent), ``skipped`` (``(file, line, reason)`` with relative
    files), ``missing`` (relative label files absent), ``depth_source`` (``"d.tiff"``, ``"point_cloud"`` or
    None), ``intrinsics`` (``"point_cloud"`` or ``"kinect_v1_nominal"``) and, with a point cloud,
    ``point_cloud_frame`` and ``point_cloud_rms_px``.
    """
    root = Path(root)
    image_id = int(image_id)
    folder = _image_folder(root, image_id)
    stem = folder / _stem(image_id)
    files = {
        "rgb": Path(f"{stem}r.png"),
        "depth": Path(f"{stem}d.tiff"),
        "point_cloud": Path(f"{stem}.txt"),
        "positives": Path(f"{stem}cpos.txt"),
        "negatives": Path(f"{stem}cneg.txt"),
    }
    rgb = _read_png(files["rgb"])
    shape = rgb.shape[:2]
    meta: dict = {"image_id": image_id}
    K, depth, depth_source, depth_kind = _nominal_intrinsics(shape), None, None, "z"
    meta["intrinsics"] = "kinect_v1_nominal"
    if files["point_cloud"].exists():
        points, pixel_index = read_point_cloud(files["point_cloud"], shape)
        try:
            depth, cam = point_cloud_camera(points, pixel_index, shape)
        except CornellFormatError as e:
            raise CornellFormatError(f"{files['point_cloud']}: {e}") from None
        K, depth_source = cam.K, "point_cloud"
        depth_kind = "range" if cam.frame == "range" else "z"
        meta.update(
            intrinsics="point_cloud", point_cloud_frame=cam.frame, point_cloud_rms_px=round(cam.rms_px, 4)
        )
    if files["depth"].exists():
        (depth, depth_kind), depth_source = read_depth_tiff(files["depth"], shape), "d.tiff"
    labels, skipped, missing = {}, [], []
    for role in ("positives", "negatives"):
        if files[role].exists():
            labels[role], s = read_rectangles(files[role])
            skipped += [(_relative(Path(f), root), line, reason) for f, line, reason in s]
        else:
            labels[role] = np.zeros((0, 4, 2))
            missing.append(_relative(files[role], root))
    index = read_index(root) if index is None else index
    entry = index.get(image_id, IndexEntry(None, None, None))
    background = None
    if entry.background is not None:
        for p in _background_candidates(root, entry.background):
            if p.exists():
                background = Frame(
                    rgb=_read_png(p),
                    depth=None,
                    K=K,
                    meta={"image_id": entry.background, "source": _relative(p, root)},
                )
                break
    meta.update(
        object_id=entry.object_id,
        object_name=entry.object_name,
        background=entry.background,
        background_found=background is not None if entry.background is not None else None,
        sources={role: (_relative(p, root) if p.exists() else None) for role, p in files.items()},
        skipped=skipped,
        missing=missing,
        depth_source=depth_source,
    )
    if depth is not None and depth.shape != shape:  # read_depth_tiff checks the TIFF; this guards the cloud
        raise CornellFormatError(f"{files['point_cloud']}: depth shape {depth.shape} does not match {shape}")
    return Frame(
        rgb=rgb,
        depth=depth,
        K=K,
        positives=labels["positives"],
        negatives=labels["negatives"],
        background=background,
        meta=meta,
        depth_kind=depth_kind,
    )


def skipped_rectangles(frame: Frame) -> list[dict]:
    """The rectangles :func:`read_frame` skipped in ``frame``'s label files (a NaN vertex), as ``{file, line,
    reason}`` with the file relative to the root; empty for a frame from elsewhere."""
    return [{"file": f, "line": line, "reason": reason} for f, line, reason in frame.meta.get("skipped", [])]


def iter_frames(root: Path | str) -> Iterator[Frame]:
    """Every image of ``root`` in :func:`scan` order, as :func:`read_frame` Frames (the index is read
    once)."""
    root = Path(root)
    index = read_index(root)
    for image_id in scan(root):
        yield read_frame(root, image_id, index=index)


def write_frame(root: Path | str, frame: Frame, image_id: int, point_cloud: bool = True) -> dict[str, Path]:
    """Write ``frame`` into the Cornell layout under ``root``; :func:`read_frame` reads it back exactly.

    Writes ``ROOT/NN/pcdNNNNr.png`` (lossless), ``cpos.txt`` / ``cneg.txt`` (``repr`` precision: read back bit
    for bit; empty files when there are no rectangles), and when ``frame.depth`` is not None ``pcdNNNNd.tiff``
    (float32 metres as they are, tagged with ``frame.depth_kind`` in tifffile's metadata) plus, if
    ``point_cloud``, ``pcdNNNN.txt`` (PCD v0.7 ascii, millimetres, optical camera frame of ``frame.K``, pixels
    with NaN or non-positive depth omitted). A depth or point-cloud file
    left from an earlier write of the same id that this frame does not have is removed. If
    ``frame.background`` is set it is written with :func:`write_background` under ``frame.meta["background"]``
    (default ``pcdb_NNNN``); the link from image to background and the object id / name are the index's job:
    call :func:`write_index` once for the root. Every file is written atomically (temporary name in the same
    folder, then ``os.replace``).

    Returns the written paths by role (``rgb``, ``positives``, ``negatives``, ``depth``, ``point_cloud``,
    ``background``).
    """
    root = Path(root)
    stem = root / _folder_name(image_id) / _stem(image_id)
    out = {
        "rgb": Path(f"{stem}r.png"),
        "positives": Path(f"{stem}cpos.txt"),
        "negatives": Path(f"{stem}cneg.txt"),
    }
    _atomic_write(out["rgb"], _encode_png(frame.rgb))
    _atomic_write(out["positives"], format_rectangles(frame.positives).encode("ascii"))
    _atomic_write(out["negatives"], format_rectangles(frame.negatives).encode("ascii"))
    depth_path, pcd_path = Path(f"{stem}d.tiff"), Path(f"{stem}.txt")
    if frame.depth is not None:
        _atomic_write(depth_path, _encode_tiff(frame.depth, frame.depth_kind))
        out["depth"] = depth_path
    else:
        depth_path.unlink(missing_ok=True)
    if frame.depth is not None and point_cloud:
        _atomic_write(pcd_path, format_point_cloud(frame.depth_as("z"), frame.K).encode("ascii"))
        out["point_cloud"] = pcd_path
    else:
        pcd_path.unlink(missing_ok=True)
    if frame.background is not None:
        name = frame.meta.get("background") or f"pcdb_{int(image_id):04d}"
        out["background"] = write_background(root, name, frame.background.rgb)
    return out
