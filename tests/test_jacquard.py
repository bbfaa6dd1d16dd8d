"""Jacquard reader on the two shared objects: counts, LZW depth, and the angle / opening convention on the
mask."""

from __future__ import annotations

import numpy as np
import pytest
import tifffile

from grasplib import paths
from grasplib import rectangles as rect
from grasplib.datasets import jacquard
from grasplib.datasets.jacquard import JacquardFormatError

ROOT = paths.jacquard_root()


@pytest.fixture(scope="module")
def views():
    return [(folder, stem, jacquard.read_frame(folder, stem)) for folder, stem in jacquard.scan(ROOT)]


def test_both_objects_read(views):
    objects = sorted({f.meta["object"] for _, _, f in views})
    assert objects == ["1a9fa4c269cfcc1b738e43095496b061", "2206259551e94d263321831d2245cf06"]
    assert [f.meta["view"] for _, _, f in views] == [0, 1, 2, 3, 4] * 2


def test_grasp_count_equals_line_count(views):
    for folder, stem, f in views:
        lines = [ln for ln in (folder / f"{stem}_grasps.txt").read_text().splitlines() if ln.strip()]
        assert len(f.positives) == len(lines) > 0


def test_depth_is_lzw_float32_with_the_rgb_shape(views):
    for folder, stem, f in views:
        with tifffile.TiffFile(folder / f"{stem}_perfect_depth.tiff") as t:
            assert t.pages[0].compression == tifffile.COMPRESSION.LZW
        assert f.rgb.shape == (1024, 1024, 3) and f.rgb.dtype == np.uint8
        assert f.depth.dtype == np.float32 and f.depth.shape == (1024, 1024)
        assert 1.0 < np.nanmin(f.depth) and np.nanmax(f.depth) < 2.0  # metres
        stereo = f.meta["stereo_depth"]
        assert stereo.dtype == np.float32 and stereo.shape == (1024, 1024)
        assert f.meta["stereo_invalid"] == int(np.isnan(stereo).sum()) > 0
        assert f.object_ids.dtype == np.int32 and set(np.unique(f.object_ids)) == {0, 1}


def test_known_first_grasp():
    folder = ROOT / "1a9fa4c269cfcc1b738e43095496b061"
    p = jacquard.read_grasp_params(folder / "0_1a9fa4c269cfcc1b738e43095496b061_grasps.txt")
    np.testing.assert_allclose(p[0], [470.14815, 253.89551, np.radians(68.2615), 25.5, 25.6211])
    c = jacquard.read_grasps(folder / "0_1a9fa4c269cfcc1b738e43095496b061_grasps.txt")[0]
    assert np.linalg.norm(c[1] - c[0]) == pytest.approx(25.5)  # v0→v1 is the opening w


def _opening_line(corners: np.ndarray, samples: int = 41) -> np.ndarray:
    a, b = (corners[:, 0] + corners[:, 3]) / 2, (corners[:, 1] + corners[:, 2]) / 2
    t = np.linspace(0, 1, samples)
    return a[:, None] + t[None, :, None] * (b - a)[:, None]


def _on_mask(mask: np.ndarray, pts: np.ndarray) -> np.ndarray:
    x = np.clip(np.round(pts[..., 0]).astype(int), 0, mask.shape[1] - 1)
    y = np.clip(np.round(pts[..., 1]).astype(int), 0, mask.shape[0] - 1)
    return mask[y, x] > 0


def test_rectangles_lie_on_the_mask_and_the_jaws_start_off_it(views):
    ends_off = {"ours": [], "negated theta": [], "w and h swapped": []}
    for folder, stem, f in views:
        p = jacquard.read_grasp_params(folder / f"{stem}_grasps.txt")
        line = _on_mask(f.object_ids, _opening_line(f.positives))
        assert line.any(axis=1).all()  # every opening crosses the object
        centre = rect.corners_to_centre(f.positives)[:, :2]
        assert _on_mask(f.object_ids, centre).mean() >= 0.75
        variants = {
            "ours": p,
            "negated theta": p * [1, 1, -1, 1, 1],
            "w and h swapped": p[:, [0, 1, 2, 4, 3]],
        }
        for name, q in variants.items():
            m = _on_mask(f.object_ids, _opening_line(rect.centre_to_corners(q)))
            ends_off[name].append(~m[:, [0, -1]])
    frac = {k: float(np.concatenate(v).mean()) for k, v in ends_off.items()}
    print({k: round(v, 3) for k, v in frac.items()})
    assert frac["ours"] >= 0.8
    assert frac["ours"] - frac["negated theta"] >= 0.15 and frac["ours"] - frac["w and h swapped"] >= 0.1


@pytest.mark.parametrize("text", ["1;2;3;4\n", "1;2;x;4;5\n", "1;2;3;4;inf\n", "1;2;3;0;5\n"])
def test_malformed_grasp_line_names_file_and_line(tmp_path, text):
    p = tmp_path / "0_x_grasps.txt"
    p.write_text("10;20;30;40;50\n" + text)
    with pytest.raises(JacquardFormatError, match=r"0_x_grasps\.txt line 2:"):
        jacquard.read_grasps(p)


def test_truncated_lzw_depth_is_an_error(tmp_path):
    folder = ROOT / "1a9fa4c269cfcc1b738e43095496b061"
    stem = "0_1a9fa4c269cfcc1b738e43095496b061"
    for p in sorted(folder.glob(f"{stem}_*")):
        (tmp_path / p.name).write_bytes(p.read_bytes())
    tiff = tmp_path / f"{stem}_perfect_depth.tiff"
    tiff.write_bytes(tiff.read_bytes()[:2000])
    with pytest.raises(JacquardFormatError, match="perfect_depth.tiff"):
        jacquard.read_frame(tmp_path, stem)
