"""SVM-rank (Joachims 2002, "Optimizing search engines using clickthrough data"), as Jiang 2011 §IV-C uses it.

Within each group (one training image), every item of a higher grade must score above every item of a lower grade:
for a pair ``(i, j)`` with ``y_i > y_j`` the constraint is ``w·(x_i − x_j) ≥ 1 − ξ_ij``. Minimising

    ½‖w‖² + C Σ_ij max(0, 1 − w·(x_i − x_j))²

(the L2-SVM, squared hinge) is a linear SVM without intercept on the pairwise differences. We solve it in the primal
with L-BFGS (the objective is convex and once differentiable): the same optimum as scikit-learn's ``LinearSVC`` with
``C/2`` on the differences ``+d`` labelled ``+1`` and their mirrors ``−d`` labelled ``−1`` (checked in
``tests/test_svm_rank.py``), about ten times faster on our problem sizes. Pairs never cross groups: scores are only
compared within an image. ``C`` is chosen by grouped cross-validation on the training groups only
(:func:`select_C`).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize
from sklearn.model_selection import GroupKFold


def pairs(y: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Every ranking constraint: ``(P, 2)`` int64 index pairs ``(i, j)``, same group, ``y[i] > y[j]``.

    Sorted by group (in order of first appearance), then ``i``, then ``j``.
    """
    y, groups = np.asarray(y, float), np.asarray(groups)
    if y.shape != groups.shape or y.ndim != 1:
        raise ValueError(f"y {y.shape} and groups {groups.shape} must be 1-D of the same length")
    out = []
    _, first = np.unique(groups, return_index=True)
    for g in groups[np.sort(first)]:
        idx = np.flatnonzero(groups == g)
        yi = y[idx]
        ii, jj = np.nonzero(yi[:, None] > yi[None, :])
        out.append(np.column_stack([idx[ii], idx[jj]]))
    return np.concatenate(out).astype(np.int64) if out else np.zeros((0, 2), np.int64)


def pairwise_accuracy(scores: np.ndarray, y: np.ndarray, groups: np.ndarray) -> float:
    """Fraction of the ranking constraints (:func:`pairs`) that ``scores`` satisfy strictly; ties count half."""
    p = pairs(y, groups)
    if len(p) == 0:
        raise ValueError("no ranking constraint: every group has a single grade")
    d = np.asarray(scores, float)[p[:, 0]] - np.asarray(scores, float)[p[:, 1]]
    return float(((d > 0) + 0.5 * (d == 0)).mean())


class SVMRank:
    """Linear SVM-rank without intercept.

    Parameters
    ----------
    C : float
        Penalty on the squared hinge of each violated pair.
    max_pairs_per_group : int or None
        If set, at most this many constraints per group are used, sampled with ``random_state`` (bounds the cost
        when some images hold many candidates); ``None`` uses them all.
    random_state : int or None
        Seed of the pair sampling.
    max_iter : int
        L-BFGS iteration limit; ``converged_`` records whether the gradient tolerance was met.

    Attributes
    ----------
    coef_ : (d,) float64 weights, set by :meth:`fit`; the score of ``x`` is ``coef_ · x``.
    n_pairs_ : int, how many constraints the fit used.
    converged_ : bool, whether L-BFGS met its tolerance within ``max_iter`` iterations.
    """

    def __init__(self, C: float = 1.0, max_pairs_per_group: int | None = None, random_state: int | None = 0,
                 max_iter: int = 2000):
        self.C = C
        self.max_pairs_per_group = max_pairs_per_group
        self.random_state = random_state
        self.max_iter = max_iter

    def _pairs(self, y, groups):
        p = pairs(y, groups)
        if self.max_pairs_per_group is None or len(p) == 0:
            return p
        rng = np.random.default_rng(self.random_state)
        g = np.asarray(groups)[p[:, 0]]
        keep = []
        for gv in np.unique(g):
            idx = np.flatnonzero(g == gv)
            if len(idx) > self.max_pairs_per_group:
                idx = np.sort(rng.choice(idx, self.max_pairs_per_group, replace=False))
            keep.append(idx)
        return p[np.sort(np.concatenate(keep))]

    def fit(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray) -> SVMRank:
        """Learn ``coef_`` from items ``X`` ``(N, d)`` with grades ``y`` ``(N,)`` in groups ``groups`` ``(N,)``."""
        X = np.asarray(X, float)
        p = self._pairs(y, groups)
        if len(p) == 0:
            raise ValueError("SVM-rank needs at least one pair of items with different grades in one group")
        D = X[p[:, 0]] - X[p[:, 1]]
        C = float(self.C)

        def objective(w):
            slack = np.maximum(1.0 - D @ w, 0.0)
            return 0.5 * w @ w + C * (slack @ slack), w - 2.0 * C * (slack @ D)

        res = minimize(objective, np.zeros(D.shape[1]), jac=True, method="L-BFGS-B",
                       options={"maxiter": self.max_iter, "gtol": 1e-8, "ftol": 1e-12})
        self.coef_ = res.x.astype(float)
        self.n_pairs_ = int(len(p))
        self.converged_ = bool(res.success)
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """Scores ``(N,)`` = ``X @ coef_``."""
        return np.asarray(X, float) @ self.coef_


def select_C(X: np.ndarray, y: np.ndarray, groups: np.ndarray, Cs=(0.001, 0.01, 0.1, 1.0), n_splits: int = 3,
             max_pairs_per_group: int | None = None, random_state: int | None = 0) -> tuple[float, dict]:
    """Choose ``C`` by grouped k-fold cross-validation on the training data only (groups never split).

    The criterion is the mean held-out :func:`pairwise_accuracy`; ties go to the smaller ``C`` (more
    regularisation). Folds with no constraint in their held-out part are left out of that fold's mean.

    Returns
    -------
    best_C : float
    scores : dict ``{C: mean held-out pairwise accuracy}``.
    """
    groups = np.asarray(groups)
    n_groups = len(np.unique(groups))
    k = min(n_splits, n_groups)
    if k < 2:
        return float(Cs[0]), {}
    scores = {}
    for C in Cs:
        accs = []
        for tr, te in GroupKFold(n_splits=k).split(X, y, groups):
            if len(pairs(y[te], groups[te])) == 0 or len(pairs(y[tr], groups[tr])) == 0:
                continue
            model = SVMRank(C, max_pairs_per_group, random_state).fit(X[tr], y[tr], groups[tr])
            accs.append(pairwise_accuracy(model.decision_function(X[te]), y[te], groups[te]))
        scores[float(C)] = float(np.mean(accs)) if accs else float("nan")
    finite = {c: s for c, s in scores.items() if np.isfinite(s)}
    if not finite:
        return float(Cs[0]), scores
    best = max(finite.values())
    return min(c for c, s in finite.items() if s >= best - 1e-12), scores
