"""The Jiang 2011 detectors on real Cornell frames: trained output well formed, save → load identical, clear errors."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from grasplib import detectors, evaluate, jiang2011, models, paths
from grasplib import rectangles as rect
from grasplib.datasets import cornell

ROOT = paths.cornell_root()
TEST_ID = 122  # the test frame of the shared cornell_frames fixture (conftest.py)
SMALL = jiang2011.Jiang2011.quick_config()


@pytest.fixture
def frames(cornell_frames):
    return cornell_frames


@pytest.fixture
def rgbd(small_rgbd):
    return small_rgbd


def test_the_three_variants_are_registered():
    assert {"jiang2011-one-step-rgb", "jiang2011-two-step-rgb", "jiang2011-two-step-rgbd"} <= set(detectors.names())
    assert detectors.create("jiang2011-two-step-rgbd").needs_depth
    assert not detectors.create("jiang2011-two-step-rgb").needs_depth


def test_trained_two_step_rgbd_output_is_well_formed(frames, rgbd):
    test = frames[1]
    d = rgbd.detect(test)
    assert 1 <= len(d) <= SMALL["top"]
    assert d.corners.shape == (len(d), 4, 2) and np.all(np.isfinite(d.corners))
    assert np.all(np.diff(d.scores) <= 1e-12)
    h, w = test.shape
    centres = d.corners.mean(axis=1)
    assert np.all((centres[:, 0] >= 0) & (centres[:, 0] < w) & (centres[:, 1] >= 0) & (centres[:, 1] < h))
    p = rect.corners_to_centre(d.corners)
    lo, hi = rgbd.n_range[0] * rgbd.config.scale, rgbd.n_range[1] * rgbd.config.scale
    assert np.all((p[:, 3] >= lo - 1e-6) & (p[:, 3] <= hi + 1e-6))  # opening widths within the learnt limits
    # the angles are the 12 orientations of 15°
    assert np.allclose(np.degrees(p[:, 2]) / 15, np.round(np.degrees(p[:, 2]) / 15), atol=1e-6)
    s = rgbd.summary
    assert s["frames"] == 4 and s["step1"]["rows"] > 0 and s["step2"]["rows"] > 0


def test_the_search_sizes_are_the_variants_quantiles_of_the_training_labels(frames, rgbd):
    # two-step RGB-D searches between the 10 % and 90 % quantiles (chosen on the real development folds), the RGB
    # variants between 5 % and 95 %; a prior given explicitly is taken as given
    assert rgbd.config.size_quantiles == tuple(rgbd.summary["size_quantiles"]) == (0.10, 0.90)
    assert detectors.create("jiang2011-two-step-rgb").config.size_quantiles == (0.05, 0.95)
    assert detectors.create("jiang2011-one-step-rgb").config.size_quantiles == (0.05, 0.95)
    assert detectors.create("jiang2011-two-step-rgbd", size_quantiles=(0.2, 0.8)).config.size_quantiles == (0.2, 0.8)
    sizes = rect.corners_to_centre(np.concatenate([f.positives for f in frames[0]]))[:, 3:5] / rgbd.config.scale
    lo, hi = np.quantile(sizes, (0.10, 0.90), axis=0)
    assert rgbd.n_range == (max(3, int(np.floor(lo[0]))), max(3, int(np.ceil(hi[0]))))
    assert rgbd.m_range == (max(1, int(np.floor(lo[1]))), max(1, int(np.ceil(hi[1]))))


def test_save_then_load_gives_identical_detections(tmp_path, frames, rgbd):
    path = rgbd.save(tmp_path / "m.npz")
    again = jiang2011.load(path)
    assert type(again) is type(rgbd)
    a, b = rgbd.detect(frames[1]), again.detect(frames[1])
    np.testing.assert_array_equal(a.corners, b.corners)
    np.testing.assert_array_equal(a.scores, b.scores)
    with np.load(path, allow_pickle=False) as z:  # arrays and JSON only: loads without pickle
        assert "__header__" in z.files


def test_rgbd_on_a_frame_without_depth_raises_a_clear_error(frames, rgbd):
    no_depth = cornell.read_frame(ROOT, 1000)
    assert no_depth.depth is None
    with pytest.raises(ValueError, match="needs depth.*1000"):
        rgbd.detect(no_depth)


def test_evaluation_counts_frames_without_depth_for_rgbd(frames, rgbd):
    res = evaluate.evaluate_frames(rgbd, [frames[1], cornell.read_frame(ROOT, 1000)], per_image=True)
    assert res["images_evaluated"] == 1 and res["images_skipped"] == {"no depth (method needs depth)": 1}
    assert [r["image_id"] for r in res["per_image"]] == [TEST_ID]
    assert set(res["accuracy"]) == {"point", "rectangle", "cornell"}


def test_rgbd_training_skips_and_counts_frames_without_depth(frames):
    no_depth = cornell.read_frame(ROOT, 1000)
    det = detectors.create("jiang2011-one-step-rgb", **SMALL)
    det.use_depth = True  # the counting lives in the shared base class
    det.fit([*frames[0][:2], no_depth])
    assert det.summary["skipped"] == {"no depth": 1, "no positive label": 0} and det.summary["frames"] == 2


def test_loading_another_method_or_version_fails_clearly(tmp_path, rgbd):
    path = rgbd.save(tmp_path / "m.npz")
    with pytest.raises(models.ModelFormatError, match="jiang2011-two-step-rgbd.*not 'jiang2011-one-step-rgb'"):
        jiang2011.OneStepRGB.load(path)
    # rewrite the header with another format version
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(bytes(arrays["__header__"]).decode())
    header["version"] = models.FORMAT_VERSION + 1
    arrays["__header__"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    other = tmp_path / "v2.npz"
    np.savez(other, **arrays)
    with pytest.raises(models.ModelFormatError, match="version"):
        jiang2011.load(other)
    bad = tmp_path / "bad.npz"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("x.txt", "not a model")
    with pytest.raises(models.ModelFormatError):
        jiang2011.load(bad)


def test_a_model_reads_depth_of_the_other_kind_as_the_kind_it_was_trained_on(tmp_path, frames, rgbd):
    # trained on the shared d.tiff files (range); the same image as the release ships it, a point cloud (z)
    assert rgbd.depth_kind == "range"
    assert jiang2011.load(rgbd.save(tmp_path / "m.npz")).depth_kind == "range"
    test = frames[1]
    cornell.write_frame(tmp_path / "cloud", test, TEST_ID)
    (tmp_path / "cloud" / "01" / f"pcd0{TEST_ID}d.tiff").unlink()
    cloud = cornell.read_frame(tmp_path / "cloud", TEST_ID)
    assert cloud.depth_kind == "z"
    a, b = rgbd.detect(test), rgbd.detect(cloud)
    np.testing.assert_allclose(b.corners[:3], a.corners[:3], atol=1e-6)
    # taken as z without the conversion, the same depth ranks other rectangles first
    raw = jiang2011.load(rgbd.save(tmp_path / "m.npz"))
    raw.depth_kind = None
    c = raw.detect(cloud)
    assert not np.allclose(c.corners[:3], a.corners[:3], atol=1e-6)
