"""Offline grasp metrics (Jiang 2011 §VI; the Cornell/Jacquard convention; Le 2010 Eq. 3) and trial rates.

Every function states its boundary condition (``≥`` or ``>``); ``tests/test_metrics.py`` pins each one.
Rectangles are corner arrays ``(N, 4, 2)`` in the convention of :mod:`grasplib.rectangles`.
"""

from __future__ import annotations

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


def rectangle_metric(predicted: np.ndarray, labels: np.ndarray, min_overlap: float = 0.5) -> bool:
    """Jiang's rectangle metric: correct iff some label ``G*`` has orientation error ``≤ 30°`` and
    ``|G ∩ G*| / |G| ≥ 0.5`` (the label of maximum overlap among those within the angle, §VI).
    """
    labels = rect._as_corners(labels)
    if len(labels) == 0:
        return False
    p = rect._as_corners(predicted)
    ang = rect.angle_difference(rect.corners_to_centre(p)[:, 2], rect.corners_to_centre(labels)[:, 2])
    ok = ang <= ANGLE_LIMIT + 1e-12
    if not ok.any():
        return False
    return bool(rect.coverage(p, labels[ok]).max() >= min_overlap)


def cornell_metric(predicted: np.ndarray, labels: np.ndarray, min_iou: float = 0.25) -> bool:
    """The Cornell/Jacquard metric of later work: correct iff some label has angle difference ``< 30°`` and
    Jaccard index ``> 0.25`` with the (top-1) prediction.
    """
    labels = rect._as_corners(labels)
    if len(labels) == 0:
        return False
    p = rect._as_corners(predicted)
    ang = rect.angle_difference(rect.corners_to_centre(p)[:, 2], rect.corners_to_centre(labels)[:, 2])
    ok = ang < ANGLE_LIMIT - 1e-12
    if not ok.any():
        return False
    return bool(rect.iou(p, labels[ok]).max() > min_iou)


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
