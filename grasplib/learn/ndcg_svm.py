"""The learner of Le, Kamm, Kara, Ng 2010 §V-B: a linear structural SVM that optimises NDCG@k (Chakrabarti et al.
2008), trained by the 1-slack cutting-plane method (Joachims, Finley, Yu 2009).

The model
    A query ``q`` is one image's candidates: rows ``X_q`` ``(n, d)`` with integer grades ``g_q`` (0 Bad, 1 Good,
    2 Very Good). A ranking ``π`` lists the items best first; its joint feature is
    ``ψ(X_q, π) = Σ_r A(r) x_{π(r)}`` with ``A(r) = 1/log2(1 + r)`` for ranks ``r ≤ k`` and ``A(r) = 0`` beyond, the
    NDCG@k discount itself (the "only top-k positions get weight" form: the paper is silent on ``A``, this is
    Chakrabarti's choice). ``A`` is non-increasing, so ``argmax_π w·ψ(X, π)`` is the sort by ``w·x`` (rearrangement
    inequality): prediction is :meth:`NDCGStructSVM.decision_function` and a sort, as the paper says.
The loss
    ``Δ_q(π) = 1 − NDCG@k(π)``, gain ``2^g − 1``, discount ``1/log2(1 + r)`` (:func:`grasplib.metrics.ndcg_at_k`).
    Ground truth with tied grades (the paper is silent): the ideal rankings differ only inside blocks of equal
    grade. ``ties="average"`` takes ``ψ̄_q`` as their *average*, every item of a block weighted by the mean ``A``
    over the block's positions: the problem is convex and independent of the order of candidates, but an ideal
    ranking then has a positive hinge unless ``w`` scores a whole block alike — the loss pulls tied candidates'
    scores together, which on graded grasp candidates (blocks of a dozen Good ones) costs ranking quality.
    ``ties="latent"`` (the default) takes the ideal ranking that the current ``w`` itself ranks best — grades
    first, ties by ``w·x`` — as the ground truth ``ψ*_q(w)``, as a latent structural SVM does (Yu & Joachims
    2009): the objective is then a difference of convex functions, minimised by the concave–convex procedure
    (CCCP): start from the average's optimum, fix ``ψ*_q`` at the current ``w``, solve the convex problem below
    with it, repeat until the objective falls by less than ``outer_tol`` (relative) or ``max_outer`` rounds
    (``outer_``). Each round does not raise the objective (up to the inner solve's ``ε``); the best round's ``w``
    is kept. A query with no positive grade has every ranking at NDCG 0: it carries no ranking information and is
    left out (``n_skipped_``).
The objective (margin rescaling)
    ``P(w) = ½‖w‖² + (C/n) Σ_q H_q(w)``, ``H_q(w) = max_π [Δ_q(π) + w·(ψ(X_q, π) − ψ̄_q)]`` — the paper's
    ``λ/2‖w‖² + Σ_q ξ_q`` with ``λ = n/C``; no intercept (a ranking ignores shifts of the score).
The oracle
    ``Δ_q + w·ψ`` is linear in the assignment of items to ranks: item ``i`` at rank ``r ≤ k`` adds
    ``A(r)·s_i − D(r)(2^{g_i} − 1)/N_q`` (``s = X w``, ``N_q`` the ideal DCG@k), ranks beyond ``k`` add 0, so the
    most violated ranking is an ``n × min(n, k)`` linear assignment solved exactly by the Hungarian method
    (:func:`most_violated`; :func:`brute_force_most_violated` enumerates every permutation, for tests).
The QP
    1-slack form: ``min ½‖w‖² + Cξ`` s.t. ``w·a_j ≥ b_j − ξ`` for each working-set constraint ``j``, where
    ``a_j = (1/n) Σ_q (ψ̄_q − ψ(X_q, π_qj))`` and ``b_j = (1/n) Σ_q Δ_q(π_qj)``; the set starts with ``(0, 0)``
    (that is ``ξ ≥ 0``). Its dual, ``max_α b·α − ½ αᵀKα`` over ``α ≥ 0, Σα = C`` (``K = [a_i·a_j]``,
    ``w = Σ α_j a_j``), is re-solved after each added constraint by the interior-point solver Clarabel (SLSQP from
    scipy stalls on it at large ``C``); its answer is kept only if it does not lower the dual of the previous ``α``
    padded with 0, so the dual never decreases.
The stopping rule
    Each iteration evaluates the oracle at the current ``w``, giving the exact primal ``P(w)``; ``D(α)`` is a lower
    bound on the optimum (weak duality), so ``gap = P − D ≥ P − P*``. The fit stops when ``gap ≤ C·ε``, which implies
    Joachims' rule that the most violated constraint exceeds the working-set slack ``ξ`` by at most ``ε``
    (``violation_``); with an exact QP the two coincide. Otherwise the new constraint joins the set.
"""

