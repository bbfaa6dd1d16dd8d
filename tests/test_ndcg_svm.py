"""The NDCG structural SVM (Le 2010 §V-B): the Hungarian oracle against every permutation, the loss, training on
planted rankings, the primal/dual bookkeeping of the cutting-plane method, determinism and input checks."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from grasplib.learn.ndcg_svm import (
    NDCGStructSVM,
    brute_force_most_violated,
    ground_truth_feature,
    joint_feature,
    latent_ground_truth,
    most_violated,
    ndcg_at_k,
    ndcg_loss,
)


def planted_queries(n_queries=12, n=25, d=6, noise=0.0, seed=0, cuts=(0.6, 0.85)):
    """Queries whose grades are thresholds (at the quantiles ``cuts``) of a hidden linear score plus ``noise``
    (separable when ``noise == 0``)."""
    rng = np.random.default_rng(seed)
    w_true = rng.standard_normal(d)
    out = []
    for _ in range(n_queries):
        X = rng.standard_normal((n, d))
        s = X @ w_true + noise * rng.standard_normal(n)
        out.append((X, np.digitize(s, np.quantile(s, cuts))))
    return out


def mean_ndcg(queries, w, k=10):
    return float(np.mean([ndcg_at_k(g[np.argsort(-(X @ w), kind="stable")], k) for X, g in queries]))


def test_oracle_equals_brute_force_over_every_permutation():
    rng = np.random.default_rng(3)
    for trial in range(60):
        n = 6 if trial % 4 == 0 else int(rng.integers(1, 6))
        k = int(rng.integers(1, n + 2))  # k < n, k = n and k > n
        X = rng.standard_normal((n, 3))
        g = rng.integers(0, 3, n) if trial % 3 else rng.integers(1, 2, n) * rng.integers(0, 2, n)  # many ties
        if not g.any():
            g[0] = 2
        w = rng.standard_normal(3) * rng.choice([0.0, 0.05, 1.0, 20.0])
        order, value = most_violated(w, X, g, k)
        _, best = brute_force_most_violated(w, X, g, k)
        assert sorted(order) == list(range(n))
        assert value == pytest.approx(best, abs=1e-10)
        # the value it reports is the value of the ranking it returns
        direct = ndcg_loss(g, order, k) + w @ (joint_feature(X, order, k) - ground_truth_feature(X, g, k))
        assert value == pytest.approx(direct, abs=1e-10)


def test_ground_truth_feature_is_the_mean_over_the_ideal_rankings():
    rng = np.random.default_rng(4)
    X, g, k = rng.standard_normal((6, 2)), np.array([1, 0, 2, 1, 0, 1]), 3
    ideal = [p for p in itertools.permutations(range(6)) if ndcg_loss(g, p, k) < 1e-12 and
             list(g[list(p)]) == sorted(g, reverse=True)]
    mean = np.mean([joint_feature(X, p, k) for p in ideal], axis=0)
    assert np.allclose(ground_truth_feature(X, g, k), mean)


def test_ndcg_of_the_ideal_ranking_is_one_and_of_the_reverse_lower():
    g = np.array([0, 2, 1, 0, 1, 2, 0])
    ideal, reverse = np.sort(g)[::-1], np.sort(g)
    assert ndcg_at_k(ideal, 10) == pytest.approx(1.0)
    assert ndcg_at_k(ideal, 2) == pytest.approx(1.0)
    assert ndcg_at_k(reverse, 10) < ndcg_at_k(ideal, 10)
    assert ndcg_at_k(reverse, 3) == pytest.approx(0.0)  # the three zeros fill the top 3
    # gain 2^g − 1, discount 1/log2(1 + r)
    assert ndcg_at_k([1, 2], 10) == pytest.approx((1 + 3 / np.log2(3)) / (3 + 1 / np.log2(3)))
    assert ndcg_loss(g, np.argsort(-g, kind="stable"), 10) == pytest.approx(0.0)


def test_training_on_separable_queries_ranks_them_almost_perfectly():
    train = planted_queries(seed=0)
    model = NDCGStructSVM(C=10.0, k=10, epsilon=1e-3).fit(train)
    assert model.converged_
    fitted = mean_ndcg(train, model.coef_)
    assert fitted > 0.97
    rng = np.random.default_rng(1)
    assert fitted > max(mean_ndcg(train, rng.standard_normal(6)) for _ in range(5))
    test = planted_queries(seed=0, n_queries=24)[12:]  # same hidden score, new images
    assert mean_ndcg(test, model.decision_function(np.eye(6))) > 0.9


def test_primal_dual_bookkeeping_of_the_cutting_plane_method():
    queries = planted_queries(noise=0.5, seed=2)
    C, eps = 5.0, 1e-3
    model = NDCGStructSVM(C=C, k=5, epsilon=eps, ties="average").fit(queries)
    h = model.history_
    assert model.converged_ and model.n_iter_ == len(h) > 1
    primal, dual = np.array([x["primal"] for x in h]), np.array([x["dual"] for x in h])
    assert np.all(primal >= dual - 1e-12)
    assert np.all(np.diff(dual) >= -1e-12)  # the working set only grows, and the QP never lowers the dual
    assert model.gap_ <= C * eps
    assert model.violation_ <= eps  # Joachims' promise: the most violated constraint is within ε of the slack
    assert [x["n_constraints"] for x in h] == list(range(1, len(h) + 1))
    # the reported primal is the objective at coef_: ½‖w‖² + C · mean hinge from the oracle
    w = model.coef_
    hinge = np.mean([most_violated(w, X, g, 5)[1] for X, g in queries])
    assert model.primal_ == pytest.approx(0.5 * w @ w + C * hinge, rel=1e-9)
    # an iteration budget too small is reported, not hidden
    short = NDCGStructSVM(C=C, k=5, epsilon=eps, max_iter=2, ties="average").fit(queries)
    assert not short.converged_ and short.n_iter_ == 2 and short.gap_ > C * eps


def test_fits_are_deterministic_and_ignore_the_order_of_candidates():
    queries = planted_queries(noise=0.3, seed=5)
    a = NDCGStructSVM(C=2.0, epsilon=1e-5, ties="average").fit(queries)
    b = NDCGStructSVM(C=2.0, epsilon=1e-5, ties="average").fit(queries)
    assert np.array_equal(a.coef_, b.coef_) and a.history_ == b.history_
    la, lb = (NDCGStructSVM(C=2.0, epsilon=1e-5).fit(queries) for _ in range(2))
    assert np.array_equal(la.coef_, lb.coef_) and la.outer_ == lb.outer_
    # shuffled candidates: the same problem, so the same optimum w*; P is 1-strongly convex, so each ε-optimal fit
    # lies within sqrt(2·gap) of w*
    rng = np.random.default_rng(0)
    shuffled = [(X[p], g[p]) for X, g in queries for p in [rng.permutation(len(g))]]
    c = NDCGStructSVM(C=2.0, epsilon=1e-5, ties="average").fit(shuffled)
    assert a.converged_ and c.converged_
    assert np.linalg.norm(a.coef_ - c.coef_) <= np.sqrt(2 * a.gap_) + np.sqrt(2 * c.gap_)


def tied_queries(seed=0):
    """Queries like graded grasp candidates: a third of each one's 40 items tied at Good."""
    return planted_queries(n_queries=16, n=40, noise=0.8, seed=seed, cuts=(2 / 3,))


