"""The writer of the Cornell layout: images, label files, depth, point clouds, backgrounds and the index, each
written atomically, so that :func:`grasplib.datasets.cornell.read_frame` reads back exactly what was written."""

from __future__ import annotations

import io
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tifffile

from ..files import atomic_write
from ..frame import Frame
from .cornell_common import _background_candidates, _folder_name, _stem, background_depth_path
from .cornell_pcd import format_point_cloud


def format_rectangles(corners: np.ndarray) -> str:
    """Corners ``(N, 4, 2)`` → label-file text, four ``x y`` lines per rectangle, numbers in ``repr``
    precision so :func:`read_rectangles` reads back the same float64 values bit for bit. Non-finite corners
    raise ValueError."""
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 4, 2)
    if not np.all(np.isfinite(c)):
        raise ValueError("rectangle corners must be finite to be written (NaN would be skipped on reading)")
    return "".join(f"{x!r} {y!r}\n" for x, y in c.reshape(-1, 2).tolist())


def _encode_png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError(f"OpenCV could not encode an image of shape {rgb.shape} as PNG")
    return buf.tobytes()


def _encode_tiff(depth: np.ndarray, kind: str) -> bytes:
    buf = io.BytesIO()
    tifffile.imwrite(buf, np.asarray(depth, dtype=np.float32), metadata={"depth": kind})
    return buf.getvalue()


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
    atomic_write(root / "z.txt", "".join(z_lines).encode("ascii"))
    if bm_lines:
        atomic_write(root / "backgroundMapping.txt", "".join(bm_lines).encode("ascii"))


def write_background(root: Path | str, name: str, rgb: np.ndarray, depth: np.ndarray | None = None,
                     depth_kind: str = "z") -> Path:
    """Write the empty-scene image ``name`` (e.g. ``"pcdb_0002"``) as ``ROOT/backgrounds/pcdb0002r.png`` and, when
    ``depth`` (float32 metres ``H×W``) is given, its depth as ``pcdb0002d.tiff`` beside it, tagged with
    ``depth_kind`` like a frame's ``d.tiff`` (the release has no background depth; a simulated export has). A
    background depth left from an earlier write of the same name is removed when ``depth`` is None. Returns the
    PNG's path."""
    path = _background_candidates(Path(root), name)[0]
    atomic_write(path, _encode_png(rgb))
    depth_path = background_depth_path(path)
    if depth is not None:
        atomic_write(depth_path, _encode_tiff(depth, depth_kind))
    else:
        depth_path.unlink(missing_ok=True)
    return path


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
    atomic_write(out["rgb"], _encode_png(frame.rgb))
    atomic_write(out["positives"], format_rectangles(frame.positives).encode("ascii"))
    atomic_write(out["negatives"], format_rectangles(frame.negatives).encode("ascii"))
    depth_path, pcd_path = Path(f"{stem}d.tiff"), Path(f"{stem}.txt")
    if frame.depth is not None:
        atomic_write(depth_path, _encode_tiff(frame.depth, frame.depth_kind))
        out["depth"] = depth_path
    else:
        depth_path.unlink(missing_ok=True)
    if frame.depth is not None and point_cloud:
        atomic_write(pcd_path, format_point_cloud(frame.depth_as("z"), frame.K).encode("ascii"))
        out["point_cloud"] = pcd_path
    else:
        pcd_path.unlink(missing_ok=True)
    if frame.background is not None:
        name = frame.meta.get("background") or f"pcdb_{int(image_id):04d}"
        bg = frame.background
        out["background"] = write_background(root, name, bg.rgb, bg.depth, bg.depth_kind)
    return out
