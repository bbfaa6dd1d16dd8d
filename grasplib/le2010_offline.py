"""``python -m grasplib le-ranking``: Le 2010 Tables I and II offline, on physics-graded contact candidates.

Protocol (every result file carries it under ``protocol``):

* **Data**: the simulated dataset's single-object images (its Cornell export, :func:`grasplib.evaluate.sim_frames`)
  whose scene has ``le-labels`` grades for the hand, split object-wise as the dataset is: the training objects'
  scenes to learn from, the novel objects' scenes to test on. Each scene is a query: its labelled candidates (a
  stratified subset of its pairs, :mod:`grasplib.sim.le_labelling`) with their physics grades 0 / 1 / 2.
* **Features**: :mod:`grasplib.features.le` of each labelled candidate on the exported frame (the image the
  detectors see), standardised on the training rows.
* **Learners**, the detectors' own (:mod:`grasplib.le2010`): ``accuracy`` (a linear SVM, Good or Very Good against
  Bad) and ``ndcg`` (the NDCG@10 structural SVM, tied grades by the latent ideal ranking), with ``ndcg-average``
  (the same with the average of the ideal rankings as ground truth: the convex form, for comparison); and
  ``saxena2008`` (Table II's previous method, the paper's: Saxena 2008's image and cloud terms, the committed
  model trained on the same simulated training objects, ``evaluate --method saxena2008 --sim``) scoring each pair
  as the parallel-jaw configuration that closes on its contacts, approaching along the optical axis
  (:func:`grasplib.saxena2008_sampling.contact_pair_configurations`; the image term at the pair's midpoint), and
  ``jiang2011`` (Jiang's SVM-rank, the committed two-step RGB-D model trained on the same simulated training
  objects' rectangles), scoring each pair's executed rectangle with its own features; both for pairs only.
  Each learner's ``C`` is chosen from
  :data:`C_GRID` by 3-fold cross-validation over the training objects (a fold holds out whole objects), each by its
  own objective: classification accuracy for ``accuracy``, NDCG@10 for ``ndcg``.
* **Measures** on the test scenes: NDCG@10 of each scene's candidates ranked by the score (gain ``2^g − 1``,
  discount ``1 / log2(1 + r)``, against the scene's own ideal ranking), averaged over the scenes with a Good or
  Very Good candidate, with a 95 % bootstrap interval over scenes; classification accuracy of every test
  candidate, Good (grade ≥ 1) when its score is above a threshold — the SVM's 0, and for a ranker the threshold
  that classifies its training candidates best — with the Wilson interval.
* **Repeats**: each learner retrained (its ``C`` kept) on ``repeats`` bootstrap resamples of the training scenes:
  the mean and standard deviation of both measures are the training's own spread. ``ndcg`` minus ``accuracy`` is
  also given per test scene (paired) with its bootstrap interval.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import le2010, metrics, paths
from .features import le as le_features

C_GRID = (0.01, 0.1, 1.0, 10.0)
LEARNERS = ("accuracy", "ndcg", "ndcg-average")
BOOTSTRAP = 2000
OUT = paths.DATA / "results" / "le2010_ranking_{hand}.json"
PAPER = {"table1": {"accuracy": {"accuracy": 93.67, "ndcg@10": 83.27}, "ndcg": {"accuracy": 91.43, "ndcg@10": 88.52}},
         "table2": {"saxena2008": {"accuracy": 76.21, "ndcg@10": 72.04}, "le2010": {"accuracy": 91.43,
                                                                                   "ndcg@10": 88.52}}}


class Query:
    """One scene's labelled candidates: ``X`` features, ``g`` grades, ``params`` executed rectangles, and names."""

    def __init__(self, frame, X, g, params, contacts):
        self.scene, self.object = frame.meta["scene"], frame.meta.get("object_name")
        self.split, self.X, self.g, self.params = frame.meta["split"], X, g, params
        self.contacts = contacts


