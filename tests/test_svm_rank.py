"""SVM-rank: the pairwise constraints, the primal solution against LinearSVC, a planted ranking recovered."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.svm import LinearSVC

from grasplib.learn.svm_rank import SVMRank, pairs, pairwise_accuracy, select_C


def test_pairs_are_every_higher_over_lower_grade_within_a_group():
    y = np.array([2, 0, 1, 0, 1, 1])
    g = np.array([0, 0, 0, 1, 1, 1])
    p = pairs(y, g)
    # group 0: 2>0, 2>1, 1>0 ; group 1: the two grade-1 items above the grade-0 item, equal grades unordered
    assert {tuple(x) for x in p} == {(0, 1), (0, 2), (2, 1), (4, 3), (5, 3)}
    assert len(p) == 5
    assert len(pairs(np.ones(4), np.arange(4))) == 0  # nothing to rank: single items or equal grades


def test_primal_solution_equals_linearsvc_on_mirrored_differences():
    rng = np.random.default_rng(1)
    X = rng.standard_normal((60, 8))
    y = (X @ rng.standard_normal(8) + 0.5 * rng.standard_normal(60) > 0).astype(float)
    g = np.repeat(np.arange(6), 10)
    C = 0.3
    model = SVMRank(C=C).fit(X, y, g)
    p = pairs(y, g)
    d = X[p[:, 0]] - X[p[:, 1]]
    svc = LinearSVC(C=C / 2, fit_intercept=False, loss="squared_hinge", dual=False, tol=1e-10, max_iter=100000)
    svc.fit(np.vstack([d, -d]), np.r_[np.ones(len(d)), -np.ones(len(d))])
    assert model.converged_
    np.testing.assert_allclose(model.coef_, svc.coef_.ravel(), rtol=1e-4, atol=1e-6)


def test_a_planted_linear_ranking_is_recovered():
    rng = np.random.default_rng(0)
    w_true = rng.standard_normal(20)
    n_groups, per = 40, 12
    X = rng.standard_normal((n_groups * per, 20))
    g = np.repeat(np.arange(n_groups), per)
    s = X @ w_true
    # three grades by the planted score within each image (top 2 → 2, next 3 → 1, rest 0)
    y = np.zeros(len(s))
    for k in range(n_groups):
        idx = np.flatnonzero(g == k)
        order = idx[np.argsort(-s[idx])]
        y[order[:2]], y[order[2:5]] = 2, 1
    train, test = g < 30, g >= 30
    C, scores = select_C(X[train], y[train], g[train], Cs=(0.01, 0.1, 1.0), n_splits=3)
    assert C in (0.01, 0.1, 1.0) and set(scores) == {0.01, 0.1, 1.0}
    model = SVMRank(C=C).fit(X[train], y[train], g[train])
    cos = model.coef_ @ w_true / np.linalg.norm(model.coef_) / np.linalg.norm(w_true)
    assert cos > 0.9
    assert pairwise_accuracy(model.decision_function(X[test]), y[test], g[test]) > 0.9
    # a reversed model violates nearly all of them
    assert pairwise_accuracy(-model.decision_function(X[test]), y[test], g[test]) < 0.1


def test_pairs_never_cross_groups_and_sampling_is_seeded():
    rng = np.random.default_rng(3)
    X = rng.standard_normal((30, 4))
    y = np.tile([1.0, 0, 0, 0, 0], 6)
    g = np.repeat(np.arange(6), 5)
    p = pairs(y, g)
    assert np.all(g[p[:, 0]] == g[p[:, 1]])
    a = SVMRank(C=1.0, max_pairs_per_group=2, random_state=7).fit(X, y, g)
    b = SVMRank(C=1.0, max_pairs_per_group=2, random_state=7).fit(X, y, g)
    assert a.n_pairs_ == 12
    np.testing.assert_array_equal(a.coef_, b.coef_)
    with pytest.raises(ValueError, match="at least one pair"):
        SVMRank().fit(X, np.zeros(30), g)
