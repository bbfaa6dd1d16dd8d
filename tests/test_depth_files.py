"""Depth maps from camera and dataset files (``grasplib.datasets.depth_files``): each format reads back to the same
metres, with the kind its convention implies, and every bad file is refused naming it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import tifffile

from grasplib import paths
from grasplib.camera import KINECT_V1
from grasplib.datasets import cornell
from grasplib.datasets.depth_files import DepthFileError, read_depth_file

SHAPE = (480, 640)


@pytest.fixture(scope="module")
def z():
    """A real depth map (pcd0110, range in the shared d.tiff) as z along the axis, metres."""
    return cornell.read_frame(paths.cornell_root(), 110).depth_as("z")


def _close(a, b, tol):
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.nanmax(np.abs(a - b)) <= tol


def test_a_16_bit_png_of_millimetres_reads_as_z_metres_with_zero_missing(tmp_path, z):
    mm = np.nan_to_num(np.round(z * 1000), nan=0).astype(np.uint16)
    mm[:5, :5] = 0  # the sensor's "no return"
    f = tmp_path / "depth.png"
    cv2.imwrite(str(f), mm)
    d = read_depth_file(f, SHAPE)
    assert d.kind == "z" and d.K is None and d.depth.dtype == np.float32
    assert np.isnan(d.depth[:5, :5]).all()
    want = z.copy()
    want[:5, :5] = np.nan
    _close(d.depth, want, 0.0005 + 1e-6)  # rounded to the millimetre


def test_the_unit_of_an_integer_image_is_a_parameter(tmp_path, z):
    steps = np.nan_to_num(np.round(z * 10000), nan=0).astype(np.uint16)  # tenths of a millimetre
    writers = {"d.png": lambda f: cv2.imwrite(str(f), steps), "d.tif": lambda f: tifffile.imwrite(f, steps),
               "d.npy": lambda f: np.save(f, steps)}
    for name, write in writers.items():
        write(tmp_path / name)
        d = read_depth_file(tmp_path / name, SHAPE, unit=1e-4)
        _close(d.depth, z, 0.00005 + 1e-6)
        # read with the default unit (mm) the same file is ten times too far: the unit is not guessed
        assert np.nanmedian(read_depth_file(tmp_path / name, SHAPE).depth) > 5


def test_float_files_hold_metres_and_a_unit_for_them_is_refused(tmp_path, z):
    np.save(tmp_path / "d.npy", z)
    assert read_depth_file(tmp_path / "d.npy", SHAPE).kind == "z"
    _close(read_depth_file(tmp_path / "d.npy", SHAPE).depth, z, 0)
    tiff = paths.cornell_root() / "01" / "pcd0110d.tiff"
    d = read_depth_file(tiff, SHAPE)
    assert d.kind == "range"  # an untagged float TIFF: the Cornell d.tiff convention
    for f in (tmp_path / "d.npy", tiff):
        with pytest.raises(DepthFileError, match=f"{f.name}.*float metres.*integer depth images only"):
            read_depth_file(f, SHAPE, unit=0.001)


def test_a_point_cloud_gives_depth_and_intrinsics(tmp_path, z):
    f = tmp_path / "pcd0110.txt"
    f.write_text(cornell.format_point_cloud(z, KINECT_V1))
    d = read_depth_file(f, SHAPE)
    assert d.kind == "z" and d.K is not None
    assert abs(d.K.fx - KINECT_V1.fx) < 0.5
    _close(d.depth, z, 1e-4)


@pytest.mark.parametrize("make, problem", [
    (lambda f: cv2.imwrite(str(f.with_suffix(".png")), np.zeros((480, 640), np.uint8)), "uint8 values are not"),
    (lambda f: cv2.imwrite(str(f.with_suffix(".png")), np.zeros((480, 640, 3), np.uint16)), "one channel"),
    (lambda f: cv2.imwrite(str(f.with_suffix(".png")), np.zeros((240, 320), np.uint16)), r"shape \(240, 320\)"),
    (lambda f: f.with_suffix(".png").write_bytes(b"\x89PNG\r\n\x1a\n garbage"), "not a readable PNG"),
    (lambda f: f.with_suffix(".tif").write_bytes(b"II*\x00 garbage"), "unreadable TIFF"),
    (lambda f: f.with_suffix(".npy").write_bytes(b"not numpy"), "unreadable .npy"),
    (lambda f: np.save(f.with_suffix(".npy"), np.zeros((2, 480, 640))), "2-D"),
    (lambda f: f.with_suffix(".exr").write_bytes(b""), "unknown depth file type"),
    (lambda f: f.with_suffix(".txt").write_text("1 2 3\n"), "line 1: expected 5 numbers"),
])
def test_a_bad_depth_file_is_refused_naming_it(tmp_path, make, problem):
    make(tmp_path / "bad")
    [f] = list(tmp_path.iterdir())
    with pytest.raises(DepthFileError, match=problem) as e:
        read_depth_file(f, SHAPE)
    assert str(f) in str(e.value)


def test_a_missing_file_and_a_bad_unit_are_refused(tmp_path):
    with pytest.raises(DepthFileError, match="no such file"):
        read_depth_file(tmp_path / "none.png", SHAPE)
    with pytest.raises(DepthFileError, match="positive number of metres"):
        read_depth_file(tmp_path / "none.png", SHAPE, unit=-1.0)