from __future__ import annotations

import itertools

import clarabel
import numpy as np
from scipy import sparse
from scipy.optimize import linear_sum_assignment

from .. import metrics


def ndcg_at_k(grades_in_rank_order: np.ndarray, k: int = 10) -> float:
    """NDCG@k of a list given by its grades best first (gain ``2^g − 1``, 0 when no grade is positive)."""
    g = np.asarray(grades_in_rank_order, float)
    return metrics.ndcg_at_k(g, -np.arange(len(g), dtype=float), k)


def ndcg_loss(g: np.ndarray, order: np.ndarray, k: int = 10) -> float:
    """``Δ(π) = 1 − NDCG@k`` of the ranking ``order`` (item indices, best first) of items graded ``g``."""
    return 1.0 - ndcg_at_k(np.asarray(g)[np.asarray(order)], k)


def rank_weights(n: int, k: int) -> np.ndarray:
    """``A(r)`` for ranks ``1..n``: ``1/log2(1 + r)`` up to ``k``, 0 beyond."""
    a = 1.0 / np.log2(np.arange(n) + 2.0)
    a[k:] = 0.0
    return a


def joint_feature(X: np.ndarray, order: np.ndarray, k: int = 10) -> np.ndarray:
    """``ψ(X, π) = Σ_r A(r) x_{π(r)}`` for the ranking ``order`` (item indices, best first)."""
    X = np.asarray(X, float)
    return rank_weights(len(X), k) @ X[np.asarray(order)]


def ground_truth_feature(X: np.ndarray, g: np.ndarray, k: int = 10) -> np.ndarray:
    """``ψ̄``: the mean of ``ψ`` over every ideal ranking (each block of equal grade gets its positions' mean ``A``)."""
    X, g = np.asarray(X, float), np.asarray(g)
    order = np.argsort(-g, kind="stable")
    a, w = rank_weights(len(g), k), np.empty(len(g))
    gs = g[order]
    for v in np.unique(gs):
        w[order[gs == v]] = a[gs == v].mean()
    return w @ X


def _prepare(X: np.ndarray, g: np.ndarray, k: int) -> tuple:
    """What the oracle reuses for one query: ``X``, ``g``, ``(2^g − 1)/N`` (``N`` the ideal DCG@k) and ``ψ̄``."""
    gain = (2.0 ** np.asarray(g, float) - 1.0) / metrics.dcg_at_k(g, g, k, "exponential")
    return X, g, gain, ground_truth_feature(X, g, k)


def latent_ground_truth(X: np.ndarray, g: np.ndarray, w: np.ndarray, k: int = 10) -> np.ndarray:
    """``ψ*``: ``ψ`` of the ideal ranking that ``w`` ranks best (grades first, ties by ``X w``, then by index)."""
    X = np.asarray(X, float)
    return joint_feature(X, np.lexsort((np.arange(len(g)), -(X @ w), -np.asarray(g))), k)