def load_queries(hand: str = "parallel", frames=None, progress: bool = True) -> tuple[list[Query], list, int]:
    """Every exported single-object frame with physics labels for ``hand`` as a :class:`Query`, the frames, and
    the number of labelled scenes left out for having no candidate (a scene without a triple the hand can take:
    nothing to rank)."""
    from . import evaluate
    from . import le2010_candidates as le

    frames = evaluate.sim_frames() if frames is None else frames
    out, kept, empty = [], [], 0
    for i, f in enumerate(frames):
        labels = le2010.physics_labels(f, hand)
        if labels is None:
            continue
        contacts, g = labels
        if len(g) == 0:
            empty += 1
            continue
        X = le_features.frame_features(f, contacts).astype(float)
        params = le.executed_params(le.pair_candidates(f, contacts), f.K.fx) if contacts.shape[1] == 2 else None
        out.append(Query(f, X, g, params, contacts))
        kept.append(f)
        if progress and (i + 1) % 50 == 0:
            print(f"le-ranking: features of {i + 1}/{len(frames)} frames", file=sys.stderr, flush=True)
    return out, kept, empty


# ------------------------------------------------------------------------------------------------- measures
def scene_ndcg(g: np.ndarray, s: np.ndarray) -> float:
    return metrics.ndcg_at_k(g, s, 10)


def best_threshold(s: np.ndarray, good: np.ndarray) -> float:
    """The score threshold (between two successive scores) that classifies ``good`` best by ``s > t``."""
    order = np.argsort(s)
    ss, gg = s[order], good[order].astype(int)
    # t below everything: all Good; each cut after index i makes 0..i Bad
    correct = np.concatenate([[gg.sum()], gg.sum() - np.cumsum(gg) + np.cumsum(1 - gg)])
    i = int(np.argmax(correct))
    if i == 0:
        return float(ss[0] - 1.0)
    return float((ss[i - 1] + ss[i]) / 2) if i < len(ss) else float(ss[-1] + 1.0)


def bootstrap_mean(values: np.ndarray, seed: int = 0) -> list[float]:
    v = np.asarray(values, float)
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, len(v), (BOOTSTRAP, len(v)))].mean(axis=1)
    return [round(float(np.percentile(means, 2.5)), 4), round(float(np.percentile(means, 97.5)), 4)]


def measure(test: list[Query], scores: list[np.ndarray], threshold: float) -> dict:
    """NDCG@10 and accuracy of per-query ``scores`` on ``test`` (module docstring)."""
    ranked = [i for i, q in enumerate(test) if (q.g > 0).any()]
    nd = np.array([scene_ndcg(test[i].g, scores[i]) for i in ranked])
    good = np.concatenate([q.g >= 1 for q in test])
    pred = np.concatenate(scores) > threshold
    right = int((good == pred).sum())
    lo, hi = metrics.wilson_interval(right, len(good))
    return {"ndcg@10": round(float(nd.mean()), 4), "ndcg@10_bootstrap95": bootstrap_mean(nd),
            "ndcg_scenes": len(ranked), "per_scene_ndcg": [round(float(x), 4) for x in nd],
            "accuracy": round(right / len(good), 4), "accuracy_wilson95": [round(lo, 4), round(hi, 4)],
            "candidates": int(len(good)), "threshold": round(float(threshold), 6)}


# ------------------------------------------------------------------------------------------------- learners
def fit(learner: str, train: list[Query], C: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                             float, float]:
    """``(mean, scale, coef, intercept, threshold)`` of ``learner`` on ``train``."""
    mu, sd = le2010.standardiser(np.concatenate([q.X for q in train]))
    qs = [((q.X - mu) / sd, q.g) for q in train]
    if not learner.startswith("ndcg"):
        coef, b, _ = le2010.learn_accuracy(qs, C, seed)
        return mu, sd, coef, b, 0.0  # the SVM classifies by its decision function's sign
    coef, b, _ = le2010.learn_ndcg(qs, C, "average" if learner == "ndcg-average" else "latent")
    s = np.concatenate([X @ coef for X, _ in qs])
    return mu, sd, coef, b, best_threshold(s, np.concatenate([g >= 1 for _, g in qs]))


