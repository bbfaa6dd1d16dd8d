"""Metric boundaries (≥ vs >) and NDCG against scikit-learn."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.metrics import ndcg_score

from grasplib import metrics as M
from grasplib import rectangles as R


def rect(x, y, w, h, theta=0.0):
    return R.centre_to_corners([[x, y, theta, w, h]])


LABEL = rect(0, 0, 10, 4)


def test_rectangle_metric_overlap_boundary_is_inclusive():
    # shifted by 5 px along the opening: exactly half of the prediction lies inside the label
    assert R.coverage(rect(5, 0, 10, 4), LABEL)[0, 0] == 0.5
    assert M.rectangle_metric(rect(5, 0, 10, 4)[0], LABEL)
    assert not M.rectangle_metric(rect(5.01, 0, 10, 4)[0], LABEL)


def test_rectangle_metric_angle_boundary_is_inclusive():
    inside = rect(0, 0, 2, 1, np.radians(30))  # small prediction fully inside the label, rotated exactly 30°
    assert M.rectangle_metric(inside[0], LABEL)
    assert not M.rectangle_metric(rect(0, 0, 2, 1, np.radians(30.01))[0], LABEL)


def test_rectangle_metric_uses_coverage_of_the_prediction_not_iou():
    small = rect(0, 0, 4, 2)  # fully inside: coverage 1, IoU 0.2
    assert M.rectangle_metric(small[0], LABEL)
    assert not M.cornell_metric(small[0], LABEL)


def test_cornell_metric_boundaries_are_strict():
    # equal areas, intersection 4/10 of each: IoU = 4 / 16 = 0.25 exactly → fails the strict > 0.25
    shifted = rect(6, 0, 10, 4)
    assert R.iou(shifted, LABEL)[0, 0] == 0.25
    assert not M.cornell_metric(shifted[0], LABEL)
    assert M.cornell_metric(rect(5.9, 0, 10, 4)[0], LABEL)
    # exactly 30° fails the strict < 30°, just below passes
    assert not M.cornell_metric(rect(0, 0, 10, 4, np.radians(30))[0], LABEL)
    assert M.cornell_metric(rect(0, 0, 10, 4, np.radians(29.9))[0], LABEL)


def test_a_90_degree_rotated_copy_fails_the_angle_rule():
    sq = rect(0, 0, 6, 6)
    turned = rect(0, 0, 6, 6, np.pi / 2)
    assert R.iou(turned, sq)[0, 0] == pytest.approx(1.0)
    assert not M.rectangle_metric(turned[0], sq)
    assert not M.cornell_metric(turned[0], sq)
    assert M.rectangle_metric(sq[0], sq) and M.cornell_metric(sq[0], sq)


def test_point_metric_boundary_is_inclusive_and_ignores_orientation():
    assert M.point_metric(rect(3, 4, 10, 4)[0], LABEL, threshold=5.0)  # distance exactly 5
    assert not M.point_metric(rect(3, 4.01, 10, 4)[0], LABEL, threshold=5.0)
    # Jiang §VI: the point metric accepts a grasp in a bad orientation that the rectangle metric rejects
    crossed = rect(0, 0, 10, 4, np.pi / 2)
    assert M.point_metric(crossed[0], LABEL, threshold=5.0) and not M.rectangle_metric(crossed[0], LABEL)


def test_best_over_several_labels():
    labels = np.concatenate([rect(100, 100, 10, 4), LABEL])
    assert M.rectangle_metric(LABEL[0], labels) and M.cornell_metric(LABEL[0], labels)
    assert not M.rectangle_metric(LABEL[0], np.zeros((0, 4, 2)))


grades_st = st.lists(st.integers(0, 2), min_size=2, max_size=12)


@settings(max_examples=300, deadline=None)
@given(grades_st, st.data(), st.sampled_from([None, 1, 3, 10]))
def test_ndcg_agrees_with_sklearn(grades, data, k):
    scores = data.draw(st.lists(st.integers(0, 4), min_size=len(grades), max_size=len(grades)))  # ties on purpose
    g, s = np.array(grades, float), np.array(scores, float)
    if g.sum() == 0:
        assert M.ndcg_at_k(g, s, k) == 0.0
        return
    assert M.ndcg_at_k(g, s, k, gain="linear") == pytest.approx(ndcg_score([g], [s], k=k), abs=1e-12)
    assert M.ndcg_at_k(g, s, k, gain="exponential") == pytest.approx(ndcg_score([2**g - 1], [s], k=k), abs=1e-12)


def test_ndcg_of_the_ideal_order_is_one_and_reversal_is_worse():
    g = np.array([2, 1, 1, 0, 0, 0])
    assert M.ndcg_at_k(g, g, k=10) == 1.0
    assert M.ndcg_at_k(g, -g, k=3) < 0.5


def test_wilson_interval_brackets_the_rate():
    lo, hi = M.wilson_interval(87, 100)
    assert lo < 0.87 < hi and 0.78 < lo and hi < 0.93
    assert M.wilson_interval(0, 0) == (0.0, 1.0)


def test_evaluation_counts_the_rank_of_the_first_correct_rectangle():
    from grasplib import evaluate
    from grasplib.camera import KINECT_V1
    from grasplib.detectors import Detections, Detector
    from grasplib.frame import Frame

    label = R.centre_to_corners(np.array([[100.0, 100.0, 0.0, 40.0, 20.0]]))
    wrong = R.centre_to_corners(np.array([[300.0, 200.0, 0.0, 40.0, 20.0]]))[0]
    frame = Frame(np.zeros((480, 640, 3), np.uint8), None, KINECT_V1, positives=label, meta={"image_id": 7})

    class Ranked(Detector):  # a detector whose (k+1)-th rectangle is the label; k < 0: nothing detected
        def __init__(self, k):
            super().__init__()
            self.k, self.fitted = k, True

        def fit(self, frames):
            return self

        def state(self):
            return {}, {}

        @classmethod
        def from_state(cls, arrays, meta):
            return cls(0)

        def detect(self, f):
            if self.k < 0:
                return Detections.empty()
            corners = np.stack([wrong] * self.k + [label[0]] + [wrong])
            return Detections(corners, -np.arange(len(corners), dtype=float))

    res = evaluate.evaluate_frames(Ranked(2), [frame], per_image=True)
    assert res["accuracy"]["rectangle"] == 0.0 and res["accuracy"]["cornell"] == 0.0
    assert res["top_k"]["rectangle"] == {"1": 0.0, "3": 1.0, "5": 1.0, "10": 1.0}
    assert res["per_image"][0]["rectangle_rank"] == 2 and res["per_image"][0]["cornell_rank"] == 2
    top = evaluate.evaluate_frames(Ranked(0), [frame], per_image=True)
    assert top["accuracy"]["rectangle"] == 1.0 and top["top_k"]["cornell"]["1"] == 1.0
    none = evaluate.evaluate_frames(Ranked(-1), [frame], per_image=True)
    assert none["no_detection"] == 1 and none["per_image"][0]["rectangle_rank"] is None
    assert none["top_k"]["rectangle"]["10"] == 0.0


def test_detection_ndcg_is_one_for_the_labels_in_grade_order_and_counts_each_label_once():
    labels = R.centre_to_corners(np.array([[100.0, 100.0, 0.0, 40.0, 20.0], [300.0, 200.0, 0.5, 40.0, 20.0],
                                           [500.0, 300.0, 1.0, 40.0, 20.0]]))
    grades = np.array([1.0, 2.0, 0.0])
    best_first = labels[[1, 0, 2]]
    assert M.detection_ndcg(best_first, labels, grades) == pytest.approx(1.0)
    worse = M.detection_ndcg(labels[[0, 1, 2]], labels, grades)
    expected = (1 + 3 / np.log2(3)) / (3 + 1 / np.log2(3))
    assert worse == pytest.approx(expected)
    # the Very Good label found twice gains once: the duplicate at rank 2 takes nothing
    dup = M.detection_ndcg(labels[[1, 1]], labels, grades)
    assert dup == pytest.approx(3 / (3 + 1 / np.log2(3)))
    assert M.detection_ndcg(np.zeros((0, 4, 2)), labels, grades) == 0.0
    assert M.detection_ndcg(labels, labels, np.zeros(3)) == 0.0


def test_every_registered_metric_states_its_protocol():
    from grasplib import evaluate

    protocols = evaluate.metric_protocols(15)
    assert set(protocols) == set(M.TOP1_METRICS) | set(M.RANKING_METRICS)
    assert "15 px" in protocols["point"] and all(protocols.values())
