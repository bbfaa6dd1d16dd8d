"""The detector contract, checked for every registered method the moment it registers.

Each method is created by name, trained (``quick_config``) on a few simulated images of the dataset's training
objects, and must then: return well-formed ranked Detections; save and load through ``grasplib.models`` to a
detector giving identical detections (``detect --model`` included); run through the evaluation on novel-object
images with every metric; report an input problem as a ``FrameError`` (never a bug as an unreadable image); and
execute one short robot trial.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import cv2
import numpy as np
import pytest

from grasplib import detectors, evaluate, metrics, models
from grasplib.frame import Frame, FrameError
from grasplib.sim import dataset

TRAIN_SCENES = ["single_0003", "single_0005", "single_0009"]
TEST_SCENES = ["single_0051", "single_0035"]
NAMES = detectors.names()


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    base = tmp_path_factory.mktemp("contract")
    out = dataset.export_scenes(TRAIN_SCENES + TEST_SCENES, base)
    by = {f.meta["scene"]: f for f in evaluate.sim_frames(out)}
    return [by[n] for n in TRAIN_SCENES], [by[n] for n in TEST_SCENES]


_trained: dict[str, detectors.Detector] = {}


def trained(name: str, frames) -> detectors.Detector:
    if name not in _trained:
        cls = detectors.get(name)
        det = detectors.create(name, seed=0, **{**cls.dataset_config("sim"), **cls.quick_config()})
        _trained[name] = det.fit(frames[0])
    return _trained[name]


def test_every_registered_class_is_a_detector():
    assert NAMES == sorted(NAMES) and len(NAMES) == len(set(NAMES))
    for name in NAMES:
        cls = detectors.get(name)
        assert issubclass(cls, detectors.Detector) and cls.name == name
        det = detectors.create(name)
        assert isinstance(det.needs_depth, bool) and isinstance(det.summary, dict)
        for ds in detectors.DATASETS:
            assert isinstance(cls.dataset_config(ds), dict)
    with pytest.raises(KeyError, match="unknown detector 'no-such-method'"):
        detectors.create("no-such-method")


@pytest.mark.parametrize("name", NAMES)
def test_detections_are_well_formed_and_ranked(name, frames):
    det = trained(name, frames)
    assert det.fitted
    for f in frames[1]:
        assert det.skip_reason(f) is None, name
        d = det.detect(f)
        assert isinstance(d, detectors.Detections) and len(d) > 0
        assert d.corners.shape == (len(d), 4, 2) and d.scores.shape == (len(d),)
        assert np.all(np.isfinite(d.corners)) and np.all(np.diff(d.scores) <= 1e-9)
        h, w = f.shape
        centres = d.corners.mean(axis=1)
        assert np.all((centres >= -0.5) & (centres <= [w - 0.5, h - 0.5])), "centres inside the image"
        if d.poses is not None:
            assert len(d.poses) == len(d)
        if d.contacts is not None:
            assert d.contacts.shape[0] == len(d) and d.contacts.shape[2] == 2
        if d.grades is not None:
            assert d.grades.shape == (len(d),)


@pytest.mark.parametrize("name", NAMES)
def test_save_then_load_gives_identical_detections(name, frames, tmp_path):
    det = trained(name, frames)
    path = det.save(tmp_path / f"{name}.npz")
    assert models.method_of(path) == name
    again = detectors.load(path)
    assert type(again) is type(det) and again.fitted
    for f in frames[1]:
        a, b = det.detect(f), again.detect(f)
        np.testing.assert_array_equal(a.corners, b.corners)
        np.testing.assert_array_equal(a.scores, b.scores)
    with pytest.raises(models.ModelFormatError, match="holds a model of method"):
        other = next(n for n in NAMES if n != name)
        detectors.get(other).load(path)


@pytest.mark.parametrize("name", NAMES)
def test_evaluation_reports_every_metric(name, frames):
    res = evaluate.evaluate_frames(trained(name, frames), frames[1], per_image=True)
    assert res["images_evaluated"] == len(frames[1])
    assert set(res["accuracy"]) == set(metrics.TOP1_METRICS)
    assert set(res["ranking"]) == set(metrics.RANKING_METRICS)  # the simulated labels are graded
    assert all(0.0 <= v <= 1.0 for v in res["ranking"].values())
    assert set(res["metrics"]) == set(metrics.TOP1_METRICS) | set(metrics.RANKING_METRICS)


@pytest.mark.parametrize("name", NAMES)
def test_an_input_problem_is_a_frame_error_and_a_bug_is_not_hidden(name, frames, monkeypatch):
    det = trained(name, frames)
    f = frames[1][0]
    if det.needs_depth:  # a depth map without one valid reading
        bad = replace(f, depth=np.full_like(f.depth, np.nan), background=None, object_ids=None)
        if det.skip_reason(bad) is None:
            with pytest.raises(FrameError, match=str(f.name)):
                det.detect(bad)
    # a bug inside the detector (a numpy shape error) propagates from the evaluation with its traceback
    monkeypatch.setattr(type(det), "detect", lambda self, frame: np.zeros(3) + np.zeros(4))
    with pytest.raises(ValueError, match="broadcast"):
        evaluate.evaluate_frames(det, [f], strict=False)


@pytest.mark.parametrize("name", NAMES)
def test_detect_command_runs_a_saved_model(name, frames, tmp_path):
    det = trained(name, frames)
    model = det.save(tmp_path / "m.npz")
    f = frames[1][0]
    rgb, depth = tmp_path / "x.png", tmp_path / "x.npy"
    cv2.imwrite(str(rgb), cv2.cvtColor(f.rgb, cv2.COLOR_RGB2BGR))
    np.save(depth, f.depth_as("z"))
    (tmp_path / "K.json").write_text(json.dumps(f.K.matrix.tolist()))
    out = subprocess.run([sys.executable, "-m", "grasplib", "detect", "--model", str(model), "--rgb", str(rgb),
                          "--depth", str(depth), "--intrinsics", str(tmp_path / "K.json"), "--top", "3"],
                         capture_output=True, text=True)
    if det.skip_reason(Frame(f.rgb, f.depth_as("z"), f.K)) is not None:  # needs what an image file cannot carry
        assert out.returncode != 0 and "error" in out.stderr.lower()
        return
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["method"] == name and 1 <= len(res["rectangles"]) <= 3


@pytest.mark.parametrize("name", NAMES)
def test_one_short_robot_trial_runs_to_an_outcome(name, frames):
    from grasplib.sim import primitives, trials
    from grasplib.sim.trial_config import FAILURES, RobotTrialConfig, Setup

    det = trained(name, frames)
    setup = replace(Setup(), trial=replace(RobotTrialConfig(), hold=1.0))
    o = trials.run_robot_trial(primitives.TableSpec((primitives.primitive("small box"),), seed=5), name, setup,
                               detector=det)
    assert o.method == name and o.failure in ("",) + tuple(FAILURES)
    assert o.held == (o.failure == "") and (not o.held or o.grasped and o.reached)
    if o.reached:
        assert len(o.approach) == 3 and abs(np.linalg.norm(o.approach) - 1) < 1e-6


def test_a_misspelt_detector_module_fails_loudly(monkeypatch):
    monkeypatch.setattr(detectors, "_MODULES", detectors._MODULES + ("grasplib.jiang2O11",))
    with pytest.raises(ModuleNotFoundError, match="jiang2O11"):
        detectors.names()


def test_registering_a_class_that_is_not_a_detector_is_refused():
    with pytest.raises(TypeError, match="not a subclass"):
        detectors.register("not-a-detector")(type("Plain", (), {}))
