"""Depth maps from the files depth cameras and datasets write, for ``detect`` on images of a user's own camera.

========================  =============================================  ==========================================
file                      values                                         depth kind unless told
========================  =============================================  ==========================================
``.tif`` / ``.tiff`` float  metres (the Cornell ``d.tiff`` convention)     its tifffile tag, else ``"range"``
``.png`` / ``.tif`` 16-bit  integer units × ``unit`` m (default 1 mm: the  ``"z"``
                          Kinect, RealSense, Azure Kinect, OpenNI files)
``.npy``                  float metres, or integer units × ``unit``      ``"z"``
``.txt`` / ``.pcd``       a Cornell point cloud (PCD ascii with each     ``"z"`` (``"range"`` where no camera fits
                          point's pixel index), which also gives ``K``   it: :func:`cornell.point_cloud_camera`)
========================  =============================================  ==========================================

Zero, negative and non-finite values are missing (NaN). Every problem — an unknown extension, an 8-bit or colour
image, a shape other than the RGB image's, a ``unit`` given for a file that already holds metres, a corrupt file —
raises :class:`DepthFileError` naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import tifffile

from ..camera import Intrinsics
from . import cornell

#: metres per unit of an integer depth image when none is given: millimetres, what depth cameras write
DEFAULT_UNIT = 0.001
SUFFIXES = (".tif", ".tiff", ".png", ".npy", ".txt", ".pcd")


class DepthFileError(ValueError):
    """A depth file that cannot be read as a depth map; the message names the file and the problem."""


@dataclass(frozen=True)
class DepthFile:
    """What :func:`read_depth_file` read: ``depth`` float32 ``H×W`` metres (NaN missing), its ``kind``
    (``"z"`` or ``"range"``), the intrinsics ``K`` when the file gives them (a point cloud), else ``None``,
    and ``units`` a short description of how the values were read."""

    depth: np.ndarray
    kind: str
    K: Intrinsics | None
    units: str


def _missing_to_nan(depth: np.ndarray) -> np.ndarray:
    depth = np.asarray(depth, np.float32).copy()
    depth[~(np.isfinite(depth) & (depth > 0))] = np.nan
    return depth


def _integer_depth(values: np.ndarray, unit: float | None) -> DepthFile:
    scale = DEFAULT_UNIT if unit is None else unit
    return DepthFile(_missing_to_nan(values.astype(np.float64) * scale), "z", None, f"integer × {scale:g} m")


def read_depth_file(path: Path | str, shape: tuple[int, int], unit: float | None = None) -> DepthFile:
    """The depth map in ``path`` (see the module docstring for the formats), which must be ``shape`` (rows,
    cols), the RGB image's. ``unit`` (m) is the size of one step of an integer depth image (default
    :data:`DEFAULT_UNIT`); giving it for a file of float metres is an error, not silently ignored."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise DepthFileError(f"{path}: unknown depth file type {path.suffix!r}; expected one of {', '.join(SUFFIXES)}")
    if unit is not None and not (np.isfinite(unit) and unit > 0):
        raise DepthFileError(f"{path}: the depth unit must be a positive number of metres, got {unit}")
    if not path.is_file():
        raise DepthFileError(f"{path}: no such file")
    if suffix in (".txt", ".pcd"):
        out = _point_cloud(path, shape)
    elif suffix == ".npy":
        out = _npy(path, unit)
    else:
        out = _image(path, suffix, unit)
    if out.depth.shape != tuple(shape):
        raise DepthFileError(f"{path}: depth shape {out.depth.shape} does not match the RGB image {tuple(shape)}")
    if unit is not None and not out.units.startswith("integer"):
        raise DepthFileError(f"{path}: holds a {out.units}; a depth unit applies to integer depth images only")
    return out


def _image(path: Path, suffix: str, unit: float | None) -> DepthFile:
    """A float TIFF of metres (through the Cornell reader, which knows its tag), or a 16-bit PNG or TIFF."""
    if suffix in (".tif", ".tiff"):
        try:
            with tifffile.TiffFile(path) as tf:
                dtype = tf.pages[0].dtype
        except Exception as e:  # noqa: BLE001 — tifffile raises many types, all meaning "corrupt"
            raise DepthFileError(f"{path}: unreadable TIFF ({type(e).__name__}: {e})") from None
        if dtype is not None and np.dtype(dtype).kind == "f":
            try:
                depth, kind = cornell.read_depth_tiff(path)
            except cornell.CornellFormatError as e:
                raise DepthFileError(str(e)) from None
            return DepthFile(depth, kind, None, "map of float metres")
        values = tifffile.imread(path)
    else:
        values = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if values is None:
            raise DepthFileError(f"{path}: not a readable PNG")
    if values.ndim != 2:
        raise DepthFileError(f"{path}: a depth image has one channel, this one has shape {values.shape}")
    if values.dtype.kind not in "ui" or values.dtype.itemsize < 2:
        raise DepthFileError(f"{path}: {values.dtype} values are not a depth map (depth cameras write 16-bit "
                             "integers, e.g. millimetres; an 8-bit image is a picture of depth)")
    return _integer_depth(values, unit)


def _npy(path: Path, unit: float | None) -> DepthFile:
    try:
        values = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise DepthFileError(f"{path}: unreadable .npy ({e})") from None
    if values.ndim != 2:
        raise DepthFileError(f"{path}: a depth map is 2-D, this array has shape {values.shape}")
    if values.dtype.kind == "f":
        return DepthFile(_missing_to_nan(values), "z", None, "map of float metres")
    if values.dtype.kind in "ui":
        return _integer_depth(values, unit)
    raise DepthFileError(f"{path}: {values.dtype} values are not a depth map")


def _point_cloud(path: Path, shape: tuple[int, int]) -> DepthFile:
    try:
        points, pixel_index = cornell.read_point_cloud(path, shape)
        depth, cam = cornell.point_cloud_camera(points, pixel_index, shape)
    except cornell.CornellFormatError as e:
        msg = str(e)
        raise DepthFileError(msg if str(path) in msg else f"{path}: {msg}") from None
    return DepthFile(_missing_to_nan(depth), "range" if cam.frame == "range" else "z", cam.K,
                     f"point cloud ({cam.frame} frame, metres)")