def predict(model, test: list[Query]) -> list[np.ndarray]:
    mu, sd, coef, b, _ = model
    return [((q.X - mu) / sd) @ coef + b for q in test]


def object_folds(queries: list[Query], k: int = 3) -> list[np.ndarray]:
    """``k`` folds of query indices, each holding out whole objects (objects dealt in sorted order)."""
    objects = sorted({q.object for q in queries})
    fold_of = {o: i % k for i, o in enumerate(objects)}
    return [np.array([i for i, q in enumerate(queries) if fold_of[q.object] == j]) for j in range(k)]


def choose_C(learner: str, train: list[Query], grid=C_GRID, k: int = 3) -> tuple[float, dict]:
    """The ``C`` of ``grid`` with the best cross-validated objective of ``learner`` (module docstring)."""
    folds = object_folds(train, k)
    cv = {}
    for C in grid:
        vals = []
        for j in range(k):
            held = set(folds[j].tolist())
            tr = [q for i, q in enumerate(train) if i not in held]
            te = [train[i] for i in folds[j]]
            model = fit(learner, tr, C)
            m = measure(te, predict(model, te), model[4])
            vals.append(m["ndcg@10"] if learner.startswith("ndcg") else m["accuracy"])
        cv[str(C)] = round(float(np.mean(vals)), 4)
    best = max(grid, key=lambda C: (cv[str(C)], -C))  # ties: the smaller C, the stronger regularisation
    return best, cv


def jiang_scores(det, frames: list, queries: list[Query]) -> list[np.ndarray]:
    """Jiang's score of each query's executed rectangles (``det``: a loaded Jiang model); a rectangle it cannot
    score (off its grid) ranks below the query's others."""
    by = {f.meta["scene"]: f for f in frames}
    out = []
    for q in queries:
        s = det.score_rectangles(by[q.scene], q.params)
        ok = np.isfinite(s)
        out.append(np.where(ok, s, s[ok].min() - 1.0) if ok.any() else np.zeros(len(s)))
    return out


def saxena_scores(det, frames: list, queries: list[Query]) -> list[np.ndarray]:
    """Saxena's Eq. 2 log-probability of each query's pairs (``det``: a loaded parallel-jaw Saxena 2008 model) as
    configurations closing on their contacts (module docstring); a pair without depth at a contact ranks below
    the query's others."""
    from . import le2010_candidates as le
    from . import saxena2008_sampling

    by = {f.meta["scene"]: f for f in frames}
    out = []
    for q in queries:
        f = by[q.scene]
        near = le_features.nearest_depth_map(np.asarray(f.depth_as("z"), float), le.DEFAULT.contact_window_px)
        P = le_features.contact_points(near, f.K, q.contacts)
        ok = np.all(np.isfinite(P), axis=(1, 2)) & (np.linalg.norm(P[:, 1] - P[:, 0], axis=1) > 1e-6)
        s = np.full(len(q.g), -np.inf)
        if ok.any():
            configs = saxena2008_sampling.contact_pair_configurations(P[ok, 0], P[ok, 1], [0.0, 0.0, 1.0])
            mid = q.contacts[ok].mean(axis=1)
            s[ok] = det.image_log_probability(f, mid) + det.cloud_log_probability(f, configs)
        out.append(np.where(ok, s, s[ok].min() - 1.0) if ok.any() else np.zeros(len(s)))
    return out


