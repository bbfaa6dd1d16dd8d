"""Le 2010's registered detectors (grasplib.le2010) and its offline tables (grasplib.le2010_offline): where the
training grades come from, the executed rectangles, the learners' objectives, the measures and the folds; and
Jiang's score of given rectangles, which Table II uses."""

from __future__ import annotations

import gzip
import json
from dataclasses import replace

import numpy as np
import pytest

from grasplib import detectors, le2010, metrics
from grasplib import le2010_candidates as le
from grasplib import le2010_offline as offline
from grasplib import rectangles as rect
from grasplib.frame import FrameError


def write_labels(folder, scene: str, contacts, grades) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    labels = [{"contacts": np.asarray(c).tolist(), "grade": int(g), "successes": 0, "tries": 0, "reason": "ok"}
              for c, g in zip(contacts, grades, strict=True)]
    data = {"format": 1, "name": scene, "kind": "single", "index": 0, "split": "train",
            "hands": {"parallel": {"labels": labels}}}
    (folder / f"{scene}.json.gz").write_bytes(gzip.compress(json.dumps(data).encode()))


def test_physics_labels_are_read_for_a_labelled_scene_and_absent_otherwise(cornell_frames, tmp_path):
    frame = cornell_frames[1]
    assert le2010.physics_labels(frame, folder=tmp_path) is None  # a real image: no scene
    scene = replace(frame, meta={**frame.meta, "scene": "single_9999"})
    assert le2010.physics_labels(scene, folder=tmp_path) is None  # a scene without a file
    write_labels(tmp_path, "single_9999", [[[10, 20], [30, 20]], [[5, 5], [9, 9]]], [2, 0])
    contacts, grades = le2010.physics_labels(scene, folder=tmp_path)
    assert contacts.shape == (2, 2, 2) and grades.tolist() == [2, 0]
    assert le2010.physics_labels(scene, hand="three-finger", folder=tmp_path) is None
    (tmp_path / "single_9999.json.gz").write_bytes(b"not gzip")
    with pytest.raises(ValueError, match="single_9999.json.gz"):
        le2010.physics_labels(scene, folder=tmp_path)


def test_rectangle_grades_take_the_best_matching_positive(cornell_frames):
    frame = cornell_frames[1]
    params = rect.corners_to_centre(frame.positives[:1])
    far = params.copy()
    far[:, :2] += 200
    assert le2010.rectangle_grades(frame, np.concatenate([params, far])).tolist() == [1, 0]  # ungraded: Good
    graded = replace(frame, grades=np.full(len(frame.positives), 2))
    assert le2010.rectangle_grades(graded, params).tolist() == [2]


def test_executed_rectangles_open_by_the_margin_beyond_the_contacts(cornell_frames):
    frame = cornell_frames[1]
    cands = le.pairs(frame)
    again = le.pair_candidates(frame, cands.contacts[:50])
    np.testing.assert_allclose(again.params, cands.params[:50])
    np.testing.assert_allclose(again.points, cands.points[:50])
    ex = le.executed_params(again, frame.K.fx, margin_m=0.01)
    z = again.points[:, :, 2].mean(axis=1)
    np.testing.assert_allclose(ex[:, 3] - again.params[:, 3], 2 * 0.01 * frame.K.fx / z)
    np.testing.assert_array_equal(ex[:, [0, 1, 2, 4]], again.params[:, [0, 1, 2, 4]])


@pytest.mark.parametrize("name", ["le2010-ndcg", "le2010-accuracy"])
def test_a_detector_trains_on_rectangle_grades_and_detects_contact_pairs(name, cornell_frames):
    train, test = cornell_frames
    det = detectors.create(name, label_pairs=30).fit(train)
    assert det.summary["grade_sources"] == {"physics": 0, "rectangles": len(train)}
    assert det.summary["candidates"] == 30 * len(train) and sum(det.summary["grades"]) == 30 * len(train)
    d = det.detect(test)
    assert len(d) == d.meta["candidates"] > 0 and d.contacts.shape == (len(d), 2, 2)
    # each rectangle is its contacts' executed one
    params = le.executed_params(le.pair_candidates(test, d.contacts[:5]), test.K.fx)
    np.testing.assert_allclose(d.corners[:5], rect.centre_to_corners(params), atol=1e-9)
    with pytest.raises(FrameError, match=str(test.name)):
        det.detect(replace(test, depth=None))


