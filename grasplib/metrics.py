"""Offline grasp metrics (Jiang 2011 §VI; the Cornell/Jacquard convention; Le 2010 Eq. 3) and trial rates.

Every function states its boundary condition (``≥`` or ``>``); ``tests/test_metrics.py`` pins each one.
Rectangles are corner arrays ``(N, 4, 2)`` in the convention of :mod:`grasplib.rectangles`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import rectangles as rect

ANGLE_LIMIT = np.radians(30.0)


def point_metric(predicted: np.ndarray, labels: np.ndarray, threshold: float) -> bool:
    """Saxena's point metric on a rectangle's centre: correct iff ``distance ≤ threshold`` (pixels) to any label centre.

    ``predicted`` is one rectangle ``(4, 2)``; ``labels`` ``(M, 4, 2)``. False when there are no labels.
    """
    labels = rect._as_corners(labels)
    if len(labels) == 0:
        return False
    d = np.linalg.norm(labels.mean(axis=1) - rect._as_corners(predicted).mean(axis=1), axis=1)
    return bool(np.any(d <= threshold))


def rectangle_matches(predicted: np.ndarray, labels: np.ndarray, min_overlap: float = 0.5) -> np.ndarray:
    """Which labels ``(M,)`` bool one predicted rectangle matches by Jiang's rectangle metric: orientation error
    ``≤ 30°`` and ``|G ∩ G*| / |G| ≥ min_overlap``."""
    labels = rect._as_corners(labels)
    if len(labels) == 0:
        return np.zeros(0, bool)
    p = rect._as_corners(predicted)
    ang = rect.angle_difference(rect.corners_to_centre(p)[:, 2], rect.corners_to_centre(labels)[:, 2])
    return (ang <= ANGLE_LIMIT + 1e-12) & (rect.coverage(p, labels)[0] >= min_overlap)


def cornell_matches(predicted: np.ndarray, labels: np.ndarray, min_iou: float = 0.25) -> np.ndarray:
    """Which labels ``(M,)`` bool one predicted rectangle matches by the Cornell metric: angle difference ``< 30°``
    and Jaccard index ``> min_iou``."""
    labels = rect._as_corners(labels)
    if len(labels) == 0:
        return np.zeros(0, bool)
    p = rect._as_corners(predicted)
    ang = rect.angle_difference(rect.corners_to_centre(p)[:, 2], rect.corners_to_centre(labels)[:, 2])
    return (ang < ANGLE_LIMIT - 1e-12) & (rect.iou(p, labels)[0] > min_iou)


def rectangle_metric(predicted: np.ndarray, labels: np.ndarray, min_overlap: float = 0.5) -> bool:
    """Jiang's rectangle metric: correct iff some label ``G*`` has orientation error ``≤ 30°`` and
    ``|G ∩ G*| / |G| ≥ 0.5`` (the label of maximum overlap among those within the angle, §VI).
    """
    return bool(rectangle_matches(predicted, labels, min_overlap).any())


def cornell_metric(predicted: np.ndarray, labels: np.ndarray, min_iou: float = 0.25) -> bool:
    """The Cornell/Jacquard metric of later work: correct iff some label has angle difference ``< 30°`` and
    Jaccard index ``> 0.25`` with the (top-1) prediction.
    """
    return bool(cornell_matches(predicted, labels, min_iou).any())


def dcg_at_k(grades: np.ndarray, scores: np.ndarray, k: int | None, gain: str) -> float:
    """Discounted cumulative gain of ``grades`` ordered by ``scores`` (ties share their average gain, as sklearn)."""
    if gain not in ("exponential", "linear"):
        raise ValueError(f"gain must be 'exponential' or 'linear', got {gain!r}")
    grades, scores = np.asarray(grades, float), np.asarray(scores, float)
    g = 2.0**grades - 1.0 if gain == "exponential" else grades
    n = len(g)
    k = n if k is None else min(k, n)
    discount = 1.0 / np.log2(np.arange(n) + 2.0)
    discount[k:] = 0.0
    order = np.argsort(-scores, kind="stable")
    s_sorted, g_sorted = scores[order], g[order]
    # average the gains of tied scores over the positions they occupy
    _, start, counts = np.unique(-s_sorted, return_index=True, return_counts=True)
    total = 0.0
    for st, ct in zip(start, counts, strict=True):
        total += g_sorted[st : st + ct].mean() * discount[st : st + ct].sum()
    return float(total)


def ndcg_at_k(grades: np.ndarray, scores: np.ndarray, k: int | None = 10, gain: str = "exponential") -> float:
    """NDCG@k of one list (Le 2010 Eq. 3): ``D(r) = 1/log2(1+r)``, gain ``2^g - 1`` (``gain="exponential"``, the
    paper's) or ``g`` (``gain="linear"``, what ``sklearn.metrics.ndcg_score`` uses). Ties in ``scores`` share their
    average gain. A list whose ideal DCG is 0 (no positive grade) scores 0, as in sklearn.
    """
    ideal = dcg_at_k(grades, grades, k, gain)
    return 0.0 if ideal == 0 else dcg_at_k(grades, scores, k, gain) / ideal


def detection_ndcg(corners: np.ndarray, labels: np.ndarray, grades: np.ndarray, k: int = 10,
                   match=cornell_matches) -> float:
    """NDCG@k of a ranked detection list against graded labels (Le 2010 Eq. 3, gain ``2^g - 1``).

    The ``r``-th detection (of ``corners`` ``(N, 4, 2)``, best first) gains the grade of the best-graded label it
    ``match``-es (the Cornell metric by default) among those no earlier detection took — one label, one detection,
    as in detection benchmarks, so near-duplicates of one good rectangle are not counted twice; a detection matching
    none gains 0. The ideal list is the labels' own grades, best first. ``labels`` ``(M, 4, 2)`` and ``grades``
    ``(M,)`` (0 / 1 / 2). Returns 0 when no label has a positive grade.
    """
    labels, grades = rect._as_corners(labels), np.asarray(grades, float).reshape(-1)
    if len(grades) != len(labels):
        raise ValueError(f"{len(labels)} labels but {len(grades)} grades")
    discount = 1.0 / np.log2(np.arange(k) + 2.0)
    ideal = float(((2.0 ** np.sort(grades)[::-1][:k] - 1.0) * discount[: min(k, len(grades))]).sum())
    if ideal == 0:
        return 0.0
    free = np.ones(len(labels), bool)
    dcg = 0.0
    for r, c in enumerate(rect._as_corners(corners)[:k]):
        cand = np.flatnonzero(match(c, labels) & free)
        if len(cand):
            j = cand[np.argmax(grades[cand])]
            free[j] = False
            dcg += (2.0 ** grades[j] - 1.0) * discount[r]
    return dcg / ideal


@dataclass(frozen=True)
class Top1Metric:
    """A metric of one predicted rectangle against a frame's positive labels, as the evaluation iterates them.

    ``accepts(rectangle (4, 2), positives (M, 4, 2), point_threshold) -> bool``; ``ranked``: the evaluation also
    reports the rank of the first accepted rectangle and top-k accuracy; ``protocol`` the text every result file
    carries beside the number (``{t}``: the point threshold in pixels).
    """

    name: str
    accepts: Callable[[np.ndarray, np.ndarray, float], bool]
    protocol: str
    ranked: bool = True


@dataclass(frozen=True)
class RankingMetric:
    """A metric of the whole ranked list against a frame's graded labels (frames without grades are not scored):
    ``score(corners (N, 4, 2), positives (M, 4, 2), grades (M,)) -> float``."""

    name: str
    score: Callable[[np.ndarray, np.ndarray, np.ndarray], float]
    protocol: str


#: The top-1 metrics every evaluation reports, in this order (the keys of its ``accuracy``).
TOP1_METRICS: dict[str, Top1Metric] = {m.name: m for m in (
    Top1Metric("point", lambda c, pos, t: point_metric(c, pos, t),
               "top-1 centre within {t:g} px of some positive label's centre (Saxena's point metric)", ranked=False),
    Top1Metric("rectangle", lambda c, pos, t: rectangle_metric(c, pos),
               "top-1 angle error <= 30 deg and |G ∩ G*|/|G| >= 0.5 for some positive (Jiang 2011 §VI)"),
    Top1Metric("cornell", lambda c, pos, t: cornell_metric(c, pos),
               "top-1 angle difference < 30 deg and Jaccard > 0.25 with some positive (Cornell metric)"),
)}
#: The ranking metrics reported on frames with graded labels (the keys of an evaluation's ``ranking``).
RANKING_METRICS: dict[str, RankingMetric] = {m.name: m for m in (
    RankingMetric("ndcg@10", lambda c, pos, g: detection_ndcg(c, pos, g, 10),
                  "NDCG@10 of the ranked rectangles on graded labels: gain 2^g - 1 of the best-graded label each "
                  "matches by the Cornell metric (each label matched once), discount 1/log2(1 + r) (Le 2010 Eq. 3)"),
)}


def rate(successes: np.ndarray) -> float:
    """Fraction of true values (0.0 for an empty list)."""
    s = np.asarray(successes, dtype=bool)
    return float(s.mean()) if s.size else 0.0


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a success rate: honest error bars for small trial counts."""
    if trials == 0:
        return (0.0, 1.0)
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return (float(max(0.0, centre - half)), float(min(1.0, centre + half)))
