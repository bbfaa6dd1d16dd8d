"""``evaluate --sim``: Table I on the simulated dataset, object-wise (train objects → novel test objects), with
general and object-specific training, on a small export of committed scenes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from grasplib import evaluate, paths
from grasplib.cli import UserError
from grasplib.sim import dataset

# two training and one test image of tubes, one each of boxes, and a dumbbell (a test-only category)
SCENES = ["single_0003", "single_0005", "single_0051", "single_0009", "single_0035", "single_0002"]


@pytest.fixture(scope="module")
def export(tmp_path_factory):
    base = tmp_path_factory.mktemp("sim")
    out = dataset.export_scenes(SCENES, base)
    return out


def test_sim_frames_carry_split_category_and_grades(export):
    frames = evaluate.sim_frames(export)
    assert [f.meta["scene"] for f in frames] == sorted(SCENES)
    by = {f.meta["scene"]: f for f in frames}
    assert by["single_0003"].meta["split"] == "train" and by["single_0051"].meta["split"] == "test"
    assert by["single_0003"].meta["category"] == "tube" and by["single_0002"].meta["category"] == "dumbbell"
    for f in frames:
        assert f.grades is not None and len(f.grades) == len(f.positives) and set(f.grades) <= {1, 2}


def test_sim_frames_know_their_camera_pose(export):
    from grasplib.camera import rigid_transform
    from grasplib.saxena2008_sampling import table_plane

    for f in evaluate.sim_frames(export):
        T = f.meta["T_world_cam"]
        assert T.shape == (4, 4) and T.dtype == np.float64
        assert np.array_equal(rigid_transform(T), T)  # a rigid transform
        record = dataset.decode(paths.DATA / "sim" / "scenes" / f"{f.meta['scene']}.json.gz")
        assert np.array_equal(T, np.array(record["scene"]["camera"]["T_world_cam"]))  # the scene's own camera
        # the pose's table plane is the one the exported depth shows
        down, offset = table_plane(f)
        fit_down, fit_offset = table_plane(type(f)(rgb=f.rgb, depth=f.depth, K=f.K, meta={"image_id": "fit"}))
        assert np.degrees(np.arccos(np.clip(down @ fit_down, -1, 1))) < 1.0
        assert offset == pytest.approx(fit_offset, abs=0.005)


def test_oracle_is_perfect_and_object_specific_skips_novel_categories(export):
    general = evaluate.sim_holdout("oracle", "general", root=export)
    assert general["train_images"] == 3 and general["test_images"] == 3
    assert len(general["folds"]) == 1 and general["categories_without_training"] == []
    assert sorted(r["scene"] for r in general["images"]) == ["single_0002", "single_0035", "single_0051"]
    assert all(r["point"] and r["rectangle"] and r["cornell"] for r in general["images"])

    specific = evaluate.sim_holdout("oracle", "object-specific", root=export)
    assert specific["categories_without_training"] == ["dumbbell"]
    assert specific["test_images_without_training"] == 1
    assert [(f["trained_on"], f["train_images"], f["test_images"]) for f in specific["folds"]] == [
        ("box", 1, 1), ("tube", 2, 1)]
    assert sorted(r["category"] for r in specific["images"]) == ["box", "tube"]
    summary = evaluate.summarise(specific, "category")
    assert summary["over_images"] == {"point": 1.0, "rectangle": 1.0, "cornell": 1.0}
    json.dumps(specific)  # the CLI prints it


@pytest.fixture
def trained_on(monkeypatch):
    """The scenes each detector is trained on, in order (``evaluate.train_frames`` spied on)."""
    seen = []
    real = evaluate.train_frames

    def spy(method, frames, seed=0, **config):
        seen.append(sorted(f.meta["scene"] for f in frames))
        return real(method, frames, seed=seed, **config)

    monkeypatch.setattr(evaluate, "train_frames", spy)
    return seen


def test_detectors_are_trained_on_the_training_objects_only(export, tmp_path, trained_on):
    seen = trained_on
    evaluate.sim_holdout("oracle", "general", root=export)
    evaluate.sim_holdout("oracle", "object-specific", root=export)
    assert seen == [["single_0003", "single_0005", "single_0009"], ["single_0009"], ["single_0003", "single_0005"]]
    with pytest.raises(UserError, match="general"):
        evaluate.sim_holdout("oracle", "object-specific", root=export, save_model=tmp_path / "m.npz")
    with pytest.raises(UserError, match="unknown training"):
        evaluate.sim_holdout("oracle", "per-object", root=export)


def test_a_training_share_keeps_whole_objects_nested_and_the_test_set_whole(export, trained_on):
    frames = list(range(12))  # stand-ins: object of frame i is i // 3 (4 objects, 3 views each)
    objects = [f"o{i // 3}" for i in frames]
    half = evaluate.object_share(frames, objects, 0.5, seed=0)
    quarter = evaluate.object_share(frames, objects, 0.25, seed=0)
    assert len(half) == 6 and {objects[i] for i in half} == {objects[i] for i in half if i // 3 * 3 in half}
    assert len({objects[i] for i in half}) == 2 and set(quarter) < set(half)  # whole objects, nested
    assert evaluate.object_share(frames, objects, 1.0) == frames
    assert evaluate.object_share(frames, objects, 0.01) == quarter[:3]  # never less than one object
    for bad in (0.0, 1.5):
        with pytest.raises(UserError, match="share"):
            evaluate.object_share(frames, objects, bad)

    res = evaluate.sim_holdout("oracle", "general", root=export, train_share=0.5)
    # three training objects, one image each: half of them rounds to two, and the test images are all kept
    assert res["train_share"] == 0.5 and res["train_objects"] == 2 and res["test_images"] == 3
    assert len(trained_on[0]) == 2 and set(trained_on[0]) < {"single_0003", "single_0005", "single_0009"}
    assert len(res["images"]) == 3


def test_jiang_on_the_simulated_dataset_keeps_the_wide_size_prior_and_pixel_sizes(export, monkeypatch):
    # its physics labels vary more in size than human ones; its committed results and model were made with 5–95 %
    # and with rectangle sizes in pixels
    seen = []

    class Stop(Exception):
        pass

    def spy(method, frames, seed=0, **config):
        seen.append((method, config))
        raise Stop

    monkeypatch.setattr(evaluate, "train_frames", spy)
    with pytest.raises(Stop):
        evaluate.sim_holdout("jiang2011-two-step-rgbd", "general", root=export)
    with pytest.raises(Stop):
        evaluate.sim_holdout("oracle", "general", root=export)
    assert seen == [("jiang2011-two-step-rgbd", {"size_quantiles": (0.05, 0.95), "metric_sizes": False}),
                    ("oracle", {})]
