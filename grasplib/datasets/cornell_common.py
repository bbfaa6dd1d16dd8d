"""What the Cornell-layout reader, writer and point-cloud parser share: the format error, file names of the
layout (``NN/pcdNNNN…``, ``backgrounds/pcdbXXXX…``), number and text parsing, and atomic writes."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..camera import KINECT_V1, Intrinsics

IMAGE_SHAPE = (480, 640)  # rows, cols of the Cornell release
Skipped = tuple[str, int, str]  # (file, line, reason)


class CornellFormatError(ValueError):
    """Malformed Cornell-layout input; the message names the file, the line (when there is one) and the
    problem."""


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


def _background_candidates(root: Path, name: str) -> list[Path]:
    compact = name.replace("_", "")
    return [
        root / "backgrounds" / f"{compact}r.png",
        root / "backgrounds" / f"{name}r.png",
        root / f"{compact}r.png",
        root / f"{name}r.png",
    ]


def background_depth_path(background_png: Path) -> Path:
    """The optional depth file ``pcdbXXXXd.tiff`` beside a background image ``pcdbXXXXr.png``."""
    return background_png.with_name(background_png.name[: -len("r.png")] + "d.tiff")


def _nominal_intrinsics(shape: tuple[int, int]) -> Intrinsics:
    """Kinect v1 nominal intrinsics, scaled to an image of another size."""
    rows, cols = shape
    if (rows, cols) == (KINECT_V1.height, KINECT_V1.width):
        return KINECT_V1
    sx, sy = cols / KINECT_V1.width, rows / KINECT_V1.height
    return Intrinsics(KINECT_V1.fx * sx, KINECT_V1.fy * sy, (cols - 1) / 2, (rows - 1) / 2, cols, rows)