def study(hand: str = "parallel", repeats: int = 5, jiang_model: Path | None = None, progress: bool = True,
          saxena_model: Path | None = None) -> dict:
    """Tables I and II as the module docstring describes them; returns the JSON-ready result."""
    t0 = time.perf_counter()
    queries, frames, empty = load_queries(hand, progress=progress)
    train = [q for q in queries if q.split == "train"]
    test = [q for q in queries if q.split == "test"]
    if not train or not test:
        raise ValueError(f"le-ranking: {len(train)} training and {len(test)} test scenes with {hand} labels")
    out = {"hand": hand, "protocol": __doc__.split("Protocol (every result file carries it under ``protocol``):")
           [1].strip(), "train_scenes": len(train), "test_scenes": len(test), "scenes_without_candidates": empty,
           "train_grades": np.bincount(np.concatenate([q.g for q in train]), minlength=3).tolist(),
           "test_grades": np.bincount(np.concatenate([q.g for q in test]), minlength=3).tolist(),
           "paper": PAPER, "learners": {}}
    scores = {}
    for learner in LEARNERS:
        C, cv = choose_C(learner, train)
        model = fit(learner, train, C)
        scores[learner] = predict(model, test)
        res = {"C": C, "cv": cv, **measure(test, scores[learner], model[4])}
        reps = []
        for r in range(repeats):
            rng = np.random.default_rng(r)
            sample = [train[i] for i in rng.integers(0, len(train), len(train))]
            m = fit(learner, sample, C, seed=r)
            reps.append(measure(test, predict(m, test), m[4]))
        res["repeats"] = {"n": repeats, **{f"{k}_{stat}": round(float(f([x[k] for x in reps])), 4)
                                          for k in ("ndcg@10", "accuracy")
                                          for stat, f in (("mean", np.mean), ("std", np.std))}}
        out["learners"][learner] = res
        if progress:
            print(f"le-ranking: {learner} C={C} ndcg@10 {res['ndcg@10']} accuracy {res['accuracy']}",
                  file=sys.stderr, flush=True)
    diff = np.array(out["learners"]["ndcg"]["per_scene_ndcg"]) - np.array(out["learners"]["accuracy"]["per_scene_ndcg"])
    out["ndcg_minus_accuracy"] = {"mean": round(float(diff.mean()), 4), "bootstrap95": bootstrap_mean(diff)}
    if hand == "parallel":
        from .detect import load_detector

        model = jiang_model or paths.DATA / "models" / "jiang2011-two-step-rgbd-sim.npz"
        det = load_detector(model)
        js, train_s = jiang_scores(det, frames, test), jiang_scores(det, frames, train)
        thr = best_threshold(np.concatenate(train_s), np.concatenate([q.g >= 1 for q in train]))
        out["learners"]["jiang2011"] = {"model": paths.relative(model), **measure(test, js, thr)}
        model = saxena_model or paths.DATA / "models" / "saxena2008-sim.npz"
        det = load_detector(model)
        ss, train_s = saxena_scores(det, frames, test), saxena_scores(det, frames, train)
        thr = best_threshold(np.concatenate(train_s), np.concatenate([q.g >= 1 for q in train]))
        out["learners"]["saxena2008"] = {"model": paths.relative(model), **measure(test, ss, thr)}
    out["seconds"] = round(time.perf_counter() - t0, 1)
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--hand", choices=("parallel", "three-finger"), default="parallel")
    p.add_argument("--repeats", type=int, default=5, help="bootstrap retrainings for the spread (default 5)")
    p.add_argument("--out", type=Path, default=None, help="default data/results/le2010_ranking_<hand>.json")
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from .cli import UserError

    if args.repeats < 0:
        raise UserError(f"--repeats must be >= 0, got {args.repeats}")
    try:
        res = study(args.hand, args.repeats, progress=not args.no_progress)
    except ValueError as e:
        raise UserError(str(e)) from None
    out = args.out or Path(str(OUT).format(hand=args.hand))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    print(json.dumps({k: v for k, v in res.items() if k not in ("protocol", "paper")}, sort_keys=True)[:2000])
    return 0

