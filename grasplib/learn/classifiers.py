"""scikit-learn classifiers kept as plain numeric arrays, so that a model file never holds a pickle.

* A random forest (``RandomForestClassifier``, two classes) becomes its trees' node arrays concatenated —
  ``left``, ``right`` (child node ids, −1 at a leaf, already offset into the concatenation), ``feature``,
  ``threshold`` and ``proba`` (the node's positive-class fraction) — and ``roots`` (each tree's first node).
  :func:`forest_proba` walks every tree for every sample at once, one level per step, and averages the leaves'
  fractions tree by tree as scikit-learn does, comparing features in float32 as its trees do, so it returns
  ``predict_proba(X)[:, 1]`` exactly.
* An SVM (``SVC``, two classes) becomes its decision function: linear ``w`` and ``b``; RBF the support vectors,
  their dual coefficients, ``b`` and ``gamma``. :func:`svm_decision` equals ``decision_function`` to rounding.

``tests/test_zhang2019.py`` checks both against scikit-learn on trained models.
"""

from __future__ import annotations

import numpy as np


def forest_arrays(forest) -> dict[str, np.ndarray]:
    """The node arrays of a fitted two-class ``RandomForestClassifier`` (module docstring)."""
    if len(forest.classes_) != 2:
        raise ValueError(f"a two-class forest is needed, got classes {list(forest.classes_)}")
    left, right, feature, threshold, proba, roots = [], [], [], [], [], []
    offset = 0
    for est in forest.estimators_:
        t = est.tree_
        v = t.value[:, 0, :]
        norm = v.sum(axis=1)
        norm[norm == 0.0] = 1.0
        leaf = t.children_left == -1
        roots.append(offset)
        left.append(np.where(leaf, -1, t.children_left + offset))
        right.append(np.where(leaf, -1, t.children_right + offset))
        feature.append(np.where(leaf, 0, t.feature))
        threshold.append(t.threshold)
        proba.append(v[:, 1] / norm)
        offset += t.node_count
    cat = np.concatenate
    return {"left": cat(left).astype(np.int64), "right": cat(right).astype(np.int64),
            "feature": cat(feature).astype(np.int64), "threshold": cat(threshold).astype(np.float64),
            "proba": cat(proba).astype(np.float64), "roots": np.array(roots, np.int64)}


def forest_proba(arrays: dict[str, np.ndarray], X: np.ndarray) -> np.ndarray:
    """Positive-class probability ``(N,)`` of samples ``X`` ``(N, F)`` under the forest ``arrays``: the mean over
    the trees of the fraction of positives in the leaf each sample reaches."""
    X = np.asarray(X, np.float32)
    left, right, feat, thr = arrays["left"], arrays["right"], arrays["feature"], arrays["threshold"]
    roots = arrays["roots"]
    n = len(X)
    node = np.broadcast_to(roots, (n, len(roots))).copy()  # (N, T)
    rows = np.broadcast_to(np.arange(n)[:, None], node.shape)
    active = left[node] != -1
    while active.any():
        nd = node[active]
        go_left = X[rows[active], feat[nd]] <= thr[nd]
        node[active] = np.where(go_left, left[nd], right[nd])
        active = left[node] != -1
    leaf = arrays["proba"][node]
    out = np.zeros(n)
    for t in range(len(roots)):  # tree by tree, as scikit-learn accumulates
        out += leaf[:, t]
    return out / len(roots)


def svm_arrays(svm) -> dict[str, np.ndarray]:
    """The decision function of a fitted two-class ``SVC`` with a linear or RBF kernel (module docstring)."""
    if len(svm.classes_) != 2:
        raise ValueError(f"a two-class SVM is needed, got classes {list(svm.classes_)}")
    if svm.kernel == "linear":
        return {"kind": np.array([0]), "w": np.asarray(svm.coef_, float).ravel(),
                "b": np.asarray(svm.intercept_, float).ravel()}
    if svm.kernel == "rbf":
        return {"kind": np.array([1]), "support": np.asarray(svm.support_vectors_, float),
                "dual": np.asarray(svm.dual_coef_, float).ravel(), "b": np.asarray(svm.intercept_, float).ravel(),
                "gamma": np.array([float(svm._gamma)])}
    raise ValueError(f"kernel {svm.kernel!r}: only 'linear' and 'rbf' are kept as arrays")


def svm_decision(arrays: dict[str, np.ndarray], X: np.ndarray) -> np.ndarray:
    """``decision_function`` ``(N,)`` of samples ``X`` ``(N, F)``: positive on the positive class's side."""
    X = np.asarray(X, float)
    if int(arrays["kind"][0]) == 0:
        return X @ arrays["w"] + float(arrays["b"][0])
    sv = arrays["support"]
    d2 = (X**2).sum(axis=1)[:, None] - 2.0 * X @ sv.T + (sv**2).sum(axis=1)[None, :]
    K = np.exp(-float(arrays["gamma"][0]) * np.maximum(d2, 0.0))
    return K @ arrays["dual"] + float(arrays["b"][0])