def latent_objective(w, queries, C, k=10):
    """``½‖w‖² + C·mean_q max_π [Δ + w·(ψ(π) − ψ*(w))]`` by brute force over the oracle's ranking."""
    hinge = []
    for X, g in queries:
        order, _ = most_violated(w, X, g, k)
        hinge.append(ndcg_loss(g, order, k) + w @ (joint_feature(X, order, k) - latent_ground_truth(X, g, w, k)))
    return 0.5 * w @ w + C * float(np.mean(hinge))


def test_latent_ties_lower_the_objective_round_by_round():
    train = tied_queries(seed=1)
    average = NDCGStructSVM(C=1.0, ties="average").fit(train)
    latent = NDCGStructSVM(C=1.0).fit(train)
    objectives = [r["objective"] for r in latent.outer_]
    assert len(objectives) > 1 and all(r["converged"] for r in latent.outer_)
    # CCCP: each round no higher than the last (up to the inner solve's tolerance), the best one kept
    assert all(b <= a + latent.C * latent.epsilon for a, b in zip(objectives, objectives[1:], strict=False))
    assert objectives[-1] < objectives[0]
    # its first round is the average's problem, so it starts where the average ends
    assert objectives[0] == pytest.approx(latent_objective(average.coef_, train, latent.C), rel=1e-9)
    assert latent_objective(latent.coef_, train, latent.C) == pytest.approx(min(objectives), rel=1e-9)
    # the latent objective is the average's with the best ideal ranking in place of the mean one: never above it
    assert min(objectives) <= average.primal_ + 1e-9


def test_queries_without_a_positive_grade_are_skipped():
    queries = planted_queries(n_queries=4, seed=6)
    X0 = np.ones((5, 6))
    model = NDCGStructSVM(C=1.0).fit(queries + [(X0, np.zeros(5, int))])
    assert model.n_skipped_ == 1
    assert np.allclose(model.coef_, NDCGStructSVM(C=1.0).fit(queries).coef_)
    with pytest.raises(ValueError, match="no query has a positive grade"):
        NDCGStructSVM().fit([(X0, np.zeros(5, int))])


@pytest.mark.parametrize("queries, message", [
    ([], "empty"),
    ([(np.ones((3, 2)), np.array([0.5, 1.0, 2.0]))], "integers ≥ 0"),
    ([(np.ones((3, 2)), np.array([0, -1, 2]))], "integers ≥ 0"),
    ([(np.ones((3, 2)), np.array(["a", "b", "c"]))], "integers ≥ 0"),
    ([(np.ones((3, 2)), np.array([0, 1]))], "3 rows"),
    ([(np.ones(3), np.array([0, 1, 2]))], "2-D"),
    ([(np.ones((3, 2)), np.array([0, 1, 2])), (np.ones((2, 4)), np.array([0, 1]))], "4 features"),
    ([(np.full((2, 2), np.nan), np.array([0, 1]))], "non-finite"),
])
def test_bad_input_raises_a_clear_value_error(queries, message):
    with pytest.raises(ValueError, match=message):
        NDCGStructSVM().fit(queries)


def test_bad_hyperparameters_raise():
    with pytest.raises(ValueError, match="C > 0"):
        NDCGStructSVM(C=0.0).fit(planted_queries(n_queries=2))
    with pytest.raises(ValueError, match="positive grade"):
        most_violated(np.zeros(2), np.ones((3, 2)), np.zeros(3, int))


def test_the_latent_ground_truth_is_the_ideal_ranking_the_weights_prefer():
    rng = np.random.default_rng(4)
    X, g, w = rng.standard_normal((6, 3)), np.array([1, 0, 1, 2, 1, 0]), rng.standard_normal(3)
    ideal = [p for p in itertools.permutations(range(6)) if ndcg_loss(g, p, 4) == pytest.approx(0.0)]
    best = max(w @ joint_feature(X, p, 4) for p in ideal)
    assert w @ latent_ground_truth(X, g, w, 4) == pytest.approx(best)
    assert w @ latent_ground_truth(X, g, w, 4) >= w @ ground_truth_feature(X, g, 4) - 1e-12
