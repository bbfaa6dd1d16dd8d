"""Saxena 2008's offline ablation (grasplib.saxena2008_offline): the tie-aware top-1, each group's scores, the study
on held-out scenes."""

from __future__ import annotations

import numpy as np
import pytest

from grasplib import evaluate, metrics
from grasplib import saxena2008 as S
from grasplib import saxena2008_offline as O
from grasplib.sim import dataset, saxena_labelling

TRAIN, TEST = ["single_0003", "single_0005", "single_0009"], ["single_0001", "single_0002"]


def test_top1_is_the_best_scored_and_shares_ties():
    good = np.array([True, False, False, True])
    assert O.top1(good, np.array([3.0, 1.0, 2.0, 0.0])) == 1.0
    assert O.top1(good, np.array([0.0, 1.0, 2.0, 0.0])) == 0.0
    assert O.top1(good, np.zeros(4)) == 0.5  # all tied: a random pick's expectation


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    base = tmp_path_factory.mktemp("ablation")
    out = dataset.export_scenes(TRAIN + TEST, base)
    frames = {f.meta["scene"]: f for f in evaluate.sim_frames(out)}
    det = S.Saxena2008Parallel(points=4, samples=10).fit([frames[n] for n in TRAIN])
    model = det.save(base / "saxena2008.npz")
    return frames, det, model


def test_the_study_scores_each_labelled_configuration_by_each_group(setup):
    frames, det, model = setup
    res = O.study("parallel", model, frames=list(frames.values()), progress=False)
    # only the novel objects' scenes are queries
    assert set(res["scene_names"]) <= set(TEST) and res["scenes"] + res["scenes_without_good"] == len(TEST)
    f = frames[res["scene_names"][0]]
    labels = saxena_labelling.scene_labels(f.meta["scene"], "parallel")
    s = O.scene_scores(det, f, labels)
    assert np.allclose(s["both"], s["image"] + s["cloud"]) and np.all(s["chance"] == 0)
    assert np.allclose(s["cloud"], det.cloud_log_probability(f, labels.configurations))
    # configurations about one seed point share the image term
    for px in np.unique(labels.pixels, axis=0):
        same = np.all(labels.pixels == px, axis=1)
        assert np.ptp(s["image"][same]) == 0
    good = labels.grades >= 1
    assert res["scores"]["both"]["top1"] >= 0 and set(res["scores"]) == set(O.SCORES)
    assert res["scores"]["cloud"]["per_scene_top1"][0] == pytest.approx(O.top1(good, s["cloud"]), abs=1e-4)
    assert res["scores"]["chance"]["per_scene_top1"][0] == pytest.approx(good.mean(), abs=1e-4)
    assert res["scores"]["image"]["per_scene_ndcg"][0] == pytest.approx(metrics.ndcg_at_k(labels.grades, s["image"],
                                                                                          10), abs=1e-4)
    assert res["scores"]["both"]["top1"] == pytest.approx(np.mean(res["scores"]["both"]["per_scene_top1"]), abs=1e-4)


def test_a_model_for_another_hand_is_refused(setup, tmp_path):
    frames, _, model = setup
    with pytest.raises(ValueError, match="not three-finger"):
        O.study("three-finger", model, frames=list(frames.values()), progress=False)