def _oracle(w: np.ndarray, query: tuple, k: int) -> tuple[np.ndarray, float, float, np.ndarray]:
    """``(order, value, loss, ψ)`` of the most violated ranking of a :func:`_prepare`-d query.

    Item ``i`` at rank ``r ≤ m = min(n, k)`` adds ``A(r)·(s_i − gain_i)`` to ``Δ + w·ψ``; ranks beyond add nothing.
    """
    X, g, gain, psi_bar = query
    s = X @ w
    m = min(len(g), k)
    a = rank_weights(m, m)
    rows, cols = linear_sum_assignment(a[None, :] * (s - gain)[:, None], maximize=True)
    top = rows[np.argsort(cols)]
    rest = np.setdiff1d(np.arange(len(g)), top)
    order = np.concatenate([top, rest[np.argsort(-s[rest], kind="stable")]]).astype(np.int64)
    loss = 1.0 - float(a @ gain[top])
    psi = a @ X[top]
    return order, loss + float(w @ (psi - psi_bar)), loss, psi


def most_violated(w: np.ndarray, X: np.ndarray, g: np.ndarray, k: int = 10) -> tuple[np.ndarray, float]:
    """``argmax_π Δ(π) + w·(ψ(X, π) − ψ̄)`` by the Hungarian method: ``(order, value)``.

    An ``n × min(n, k)`` assignment of items to the top ranks; the other items, which add nothing, follow by
    decreasing score ``X w`` (ties by index). ``g`` must have a positive grade.
    """
    X, g, w = np.asarray(X, float), np.asarray(g), np.asarray(w, float)
    if not np.any(g > 0):
        raise ValueError("most_violated needs a positive grade: without one NDCG is 0 for every ranking")
    order, value, _, _ = _oracle(w, _prepare(X, g, k), k)
    return order, value


def brute_force_most_violated(w: np.ndarray, X: np.ndarray, g: np.ndarray, k: int = 10) -> tuple[np.ndarray, float]:
    """:func:`most_violated` by trying every permutation (small ``n`` only, for tests)."""
    X, g, w = np.asarray(X, float), np.asarray(g), np.asarray(w, float)
    psi_bar, losses = ground_truth_feature(X, g, k), {}  # the loss depends on the top-k grades alone
    best, best_v = None, -np.inf
    for p in itertools.permutations(range(len(g))):
        top = tuple(g[list(p[:k])])
        if top not in losses:
            losses[top] = ndcg_loss(g, p, k)
        v = losses[top] + float(w @ (joint_feature(X, p, k) - psi_bar))
        if v > best_v:
            best, best_v = np.array(p, np.int64), v
    return best, best_v


def _check_queries(queries) -> list[tuple[np.ndarray, np.ndarray]]:
    queries = list(queries)
    if not queries:
        raise ValueError("the query list is empty: fit needs at least one (X, g) query")
    out, d = [], None
    for q, item in enumerate(queries):
        if len(item) != 2:
            raise ValueError(f"query {q} must be a pair (X, g)")
        X, g = np.asarray(item[0], float), np.asarray(item[1])
        if X.ndim != 2 or X.shape[0] == 0:
            raise ValueError(f"query {q}: X must be a non-empty 2-D array (n, d), got shape {X.shape}")
        if d is not None and X.shape[1] != d:
            raise ValueError(f"query {q}: X has {X.shape[1]} features, earlier queries {d}")
        d = X.shape[1]
        if g.ndim != 1 or len(g) != len(X):
            raise ValueError(f"query {q}: X has {len(X)} rows but g has shape {g.shape}; one grade per row")
        if not np.all(np.isfinite(X)):
            raise ValueError(f"query {q}: X has non-finite values")
        integral = g.dtype.kind in "iub" or (g.dtype.kind == "f" and bool(np.all(np.isfinite(g) & (g == np.round(g)))))
        if not integral:
            raise ValueError(f"query {q}: grades must be integers ≥ 0, got dtype {g.dtype} with values {g[:5]}")
        if np.any(g < 0):
            raise ValueError(f"query {q}: grades must be integers ≥ 0, got a minimum of {g.min()}")
        out.append((X, g.astype(np.int64)))
    return out


