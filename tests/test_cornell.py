"""Cornell reader and writer: the real shared files, malformed input, the writer round trip, property
tests."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import tifffile
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from grasplib import paths
from grasplib.camera import KINECT_V1, Intrinsics, depth_to_points, depth_to_range, range_to_depth
from grasplib.datasets import cornell
from grasplib.datasets.cornell import CornellFormatError
from grasplib.frame import Frame

ROOT = paths.cornell_root()
REAL_LABEL_FILES = sorted(ROOT.glob("*/pcd*c*.txt"))


@pytest.fixture(scope="module")
def real_frames() -> list[Frame]:
    return list(cornell.iter_frames(ROOT))


# -------------------------------------------------------------------------------------------------- real data


def test_every_shared_file_reads_with_the_issue_counts(real_frames):
    assert len(REAL_LABEL_FILES) == 2 * 85
    assert len(real_frames) == 85
    assert sum(f.depth is not None for f in real_frames) == 49
    assert sum(len(f.positives) for f in real_frames) == 414
    assert sum(len(f.negatives) for f in real_frames) == 263
    assert all(f.meta["skipped"] == [] and f.meta["missing"] == [] for f in real_frames)


def test_real_frames_have_rgb_depth_index_and_background(real_frames):
    for f in real_frames:
        assert f.rgb.shape == (480, 640, 3) and f.rgb.dtype == np.uint8
        if f.depth is not None:
            assert f.depth.dtype == np.float32 and f.depth.shape == (480, 640)
            assert f.meta["depth_source"] == "d.tiff"
            assert 0.02 < np.nanmedian(f.depth) < 3.0  # metres, not millimetres
        assert f.meta["object_id"] is not None and f.meta["object_name"]
        assert f.background is not None and f.background.depth is None
        assert f.background.rgb.shape == (480, 640, 3)
    f100 = next(f for f in real_frames if f.meta["image_id"] == 100)
    assert (f100.meta["object_id"], f100.meta["object_name"], f100.meta["background"]) == (
        26,
        "Remote_Controller",
        "pcdb_0013",
    )
    assert f100.meta["sources"]["rgb"] == "01/pcd0100r.png"
    assert f100.background.meta["source"] == "backgrounds/pcdb0013r.png"


def test_rgb_is_converted_from_bgr():
    import cv2

    bgr = cv2.imread(str(ROOT / "01" / "pcd0100r.png"), cv2.IMREAD_COLOR)
    assert np.array_equal(cornell.read_frame(ROOT, 100).rgb, bgr[..., ::-1])


def test_first_rectangle_of_pcd0100_known_values():
    corners, skipped = cornell.read_rectangles(ROOT / "01" / "pcd0100cpos.txt")
    assert skipped == [] and corners.shape == (4, 4, 2)
    assert np.array_equal(corners[0], [[253, 319.7], [309, 324], [307, 350], [251, 345.7]])


def test_shared_depth_is_range_of_the_point_cloud():
    # The one pcd0100.txt line quoted publicly: "1924.064 -647.111 -119.4176 0 25547" (millimetres); the
    # shared d.tiff holds its Euclidean norm in metres at that pixel (ggcnn's conversion), as the module
    # docstring states.
    depth, kind = cornell.read_depth_tiff(ROOT / "01" / "pcd0100d.tiff")
    assert kind == "range" and cornell.read_frame(ROOT, 100).depth_kind == "range"
    i = 25547
    assert depth[i // 640, i % 640] == pytest.approx(
        np.linalg.norm([1924.064, -647.111, -119.4176]) / 1000, abs=1e-6
    )


def test_range_to_depth_known_answer_and_back():
    K = Intrinsics(fx=500.0, fy=400.0, cx=2.0, cy=1.0, width=5, height=3)
    z = np.full((3, 5), 1.5, np.float32)
    z[0, 0] = np.nan
    pts = depth_to_points(z.astype(float), K)
    r = np.linalg.norm(pts, axis=-1)
    got = range_to_depth(r, K)
    assert got.dtype == np.float32 and np.isnan(got[0, 0])
    np.testing.assert_allclose(got[1:], 1.5, rtol=1e-7)
    np.testing.assert_allclose(depth_to_range(z, K)[1:], r[1:], rtol=1e-7)
    # the corner of a Kinect image: range exceeds depth by 26 %
    ones = np.ones((480, 640))
    assert range_to_depth(ones, KINECT_V1)[0, 0] == pytest.approx(
        1 / np.sqrt(1 + (319.5 / 525) ** 2 + (239.5 / 525) ** 2)
    )
    frame = Frame(rgb=np.zeros((3, 5, 3), np.uint8), depth=r.astype(np.float32), K=K, depth_kind="range")
    np.testing.assert_allclose(frame.depth_as("z")[1:], 1.5, rtol=1e-6)
    assert frame.depth_as("range") is frame.depth
    with pytest.raises(ValueError, match="depth_kind"):
        Frame(rgb=np.zeros((3, 5, 3), np.uint8), depth=z, K=K, depth_kind="disparity")


def test_a_written_dtiff_says_its_depth_kind_and_an_untagged_one_is_range(tmp_path):
    K = Intrinsics(fx=500.0, fy=400.0, cx=2.0, cy=1.0, width=5, height=3)
    z = np.full((3, 5), 1.5, np.float32)
    for kind in ("z", "range"):
        root = tmp_path / kind
        frame = Frame(rgb=np.zeros((3, 5, 3), np.uint8), depth=z, K=K, depth_kind=kind)
        cornell.write_frame(root, frame, 7, point_cloud=False)
        back = cornell.read_frame(root, 7)
        assert back.depth_kind == kind and np.array_equal(back.depth, z)
    tifffile.imwrite(tmp_path / "plain.tiff", z)
    assert cornell.read_depth_tiff(tmp_path / "plain.tiff")[1] == "range"
    tifffile.imwrite(tmp_path / "odd.tiff", z, metadata={"depth": "disparity"})
    with pytest.raises(CornellFormatError, match="odd.tiff.*disparity"):
        cornell.read_depth_tiff(tmp_path / "odd.tiff")


def test_the_release_point_cloud_and_the_dtiff_made_from_it_give_the_same_depth_once_converted(tmp_path):
    # pcd0100 as the release ships it (a point cloud only) and as ../shared has it (an untagged range d.tiff):
    # the cloud, written in the optical frame from the shared range, reads back as z; converted, they agree.
    shared = cornell.read_frame(ROOT, 100)
    cornell.write_frame(tmp_path, shared, 100)
    (tmp_path / "01" / "pcd0100d.tiff").unlink()
    cloud = cornell.read_frame(tmp_path, 100)
    assert cloud.meta["depth_source"] == "point_cloud" and cloud.depth_kind == "z"
    ok = np.isfinite(shared.depth)
    np.testing.assert_allclose(cloud.depth_as("range")[ok], shared.depth[ok], rtol=1e-5)


def test_read_index_of_the_shared_root():
    index = cornell.read_index(ROOT)
    assert len(index) == 1035
    assert index[100] == cornell.IndexEntry(26, "Remote_Controller", "pcdb_0013")
    assert index[0] == cornell.IndexEntry(0, "Aluminum_Can", "pcdb_0002")


# -------------------------------------------------------------------------------------------- rectangle files


def test_crlf_lf_and_cr_read_the_same(tmp_path):
    for src in REAL_LABEL_FILES[:20]:
        data = src.read_bytes().replace(b"\r\n", b"\n")
        want, _ = cornell.read_rectangles(src)
        for name, variant in (
            ("lf", data),
            ("crlf", data.replace(b"\n", b"\r\n")),
            ("cr", data.replace(b"\n", b"\r")),
        ):
            p = tmp_path / f"{name}.txt"
            p.write_bytes(variant + b"\n\n")  # trailing blank lines are fine
            got, skipped = cornell.read_rectangles(p)
            assert skipped == [] and np.array_equal(got, want), (src.name, name)


def test_nan_rectangle_is_skipped_with_file_and_line(tmp_path):
    p = tmp_path / "pcd0001cpos.txt"
    p.write_text("1 2\n3 4\n5 6\n7 8\n10 20\nNaN NaN\n30 40\n50 60\n11 12\n13 14\n15 16\n17 18\n")
    corners, skipped = cornell.read_rectangles(p)
    assert np.array_equal(
        corners, [[[1, 2], [3, 4], [5, 6], [7, 8]], [[11, 12], [13, 14], [15, 16], [17, 18]]]
    )
    assert len(skipped) == 1
    file, line, reason = skipped[0]
    assert (file, line) == (str(p), 5) and "NaN" in reason


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("1 2\n3 4\n5 6\n7 8\n1 2\n3 4\n5 6\n", 5, "multiple of 4"),
        ("1 2\n3 4\nabc\n7 8\n", 3, "'abc'"),
        ("1 2\n3 4 5\n5 6\n7 8\n", 2, "two numbers"),
        ("1 2\n3 4\n5 inf\n7 8\n", 3, "inf"),
        ("1 2\n3 4\n5 1e999\n7 8\n", 3, "1e999"),
        ("1 2\n3 4\n5 6\n7\n", 4, "two numbers"),
        ("1 2\n3 4\n5 6\n7 1_0\n", 4, "1_0"),
    ],
)
def test_malformed_label_file_names_file_and_line(tmp_path, text, line, what):
    p = tmp_path / "pcd0100cpos.txt"
    p.write_text(text)
    with pytest.raises(CornellFormatError) as e:
        cornell.read_rectangles(p)
    msg = str(e.value)
    assert "pcd0100cpos.txt" in msg and f"line {line}:" in msg and what in msg


def test_non_ascii_label_file(tmp_path):
    p = tmp_path / "x.txt"
    p.write_bytes(b"1 2\n3 \xff4\n")
    with pytest.raises(CornellFormatError, match="x.txt: not ASCII"):
        cornell.read_rectangles(p)


def test_format_rectangles_round_trips_bit_for_bit(tmp_path):
    rng = np.random.default_rng(0)
    c = rng.uniform(-1000, 1000, size=(50, 4, 2)) * rng.choice([1e-7, 1.0, 1e5], size=(50, 1, 1))
    p = tmp_path / "r.txt"
    p.write_text(cornell.format_rectangles(c))
    got, skipped = cornell.read_rectangles(p)
    assert skipped == [] and got.dtype == np.float64 and np.array_equal(got, c)
    with pytest.raises(ValueError):
        cornell.format_rectangles(np.full((1, 4, 2), np.nan))


# ----------------------------------------------------------------------------------------------- point clouds


def test_point_cloud_units_and_pixel_index(tmp_path):
    p = tmp_path / "pcd0100.txt"
    p.write_text(
        "# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\n"
        "TYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\n"
        "DATA ascii\r\n1924.064 -647.111 -119.4176 0 25547\r\n500 -20 700.5 4.2e-39 641\r\n"
    )
    pts, idx = cornell.read_point_cloud(p)
    assert pts.dtype == np.float32 and idx.tolist() == [25547, 641]
    np.testing.assert_allclose(pts, [[1.924064, -0.647111, -0.1194176], [0.5, -0.02, 0.7005]], rtol=1e-6)
    headerless = tmp_path / "h.txt"
    headerless.write_text("1924.064 -647.111 -119.4176 0 25547\n")
    assert cornell.read_point_cloud(headerless)[1].tolist() == [25547]


@pytest.mark.parametrize(
    ("body", "what"),
    [
        ("POINTS 3\nDATA ascii\n1 2 3 0 4\n1 2 3 0 5\n", "POINTS 3"),
        ("DATA ascii\n1 2 3 0 4\n1 2 3 0\n", "line 3:"),
        ("DATA ascii\n1 2 3 0 4\n1 2 x 0 5\n", "line 3:"),
        ("DATA ascii\n1 2 3 0 4.5\n", "line 2: pixel index"),
        ("DATA ascii\n1 2 3 0 307200\n", "pixel index"),
        ("DATA ascii\n1 2 3 0 4\n1 2 3 0 4\n", "more than once"),
        ("DATA binary\n", "DATA ascii"),
        ("FIELDS x y rgb\nDATA ascii\n1 2 3\n", "lack z, index"),
    ],
)
def test_malformed_point_cloud(tmp_path, body, what):
    p = tmp_path / "pcd0100.txt"
    p.write_text(body)
    with pytest.raises(CornellFormatError) as e:
        cornell.read_point_cloud(p)
    assert "pcd0100.txt" in str(e.value) and what in str(e.value)


def _tilted(points: np.ndarray, pitch_deg: float) -> np.ndarray:
    """Optical-frame points → a Cornell-like frame (x forward, y left, z up) pitched down, shifted."""
    to_xfwd = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    a = np.radians(pitch_deg)
    pitch = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return (points.astype(float) @ to_xfwd.T) @ pitch.T + np.array([0.01, 0.02, -0.03])


def test_point_cloud_camera_optical_and_fitted_frames():
    rng = np.random.default_rng(1)
    K = Intrinsics(fx=580.0, fy=570.0, cx=310.0, cy=250.0, width=640, height=480)
    depth = (0.6 + 0.4 * rng.random((480, 640))).astype(np.float32)
    depth[rng.random((480, 640)) < 0.2] = np.nan
    rows, cols = np.nonzero(np.isfinite(depth))
    pts = np.stack(
        [
            (cols - K.cx) * depth[rows, cols] / K.fx,
            (rows - K.cy) * depth[rows, cols] / K.fy,
            depth[rows, cols],
        ],
        axis=1,
    ).astype(np.float32)
    idx = rows * 640 + cols
    d1, cam1 = cornell.point_cloud_camera(pts, idx)
    assert cam1.frame == "optical" and np.array_equal(d1, depth, equal_nan=True)
    np.testing.assert_allclose([cam1.K.fx, cam1.K.fy, cam1.K.cx, cam1.K.cy], [580, 570, 310, 250], atol=0.05)
    d2, cam2 = cornell.point_cloud_camera(_tilted(pts, 35.0), idx)
    assert cam2.frame == "fitted" and cam2.rms_px < 0.05
    np.testing.assert_allclose([cam2.K.fx, cam2.K.fy, cam2.K.cx, cam2.K.cy], [580, 570, 310, 250], atol=0.2)
    assert np.array_equal(np.isnan(d2), np.isnan(depth))
    np.testing.assert_allclose(d2[np.isfinite(d2)], depth[np.isfinite(depth)], atol=2e-4)


def test_point_cloud_camera_falls_back_to_range_on_a_plane():
    # a tilted plane seen through a pinhole, given in a non-optical frame: the DLT is degenerate
    K = Intrinsics(fx=525.0, fy=525.0, cx=319.5, cy=239.5, width=640, height=480)
    rows, cols = np.mgrid[0:480:4, 0:640:4]
    rays = np.stack([(cols - K.cx) / K.fx, (rows - K.cy) / K.fy, np.ones(cols.shape)], -1).reshape(-1, 3)
    z = 1.0 / (1.0 + 0.3 * rays[:, 1])  # plane z + 0.3 y = 1
    pts = (rays * z[:, None]).astype(np.float32)
    idx = (rows * 640 + cols).ravel()
    depth, cam = cornell.point_cloud_camera(_tilted(pts, 20.0), idx)
    assert cam.frame == "range" and cam.K == KINECT_V1
    rng_ = np.linalg.norm(_tilted(pts, 20.0), axis=1)
    np.testing.assert_allclose(depth.ravel()[idx], rng_, rtol=1e-6)
    assert np.isnan(depth).sum() == 480 * 640 - len(idx)


# ------------------------------------------------------------------------------------------------- round trip


def _frame_with(rng: np.random.Generator, depth: bool, K: Intrinsics) -> Frame:
    rgb = rng.integers(0, 256, size=(480, 640, 3), dtype=np.uint8)
    d = None
    if depth:
        d = (0.5 + rng.random((480, 640))).astype(np.float32)
        d[:40, :30] = np.nan
    bg = Frame(rgb=rng.integers(0, 256, size=(480, 640, 3), dtype=np.uint8), depth=None, K=K)
    pos = rng.uniform(0, 600, size=(3, 4, 2))
    return Frame(
        rgb=rgb,
        depth=d,
        K=K,
        positives=pos,
        negatives=pos[:1] + 0.1,
        background=bg,
        meta={"background": "pcdb_0099"},
    )


def test_writer_reader_round_trip_exact(tmp_path):
    rng = np.random.default_rng(2)
    K = Intrinsics(fx=600.0, fy=601.0, cx=320.5, cy=238.25, width=640, height=480)
    frames = {
        7: _frame_with(rng, True, K),
        1234: _frame_with(rng, False, K),
        1299: cornell.read_frame(ROOT, 1000),
    }
    frames[1299].negatives = np.zeros((0, 4, 2))
    frames[1234].background = frames[7].background  # one empty scene shared by two images, as in the release
    for image_id, f in frames.items():
        cornell.write_frame(tmp_path, f, image_id)
    cornell.write_index(
        tmp_path, [(7, 3, "Mug", "pcdb_0099"), (1234, 4, "Toy_Car", "pcdb_0099"), (1299, 5, "Pen")]
    )
    assert cornell.scan(tmp_path) == [7, 1234, 1299]
    assert (tmp_path / "00" / "pcd0007r.png").exists() and (tmp_path / "12" / "pcd1299cpos.txt").exists()
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith(".tmp")]
    for image_id, f in frames.items():
        g = cornell.read_frame(tmp_path, image_id)
        assert np.array_equal(g.rgb, f.rgb)
        assert np.array_equal(g.positives, f.positives) and np.array_equal(g.negatives, f.negatives)
        assert g.negatives.shape == f.negatives.shape
        if f.depth is None:
            assert g.depth is None
        else:
            assert g.meta["depth_source"] == "d.tiff" and np.array_equal(g.depth, f.depth, equal_nan=True)
    g = cornell.read_frame(tmp_path, 7)
    assert (g.meta["object_id"], g.meta["object_name"], g.meta["background"]) == (3, "Mug", "pcdb_0099")
    assert np.array_equal(g.background.rgb, frames[7].background.rgb)
    assert cornell.read_frame(tmp_path, 1299).meta["background"] is None
    # point cloud → depth: without d.tiff the depth comes back from pcd0007.txt bit for bit, with its
    # intrinsics
    (tmp_path / "00" / "pcd0007d.tiff").unlink()
    g = cornell.read_frame(tmp_path, 7)
    assert g.meta["depth_source"] == "point_cloud" and g.meta["point_cloud_frame"] == "optical"
    assert np.array_equal(g.depth, frames[7].depth, equal_nan=True)
    np.testing.assert_allclose([g.K.fx, g.K.fy, g.K.cx, g.K.cy], [600, 601, 320.5, 238.25], atol=1e-4)
    # rewriting without depth removes the stale point cloud
    cornell.write_frame(tmp_path, frames[1234], 7)
    assert cornell.read_frame(tmp_path, 7).depth is None


def test_interrupted_write_leaves_the_old_file(tmp_path, monkeypatch):
    f = _frame_with(np.random.default_rng(3), False, Intrinsics(500, 500, 320, 240, 640, 480))
    cornell.write_frame(tmp_path, f, 5)
    before = (tmp_path / "00" / "pcd0005cpos.txt").read_bytes()

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    g = Frame(rgb=f.rgb, depth=None, K=f.K, positives=f.positives[:1])
    with pytest.raises(OSError, match="disk full"):
        cornell.write_frame(tmp_path, g, 5)
    monkeypatch.undo()
    assert (tmp_path / "00" / "pcd0005cpos.txt").read_bytes() == before
    assert sorted(p.name for p in (tmp_path / "00").iterdir()) == [
        "pcd0005cneg.txt",
        "pcd0005cpos.txt",
        "pcd0005r.png",
    ]


# ----------------------------------------------------------------------------------- broken images and layout


def _copy_image(src_id: int, dst: Path) -> Path:
    folder = dst / f"{src_id // 100:02d}"
    folder.mkdir(parents=True)
    for p in sorted((ROOT / f"{src_id // 100:02d}").glob(f"pcd{src_id:04d}*")):
        (folder / p.name).write_bytes(p.read_bytes())
    return folder


def test_truncated_png_names_the_file(tmp_path):
    folder = _copy_image(100, tmp_path)
    png = folder / "pcd0100r.png"
    png.write_bytes(png.read_bytes()[: png.stat().st_size // 2])
    with pytest.raises(CornellFormatError, match=r"pcd0100r\.png: truncated PNG"):
        cornell.read_frame(tmp_path, 100)


def test_corrupt_png_names_the_file(tmp_path):
    folder = _copy_image(100, tmp_path)
    png = folder / "pcd0100r.png"
    data = bytearray(png.read_bytes())
    data[100:4000] = bytes(3900)
    png.write_bytes(bytes(data))
    with pytest.raises(CornellFormatError, match=r"pcd0100r\.png"):
        cornell.read_frame(tmp_path, 100)


def test_wrong_shape_and_corrupt_depth_name_the_file(tmp_path):
    folder = _copy_image(100, tmp_path)
    tiff = folder / "pcd0100d.tiff"
    tifffile.imwrite(tiff, np.ones((240, 320), np.float32))
    with pytest.raises(CornellFormatError, match=r"pcd0100d\.tiff: depth shape \(240, 320\)"):
        cornell.read_frame(tmp_path, 100)
    tiff.write_bytes(b"II*\x00garbage")
    with pytest.raises(CornellFormatError, match=r"pcd0100d\.tiff: unreadable TIFF"):
        cornell.read_frame(tmp_path, 100)


def test_missing_rgb_and_misplaced_image(tmp_path):
    with pytest.raises(CornellFormatError, match=r"pcd0100r\.png: missing RGB"):
        cornell.read_frame(tmp_path, 100)
    folder = _copy_image(100, tmp_path)
    folder.rename(tmp_path / "07")
    with pytest.raises(CornellFormatError, match="belongs in folder 01/"):
        cornell.scan(tmp_path)


def test_flat_folder_is_accepted(tmp_path):
    for p in sorted((ROOT / "10").glob("pcd100[0-2]*")):
        (tmp_path / p.name).write_bytes(p.read_bytes())
    assert cornell.scan(tmp_path) == [1000, 1001, 1002]
    assert np.array_equal(
        cornell.read_frame(tmp_path, 1001).positives, cornell.read_frame(ROOT, 1001).positives
    )


def test_index_round_trip_with_scene_names(tmp_path):
    rows = [(12, 5, "Mug", "pcdb_0012"), (3, "clutter_007", "Mug+Ball", None), (40, 6, "Ball", "pcdb_0012")]
    cornell.write_index(tmp_path, rows)
    assert (tmp_path / "z.txt").read_text().splitlines()[0] == "0003 clutter_007 Mug+Ball"
    assert cornell.read_index(tmp_path) == {
        3: cornell.IndexEntry("clutter_007", "Mug+Ball", None),
        12: cornell.IndexEntry(5, "Mug", "pcdb_0012"),
        40: cornell.IndexEntry(6, "Ball", "pcdb_0012"),
    }
    for bad in [(1, 2, "two words"), (1, "a b", "x"), (1, 2, "Café"), (1, 2, "")]:
        with pytest.raises(ValueError, match="printable ASCII"):
            cornell.write_index(tmp_path, [bad])
    with pytest.raises(ValueError, match="more than one row"):
        cornell.write_index(tmp_path, [(1, 2, "a"), (1, 3, "b")])


def test_inconsistent_index_is_an_error(tmp_path):
    (tmp_path / "z.txt").write_text("0100 26 Remote_Controller pcdb_0013\n0100 27 Stapler pcdb_0013\n")
    with pytest.raises(CornellFormatError, match="z.txt line 2"):
        cornell.read_index(tmp_path)


@pytest.mark.parametrize("text, line, what", [
    ("pcd0100r.png pcdb_0013r.png\npcd0101r.png\n", 2, "expected 'pcdNNNNr.png pcdb_XXXXr.png'"),
    ("pcd0100r.png pcdb_0013r.png\npcd0100r.png pcdb_0012r.png\n", 2, "line 1 gave it pcdb_0013"),
    ("\npcd0100.png pcdb_0013r.png\n", 2, "expected"),
])
def test_malformed_background_mapping_names_file_and_line(tmp_path, text, line, what):
    (tmp_path / "backgroundMapping.txt").write_text(text)
    with pytest.raises(CornellFormatError, match=f"backgroundMapping.txt line {line}: .*{what}"):
        cornell.read_index(tmp_path)


def test_background_image_attached_when_mapped_and_present_and_none_when_missing(tmp_path):
    for p in sorted((ROOT / "10").glob("pcd100[01]*")):
        (tmp_path / p.name).symlink_to(p)
    (tmp_path / "backgroundMapping.txt").write_text("pcd1000r.png pcdb_0012r.png\npcd1001r.png pcdb_0099r.png\n")
    (tmp_path / "backgrounds").mkdir()
    (tmp_path / "backgrounds" / "pcdb0012r.png").symlink_to(ROOT / "backgrounds" / "pcdb0012r.png")
    f = cornell.read_frame(tmp_path, 1000)
    assert f.background is not None and f.background.depth is None  # the release has RGB backgrounds only
    assert f.background.meta["source"] == "backgrounds/pcdb0012r.png" and f.meta["background_found"]
    g = cornell.read_frame(tmp_path, 1001)  # mapped, but pcdb0099r.png does not exist: no background
    assert g.background is None and g.meta["background"] == "pcdb_0099" and g.meta["background_found"] is False
    assert cornell.read_frame(ROOT, 1000).meta["background"] == "pcdb_0012"


def test_a_background_depth_is_written_and_read_back(tmp_path):
    """The release has no background depth; a frame that has one (a simulated render) keeps it through the
    layout, beside its RGB as pcdbXXXXd.tiff, with its kind."""
    rng = np.random.default_rng(4)
    f = _frame_with(rng, True, KINECT_V1)
    f.background.depth = (0.9 + 0.01 * rng.random((480, 640))).astype(np.float32)
    cornell.write_frame(tmp_path, f, 7)
    cornell.write_index(tmp_path, [(7, 3, "Mug", "pcdb_0099")])
    assert (tmp_path / "backgrounds" / "pcdb0099d.tiff").is_file()
    g = cornell.read_frame(tmp_path, 7)
    assert np.array_equal(g.background.depth, f.background.depth) and g.background.depth_kind == "z"
    assert g.background.meta["depth_source"] == "backgrounds/pcdb0099d.tiff"
    f.background.depth = None  # rewritten without: the stale depth goes
    cornell.write_frame(tmp_path, f, 7)
    assert not (tmp_path / "backgrounds" / "pcdb0099d.tiff").exists()
    assert cornell.read_frame(tmp_path, 7).background.depth is None


# --------------------------------------------------------------------------------------------- property tests

_SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _read_or_format_error(path: Path, reader) -> None:
    try:
        reader(path)
    except CornellFormatError:
        pass


@_SETTINGS
@given(data=st.binary(max_size=400))
def test_random_bytes_only_raise_cornell_format_error(tmp_path, data):
    p = tmp_path / "random.txt"
    p.write_bytes(data)
    _read_or_format_error(p, cornell.read_rectangles)
    _read_or_format_error(p, cornell.read_point_cloud)
    for name in ("z.txt", "backgroundMapping.txt"):
        (tmp_path / name).write_bytes(data)
        _read_or_format_error(tmp_path, cornell.read_index)
        (tmp_path / name).unlink()


_PCD = (
    "# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\nTYPE F F F F U\n"
    "COUNT 1 1 1 1 1\nWIDTH 4\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n"
    "1924.064 -647.111 -119.4176 0 25547\n1920.276 -653.1166 -117.2799 0 25550\n500 1 700 0 3\n1 2 3 0 4\n"
).encode()


@_SETTINGS
@given(cut=st.integers(0, len(_PCD)), noise=st.binary(max_size=12), at=st.integers(0, len(_PCD)))
def test_mutated_point_clouds_only_raise_cornell_format_error(tmp_path, cut, noise, at):
    p = tmp_path / "pcd0100.txt"
    for data in (_PCD[:cut], _PCD[:at] + noise + _PCD[at:]):
        p.write_bytes(data)
        try:
            pts, idx = cornell.read_point_cloud(p)
        except CornellFormatError as e:
            assert "pcd0100.txt" in str(e)
        else:
            assert pts.shape == (len(idx), 3) and len(np.unique(idx)) == len(idx)


_LINE_NOISE = st.sampled_from(
    [b"", b"abc", b"1 2 3", b"nan nan", b"inf 1", b"\x00\xff", b"1e999 2", b"-0 +.5", b"\r"]
)


@_SETTINGS
@given(
    file_no=st.integers(0, len(REAL_LABEL_FILES) - 1),
    op=st.sampled_from(["delete", "duplicate", "insert", "truncate", "replace"]),
    where=st.floats(0, 1),
    noise=_LINE_NOISE,
)
def test_mutated_real_label_files_only_raise_cornell_format_error(tmp_path, file_no, op, where, noise):
    data = REAL_LABEL_FILES[file_no].read_bytes()
    lines = data.split(b"\n")
    i = min(int(where * len(lines)), len(lines) - 1)
    if op == "delete":
        lines.pop(i)
    elif op == "duplicate":
        lines.insert(i, lines[i])
    elif op == "insert":
        lines.insert(i, noise)
    elif op == "replace":
        lines[i] = noise
    mutated = data[: int(where * len(data))] if op == "truncate" else b"\n".join(lines)
    p = tmp_path / REAL_LABEL_FILES[file_no].name
    p.write_bytes(mutated)
    try:
        corners, skipped = cornell.read_rectangles(p)
    except CornellFormatError as e:
        assert p.name in str(e)
    else:
        assert corners.shape[1:] == (4, 2) and np.all(np.isfinite(corners))
