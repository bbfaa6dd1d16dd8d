"""Jacquard (Depierre, Dellandréa, Chen 2018) views: RGB, perfect and stereo depth, mask and grasps as Frames.

A Jacquard object folder ``ROOT/<object>/`` holds, per view ``N``, the files ``N_<object>_RGB.png``
(1024×1024), ``N_<object>_perfect_depth.tiff`` and ``N_<object>_stereo_depth.tiff`` (float32 metres,
LZW-compressed TIFF, read with tifffile + imagecodecs), ``N_<object>_mask.png`` (0 / 255) and
``N_<object>_grasps.txt``.

Grasp lines are ``x;y;theta;w;h`` (pixels, degrees). Checked by drawing the labels of both shared objects on
their RGB images (and by ``tests/test_jacquard.py``, which requires the rectangles to lie on the object mask):

* ``theta`` is already in the convention of :mod:`grasplib.rectangles`: measured from the image ``+x`` axis
  towards ``+y`` (image ``y`` points down, so a positive angle turns clockwise on screen); it is only
  converted to radians. With ``-theta`` the rectangles of the shared views cross the bars of the objects at
  the wrong angle.
* ``w`` is the opening (jaw to jaw, along the closing direction ``v0→v1``), ``h`` the jaw size: a view repeats
  one ``(x, y, theta, w)`` with several ``h`` that are multiples (1, 1.5, 2, 3 …) of a step of about 13 px,
  the jaw sizes tried in simulation, and ``w`` spans the bar it grasps. Measured on the ten shared views: 88 %
  of the opening's end points (where the jaws start) lie off the object mask, against 59 % with ``-theta`` and
  69 % with ``w`` and ``h`` swapped.

The Jacquard samples publish no camera intrinsics: frames carry a nominal pinhole (:data:`NOMINAL_K`,
principal point at the centre) flagged ``meta["intrinsics"] = "assumed"``; do not use it for metric lifting.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import cv2
import numpy as np
import tifffile

from .. import rectangles as rect
from ..camera import Intrinsics
from ..frame import Frame

IMAGE_SIZE = 1024
# No intrinsics are released with the samples; a 45° vertical field of view is an assumption, flagged in meta.
NOMINAL_K = Intrinsics.from_fov(IMAGE_SIZE, IMAGE_SIZE, 45.0)

_SUFFIXES = {
    "rgb": "_RGB.png",
    "perfect_depth": "_perfect_depth.tiff",
    "stereo_depth": "_stereo_depth.tiff",
    "mask": "_mask.png",
    "grasps": "_grasps.txt",
}
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


class JacquardFormatError(ValueError):
    """Malformed Jacquard input; the message names the file, the line (when there is one) and the problem."""


def _read_bytes(path: Path) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as e:
        raise JacquardFormatError(f"{path}: cannot read ({e.strerror or e})") from None


def read_grasp_params(path: Path | str) -> np.ndarray:
    """``x;y;theta;w;h`` lines → centre form ``(N, 5)`` float64 ``(x, y, theta, w, h)`` of
    :mod:`grasplib.rectangles`: pixels, ``theta`` in radians (the file's degrees, same sign, wrapped to
    ``[-pi/2, pi/2)``), ``w`` opening, ``h`` jaw size. Blank lines are ignored; anything else that is not five
    finite numbers raises."""
    path = Path(path)
    try:
        text = _read_bytes(path).decode("ascii")
    except UnicodeDecodeError as e:
        raise JacquardFormatError(f"{path}: not ASCII text (byte {e.start})") from None
    rows = []
    for no, line in enumerate(re.split(r"\r\n|\r|\n", text), start=1):
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(";")]
        if len(fields) != 5 or not all(_NUMBER.fullmatch(f) for f in fields):
            raise JacquardFormatError(f"{path} line {no}: expected 'x;y;theta;w;h', got {line.strip()!r}")
        values = [float(f) for f in fields]
        if not all(np.isfinite(values)) or values[3] <= 0 or values[4] <= 0:
            raise JacquardFormatError(
                f"{path} line {no}: non-finite or non-positive size in {line.strip()!r}"
            )
        rows.append(values)
    params = np.array(rows, dtype=np.float64).reshape(-1, 5)
    params[:, 2] = rect.wrap_angle(np.radians(params[:, 2]))
    return params


def read_grasps(path: Path | str) -> np.ndarray:
    """A ``_grasps.txt`` file → corners ``(N, 4, 2)`` float64 in our convention (``v0→v1`` along the
    opening)."""
    params = read_grasp_params(path)
    return rect.centre_to_corners(params) if len(params) else np.zeros((0, 4, 2))


def _read_tiff(path: Path, shape: tuple[int, int]) -> np.ndarray:
    try:
        depth = tifffile.imread(io.BytesIO(_read_bytes(path)))
    except Exception as e:  # noqa: BLE001 — tifffile/imagecodecs raise many types on corrupt input
        raise JacquardFormatError(f"{path}: unreadable TIFF ({type(e).__name__}: {e})") from None
    if depth.ndim != 2 or depth.dtype.kind != "f" or depth.shape != tuple(shape):
        raise JacquardFormatError(
            f"{path}: expected float depth {tuple(shape)}, got {depth.dtype} {depth.shape}"
        )
    return depth.astype(np.float32)


def _read_png(path: Path, flags: int) -> np.ndarray:
    data = _read_bytes(path)
    if not data.startswith(b"\x89PNG\r\n\x1a\n") or data.rfind(b"IEND") < len(data) - 64:
        raise JacquardFormatError(f"{path}: not a complete PNG file")
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), flags)
    if img is None:
        raise JacquardFormatError(f"{path}: corrupt PNG (OpenCV cannot decode it)")
    return img


def scan(root: Path | str) -> list[tuple[Path, str]]:
    """Every view under ``root``: sorted ``(object_folder, stem)`` pairs, ``stem`` = ``N_<object>``, for each
    ``*_RGB.png`` in ``root`` or its sub-folders (object folders sorted by name, views by their number)."""
    root = Path(root)
    if not root.is_dir():
        raise JacquardFormatError(f"{root}: not a folder")
    views = []
    for p in sorted(root.glob("*_RGB.png")) + sorted(root.glob("*/*_RGB.png")):
        stem = p.name[: -len("_RGB.png")]
        view = stem.split("_", 1)[0]
        views.append((p.parent, stem, int(view) if view.isdigit() else -1))
    return [(folder, stem) for folder, stem, _ in sorted(views, key=lambda v: (v[0].name, v[2], v[1]))]


def read_frame(folder: Path | str, stem: str) -> Frame:
    """One Jacquard view ``folder/stem_*`` as a :class:`~grasplib.frame.Frame`.

    ``rgb`` uint8 1024×1024×3; ``depth`` the perfect depth (float32 metres, LZW TIFF); ``positives`` the
    grasps (:func:`read_grasps`); ``object_ids`` int32, 1 on the mask, 0 elsewhere; ``K`` :data:`NOMINAL_K`
    scaled to the image (assumed). ``meta``: ``image_id`` (the stem), ``object`` (the id after the view
    number), ``view``, ``stereo_depth`` (float32 metres, NaN where the simulated stereo gives no value, i.e. ≤
    0), ``stereo_invalid`` (that pixel count), ``sources`` (file names), ``intrinsics`` = ``"assumed"``.
    """
    folder = Path(folder)
    files = {k: folder / f"{stem}{s}" for k, s in _SUFFIXES.items()}
    rgb = cv2.cvtColor(_read_png(files["rgb"], cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    shape = rgb.shape[:2]
    depth = _read_tiff(files["perfect_depth"], shape)
    stereo = _read_tiff(files["stereo_depth"], shape)
    invalid = ~(np.isfinite(stereo) & (stereo > 0))
    stereo[invalid] = np.nan
    mask = _read_png(files["mask"], cv2.IMREAD_GRAYSCALE)
    if mask.shape != shape:
        raise JacquardFormatError(
            f"{files['mask']}: mask shape {mask.shape} does not match the RGB image {shape}"
        )
    view, _, obj = stem.partition("_")
    K = NOMINAL_K
    if shape != (K.height, K.width):
        K = Intrinsics(
            K.fx * shape[1] / K.width,
            K.fy * shape[0] / K.height,
            (shape[1] - 1) / 2,
            (shape[0] - 1) / 2,
            shape[1],
            shape[0],
        )
    meta = {
        "image_id": stem,
        "object": obj,
        "view": int(view) if view.isdigit() else view,
        "stereo_depth": stereo,
        "stereo_invalid": int(invalid.sum()),
        "sources": {k: p.name for k, p in files.items()},
        "intrinsics": "assumed",
    }
    return Frame(
        rgb=rgb,
        depth=depth,
        K=K,
        positives=read_grasps(files["grasps"]),
        object_ids=(mask > 0).astype(np.int32),
        meta=meta,
    )


def iter_frames(root: Path | str):
    """Every view of :func:`scan` as a Frame, in order."""
    for folder, stem in scan(root):
        yield read_frame(folder, stem)