def _solve_dual(K: np.ndarray, b: np.ndarray, C: float, alpha0: np.ndarray) -> tuple[np.ndarray, str]:
    """``max_α b·α − ½ αᵀKα`` over ``α ≥ 0, Σα = C`` by Clarabel; ``(α, status)``.

    The answer is projected back onto the constraints (clipped at 0, rescaled to sum ``C``) and replaced by the
    feasible ``alpha0`` if it has a lower dual, so the dual never decreases over the cutting-plane iterations.
    """
    m = len(b)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(sparse.csc_matrix(np.triu(K)), -b,
                                    sparse.csc_matrix(np.vstack([np.ones((1, m)), -np.eye(m)])),
                                    np.concatenate([[C], np.zeros(m)]),
                                    [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(m)], settings)
    res = solver.solve()
    alpha = np.clip(np.asarray(res.x, float), 0.0, None)
    if not np.all(np.isfinite(alpha)) or alpha.sum() <= 0:
        return alpha0, str(res.status)
    alpha *= C / alpha.sum()

    def dual(x):
        return x @ b - 0.5 * x @ K @ x

    return (alpha if dual(alpha) >= dual(alpha0) else alpha0), str(res.status)


class NDCGStructSVM:
    """Linear structural SVM for NDCG@k (module docstring: model, loss, ties, oracle, QP, stopping rule).

    Parameters
    ----------
    C : float, weight of the mean structured hinge against ``½‖w‖²``.
    k : int, the NDCG truncation (the paper's 10).
    epsilon : float, tolerance of each convex solve: stop when ``(P − D)/C ≤ epsilon``.
    max_iter : int, the most cutting-plane iterations (oracle calls per query) of each convex solve.
    ties : ``"latent"`` or ``"average"``, the ground truth of tied grades (module docstring).
    max_outer, outer_tol : the CCCP rounds of ``ties="latent"``.

    Attributes (after :meth:`fit`)
    ------------------------------
    coef_ : (d,) weights: the last iterate of the convex solve (the one the stopping rule certified, or the last
        tried); with ``ties="latent"``, of the round with the lowest objective.
    history_ : one dict per iteration of that solve, at its ``w``: ``primal`` ``P(w)``, ``dual`` ``D(α)``, ``gap``,
        ``violation`` (mean oracle value minus the working-set slack ``ξ``), ``qp_gap`` (``½‖w‖² + Cξ − D``: how far
        the last QP answer was from optimal), ``n_constraints`` (working set, counting ``ξ ≥ 0``) and, where a
        constraint was added, ``qp_status`` (Clarabel's status of the QP solved next).
    primal_, dual_, gap_, violation_, n_constraints_ : those of its last iteration; n_iter_ : its iterations.
    converged_ : whether ``gap ≤ C·epsilon`` was met within ``max_iter``.
    outer_ : one dict per round: ``objective`` (the latent objective ``½‖w‖² + C·mean_q H*_q(w)``, ground truth
        ``ψ*(w)``), ``iterations``, ``converged``; a single round with ``ties="average"`` (its objective then the
        convex one).
    n_skipped_ : queries left out for having no positive grade.
    """

    def __init__(self, C: float = 1.0, k: int = 10, epsilon: float = 1e-2, max_iter: int = 500,
                 ties: str = "latent", max_outer: int = 10, outer_tol: float = 1e-3):
        self.C, self.k, self.epsilon, self.max_iter = C, k, epsilon, max_iter
        self.ties, self.max_outer, self.outer_tol = ties, max_outer, outer_tol

    def fit(self, queries) -> NDCGStructSVM:
        """Learn ``coef_`` from ``queries``, a list of ``(X (n, d), g (n,))`` pairs."""
        if not (self.C > 0 and self.epsilon > 0 and int(self.k) >= 1 and int(self.max_iter) >= 1
                and int(self.max_outer) >= 1 and self.outer_tol >= 0):
            raise ValueError(f"need C > 0, epsilon > 0, k ≥ 1, max_iter ≥ 1, max_outer ≥ 1, outer_tol ≥ 0; got "
                             f"C={self.C}, epsilon={self.epsilon}, k={self.k}, max_iter={self.max_iter}, "
                             f"max_outer={self.max_outer}, outer_tol={self.outer_tol}")
        if self.ties not in ("latent", "average"):
            raise ValueError(f"ties must be 'latent' or 'average', got {self.ties!r}")
        qs = _check_queries(queries)
        k = int(self.k)
        used = [(X, g) for X, g in qs if np.any(g > 0)]
        self.n_skipped_ = len(qs) - len(used)
        if not used:
            raise ValueError("no query has a positive grade: NDCG is 0 for every ranking, nothing to learn")
        prepared = [_prepare(X, g, k) for X, g in used]
        self.outer_, best = [], None
        for _ in range(1 if self.ties == "average" else int(self.max_outer)):
            self._solve(prepared)
            w = self.coef_
            if self.ties == "latent":
                # CCCP: the ground truth fixed at this round's w gives both its objective and the next round's problem
                prepared = [(X, g, gain, latent_ground_truth(X, g, w, k)) for X, g, gain, _ in prepared]
                objective = 0.5 * w @ w + self.C * float(np.mean([_oracle(w, q, k)[1] for q in prepared]))
            else:
                objective = self.primal_
            self.outer_.append({"objective": float(objective), "iterations": self.n_iter_,
                                "converged": bool(self.converged_)})
            if best is not None and objective >= best[0]:
                break
            previous, best = best, (objective, w, self._solve_state())
            if previous is not None and previous[0] - objective <= self.outer_tol * abs(previous[0]):
                break
        self._restore(best[2])
        self.coef_ = best[1]
        return self

    def _solve_state(self) -> dict:
        return {key: getattr(self, key) for key in ("history_", "converged_", "primal_", "dual_", "gap_",
                                                      "violation_", "n_iter_", "n_constraints_")}

    def _restore(self, state: dict) -> None:
        for key, value in state.items():
            setattr(self, key, value)

    def _solve(self, prepared: list[tuple]) -> None:
        """The convex problem of the module docstring for ``prepared`` queries (their ground truth fixed), by
        1-slack cutting planes; sets ``coef_`` and the solve's attributes."""
        k, C = int(self.k), float(self.C)
        n, d = len(prepared), prepared[0][0].shape[1]
        A, b = np.zeros((1, d)), np.zeros(1)  # the working set, starting with (0, 0): ξ ≥ 0
        alpha = np.array([C])
        self.history_ = []
        self.converged_ = False
        for _ in range(int(self.max_iter)):
            w = alpha @ A
            a_new, b_new, hinge = np.zeros(d), 0.0, 0.0
            for query in prepared:
                _, v, loss, psi = _oracle(w, query, k)
                a_new += query[3] - psi
                b_new += loss
                hinge += v
            a_new, b_new, hinge = a_new / n, b_new / n, hinge / n
            xi = float(max(0.0, np.max(b - A @ w)))
            primal = 0.5 * w @ w + C * hinge
            dual = float(alpha @ b - 0.5 * w @ w)
            gap = primal - dual
            self.history_.append({"primal": float(primal), "dual": dual, "gap": float(gap),
                                  "violation": float(hinge - xi), "n_constraints": len(b),
                                  "qp_gap": float(0.5 * w @ w + C * xi - dual)})
            if gap <= C * self.epsilon:
                self.converged_ = True
                break
            A, b = np.vstack([A, a_new]), np.append(b, b_new)
            alpha, status = _solve_dual(A @ A.T, b, C, np.append(alpha, 0.0))
            self.history_[-1]["qp_status"] = status
        self.coef_ = w
        last = self.history_[-1]
        self.primal_, self.dual_, self.gap_, self.violation_ = (last[key] for key in
                                                                ("primal", "dual", "gap", "violation"))
        self.n_iter_, self.n_constraints_ = len(self.history_), last["n_constraints"]

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """Scores ``X @ coef_``; sorting them decreasingly is ``argmax_π w·ψ(X, π)``."""
        return np.asarray(X, float) @ self.coef_
