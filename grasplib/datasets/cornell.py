"""The Cornell grasping dataset (Jiang, Moseson, Saxena 2011): the reader of its folder layout, and the one entry
point to it — the point-cloud parser (:mod:`~grasplib.datasets.cornell_pcd`) and the writer
(:mod:`~grasplib.datasets.cornell_write`) live in their own modules and are reachable from here too.

Layout of a root (the official release, and what :func:`write_frame` produces)::

    ROOT/NN/pcdNNNNr.png      RGB, 640×480 in the release      (folder NN holds the ids NN00–NN99)
    ROOT/NN/pcdNNNNcpos.txt   positive rectangles: 4 lines ``x y`` each (x = column, y = row, pixels)
    ROOT/NN/pcdNNNNcneg.txt   negative rectangles, same format
    ROOT/NN/pcdNNNN.txt       optional point cloud, PCD v0.7 ascii ``x y z rgb index`` in millimetres
    ROOT/NN/pcdNNNNd.tiff     optional depth, float32 metres (not an original file: derived by later work)
    ROOT/backgrounds/pcdbXXXXr.png   empty-scene RGB images
    ROOT/backgrounds/pcdbXXXXd.tiff  optional empty-scene depth (not in the release; a simulated export has it)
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
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tifffile

from ..camera import DEPTH_KINDS
from ..frame import Frame
from .cornell_common import (  # noqa: F401 — IMAGE_SHAPE, Skipped: part of this module's interface
    _ID_RE,
    IMAGE_SHAPE,
    CornellFormatError,
    Skipped,
    _background_candidates,
    _folder_name,
    _nominal_intrinsics,
    _parse_number,
    _read_bytes,
    _relative,
    _stem,
    _text_lines,
    background_depth_path,
)

# The point-cloud parser and the writer live in their own modules; this module is the one entry point to the layout.
from .cornell_pcd import PointCloudCamera, format_point_cloud, point_cloud_camera, read_point_cloud  # noqa: F401
from .cornell_write import IndexRow, format_rectangles, write_background, write_frame, write_index  # noqa: F401

# What an untagged d.tiff holds: the range |X| of each point (ggcnn's conversion, as in ../shared/data/cornell).
DTIFF_DEFAULT_KIND = "range"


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
    mapped: dict[int, tuple[int, str]] = {}  # image id → (line, background) of backgroundMapping.txt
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
            first = mapped.setdefault(image_id, (no, background))
            if first[1] != background:
                raise CornellFormatError(
                    f"{bm} line {no}: image {image_id:04d} has background {background}, line {first[0]} "
                    f"gave it {first[1]}"
                )
            old = entries.get(image_id, IndexEntry(None, None, None))
            if old.background not in (None, background):
                raise CornellFormatError(
                    f"{bm} line {no}: image {image_id:04d} has background {background}, "
                    f"z.txt says {old.background}"
                )
            entries[image_id] = IndexEntry(old.object_id, old.object_name, background)
    return entries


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


def read_frame(root: Path | str, image_id: int, index: dict[int, IndexEntry] | None = None) -> Frame:
    """Read one image of a Cornell-layout root as a :class:`~grasplib.frame.Frame`.

    ``rgb`` from ``pcdNNNNr.png`` (BGR → RGB). ``depth`` float32 metres from ``pcdNNNNd.tiff`` when present
    (``depth_kind`` from its metadata, untagged = ``"range"``: :func:`read_depth_tiff`), else from the point
    cloud ``pcdNNNN.txt`` (optical-axis depth, ``"z"``: :func:`point_cloud_camera`), else ``None``.
    ``K`` fitted to the point cloud when there is one, else the nominal Kinect v1 intrinsics
    (:data:`camera.KINECT_V1`). ``positives`` / ``negatives`` from ``cpos.txt`` / ``cneg.txt`` (an absent file
    means none; it is listed in ``meta["missing"]``). ``background`` the empty-scene Frame named by ``index``
    (default :func:`read_index` of ``root``: ``z.txt`` and ``backgroundMapping.txt``) when its image exists — RGB
    only for the release, with depth when a ``pcdbXXXXd.tiff`` lies beside it (:func:`write_background`); a
    named background whose image is absent means no background (``meta["background_found"]`` False), one of
    another size than the image is a :class:`CornellFormatError`.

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
                bg_depth, bg_kind, bg_depth_path = None, "z", background_depth_path(p)
                if bg_depth_path.exists():
                    bg_depth, bg_kind = read_depth_tiff(bg_depth_path, shape)
                background = Frame(
                    rgb=_read_png(p),
                    depth=bg_depth,
                    K=K,
                    meta={"image_id": entry.background, "source": _relative(p, root),
                          "depth_source": _relative(bg_depth_path, root) if bg_depth is not None else None},
                    depth_kind=bg_kind,
                )
                if background.shape != shape:
                    raise CornellFormatError(f"{p}: background image of {background.shape[1]}×"
                                             f"{background.shape[0]} for an image of {shape[1]}×{shape[0]}")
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