def test_the_ndcg_detector_ranks_a_separable_query_ideally(cornell_frames, tmp_path):
    """Grades that one feature separates: the NDCG learner must put the Very Good candidates first."""
    frame = replace(cornell_frames[1], meta={**cornell_frames[1].meta, "scene": "single_9998"})
    cands = le.pairs(frame)
    pick = np.linspace(0, len(cands) - 1, 40).astype(int)
    contacts = cands.contacts[pick]
    dist = le2010.le_features.frame_features(frame, contacts)[:, le2010.le_features.FEATURE_NAMES[2].index(
        "c0c1_dist")]
    grades = np.where(dist < np.percentile(dist, 25), 2, 0)  # the shortest pairs are the Very Good ones
    write_labels(tmp_path, "single_9998", contacts, grades)
    det = detectors.create("le2010-ndcg", labels_folder=str(tmp_path), C=10.0).fit([frame])
    assert det.summary["grade_sources"]["physics"] == 1
    s = det.score(le2010.le_features.frame_features(frame, contacts))
    assert metrics.ndcg_at_k(grades, s, 10) == pytest.approx(1.0)


def test_best_threshold_classifies_best():
    s = np.array([0.1, 0.4, 0.35, 0.8, 0.9])
    good = np.array([False, False, True, True, True])
    t = offline.best_threshold(s, good)
    assert ((s > t) == good).sum() == 4  # one error is the best any threshold does here
    assert offline.best_threshold(np.array([1.0, 2.0]), np.array([True, True])) < 1.0


def test_measures_and_object_folds():
    class Q:
        def __init__(self, obj, g):
            self.object, self.g, self.split = obj, np.asarray(g), "test"

    qs = [Q("a", [2, 0, 1]), Q("b", [0, 0, 0]), Q("c", [1, 0])]
    scores = [np.array([3.0, 1.0, 2.0]), np.array([1.0, 2.0, 3.0]), np.array([0.0, 1.0])]
    m = offline.measure(qs, scores, threshold=1.5)
    assert m["ndcg_scenes"] == 2  # the scene without a Good candidate has no ideal ranking
    assert m["ndcg@10"] == pytest.approx((1.0 + metrics.ndcg_at_k(np.array([1, 0]), scores[2])) / 2, abs=1e-4)
    assert m["accuracy"] == pytest.approx(5 / 8)  # 3 + 1 + 1 of the candidates on the right side of 1.5
    folds = offline.object_folds(qs + [Q("a", [1])], k=2)
    objects = [{(qs + [Q("a", [1])])[i].object for i in f} for f in folds]
    assert objects[0].isdisjoint(objects[1]) and sorted(np.concatenate(folds).tolist()) == [0, 1, 2, 3]


def test_jiang_scores_given_rectangles_as_its_search_scores_them(small_rgbd, cornell_frames):
    frame = cornell_frames[1]
    d = small_rgbd.detect(frame)
    s = small_rgbd.score_rectangles(frame, rect.corners_to_centre(d.corners[:5]))
    np.testing.assert_allclose(s, d.scores[:5], rtol=1e-6, atol=1e-6)
    off = rect.corners_to_centre(d.corners[:1]) + np.array([[5000.0, 0, 0, 0, 0]])
    assert small_rgbd.score_rectangles(frame, off)[0] == -np.inf


def test_each_detector_s_default_C_is_the_one_its_committed_study_chose():
    import json

    from grasplib import paths
    from grasplib.detectors import get

    for hand, suffix in (("parallel", ""), ("three-finger", "-three-finger")):
        study = json.loads((paths.DATA / "results" / f"le2010_ranking_{hand}.json").read_text())
        for learner in ("ndcg", "accuracy"):
            assert get(f"le2010-{learner}{suffix}").default_C == study["learners"][learner]["C"], (hand, learner)
