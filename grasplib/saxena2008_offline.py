"""``python -m grasplib saxena-ablation``: what each of Saxena 2008's feature groups adds, measured offline.

Eq. 2 multiplies an image term and a point-cloud term. Here each is asked, on its own and together, to pick the
good configurations among configurations that physics has graded, on objects neither term trained on.

Protocol (every result file carries it under ``protocol``):

* **Data**: the simulated dataset's single-object images (its Cornell export, :func:`grasplib.evaluate.sim_frames`)
  of the *novel* (test) objects whose scene has ``saxena-labels`` for the hand
  (:mod:`grasplib.sim.saxena_labelling`): each scene's configurations sampled about seed points on the object,
  executed by the free-floating hand and graded Bad / Good / Very Good. A scene is a query.
* **Model**: the detector trained by ``python -m grasplib evaluate --method saxena2008 --sim --save-model FILE``
  on the training objects (its image term on their rectangles, its cloud term on their physics-graded
  configurations); its two terms are used as they are.
* **Scores** of a labelled configuration: ``image``, the image term's log-probability at its seed pixel (the
  nearest pixel of the classifier's grid: every configuration about a point shares it); ``cloud``, the cloud
  term's log-probability of the configuration; ``both``, their sum (Eq. 2). ``chance`` scores every one alike.
* **Measures**, per query with a Good or Very Good configuration: **top-1**, whether the best-scored configuration
  is Good (ties: the share of Good among the tied, a random pick among them); **NDCG@10** of the grades as Le 2010
  measures a ranking. Both are averaged over those queries with a 95 % bootstrap interval over queries, and each
  group's top-1 is also given paired against ``both``. Pooled over every test configuration: the area under the
  ROC curve of Good against the score.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import metrics, paths
from .le2010_offline import bootstrap_mean

SCORES = ("chance", "image", "cloud", "both")
OUT = paths.DATA / "results" / "saxena2008_ablation_{hand}.json"
MODEL = paths.DATA / "models" / "saxena2008-sim.npz"


def top1(good: np.ndarray, score: np.ndarray) -> float:
    """Whether the best of ``score`` is ``good``; among tied best scores, the share of them that are good."""
    best = score >= score.max() - 1e-12
    return float(good[best].mean())


def scene_scores(det, frame, labels) -> dict[str, np.ndarray]:
    """Each of :data:`SCORES` for ``labels`` (a scene's :class:`~grasplib.sim.saxena_labelling.HandLabels`)."""
    image = det.image_log_probability(frame, labels.pixels)
    cloud = det.cloud_log_probability(frame, labels.configurations)
    return {"chance": np.zeros(len(image)), "image": image, "cloud": cloud, "both": image + cloud}


def study(hand: str = "parallel", model: Path | None = None, frames=None, progress: bool = True) -> dict:
    """The ablation as the module docstring describes it; returns the JSON-ready result."""
    from sklearn.metrics import roc_auc_score

    from . import evaluate
    from .detect import load_detector
    from .sim import saxena_labelling

    t0 = time.perf_counter()
    model = MODEL if model is None else Path(model)
    det = load_detector(model)
    if det.hand != hand:
        raise ValueError(f"{paths.relative(model)} holds a {det.name!r} model, for the {det.hand} hand, not {hand}")
    frames = evaluate.sim_frames() if frames is None else frames
    per: dict[str, list] = {k: [] for k in SCORES}
    nd: dict[str, list] = {k: [] for k in SCORES}
    pooled: dict[str, list] = {k: [] for k in SCORES}
    goods, scenes, without_good = [], [], 0
    tested = [f for f in frames if f.meta.get("split") == "test"]
    for i, f in enumerate(tested):
        labels = saxena_labelling.scene_labels(f.meta["scene"], hand)
        if labels is None or len(labels.grades) == 0:
            continue
        s = scene_scores(det, f, labels)
        good = labels.grades >= 1
        goods.append(good)
        for k in SCORES:
            pooled[k].append(s[k])
        if not good.any():
            without_good += 1
            continue
        scenes.append(f.meta["scene"])
        for k in SCORES:
            per[k].append(top1(good, s[k]))
            nd[k].append(metrics.ndcg_at_k(labels.grades, s[k], 10))
        if progress and len(scenes) % 20 == 0:
            print(f"saxena-ablation: {len(scenes)} scenes ({i + 1}/{len(tested)} test frames)", file=sys.stderr,
                  flush=True)
    if not scenes:
        raise ValueError(f"saxena-ablation: no test scene with {hand} labels and a good configuration")
    good = np.concatenate(goods)
    out = {"hand": hand, "model": paths.relative(model),
           "protocol": __doc__.split("Protocol (every result file carries it under ``protocol``):")[1].strip(),
           "scenes": len(scenes), "scenes_without_good": without_good, "configurations": int(len(good)),
           "good": int(good.sum()), "scene_names": scenes, "scores": {}}
    both = np.array(per["both"])
    for k in SCORES:
        t, n = np.array(per[k]), np.array(nd[k])
        res = {"top1": round(float(t.mean()), 4), "top1_bootstrap95": bootstrap_mean(t),
               "ndcg@10": round(float(n.mean()), 4), "ndcg@10_bootstrap95": bootstrap_mean(n),
               "auc": round(float(roc_auc_score(good, np.concatenate(pooled[k]))), 4),
               "per_scene_top1": [round(float(x), 4) for x in t], "per_scene_ndcg": [round(float(x), 4) for x in n]}
        if k != "both":
            res["top1_minus_both"] = {"mean": round(float((t - both).mean()), 4),
                                      "bootstrap95": bootstrap_mean(t - both)}
        out["scores"][k] = res
    out["seconds"] = round(time.perf_counter() - t0, 1)
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--hand", choices=("parallel", "three-finger"), default="parallel")
    p.add_argument("--model", type=Path, default=None, help="default data/models/saxena2008-sim.npz")
    p.add_argument("--out", type=Path, default=None, help="default data/results/saxena2008_ablation_<hand>.json")
    p.add_argument("--no-progress", action="store_true")


def run(args: argparse.Namespace) -> int:
    from .cli import UserError

    model = args.model or MODEL
    if not Path(model).is_file():
        raise UserError(f"{paths.relative(model)} does not exist: train it with `python -m grasplib evaluate "
                        "--method saxena2008 --sim --save-model data/models/saxena2008-sim.npz`")
    try:
        res = study(args.hand, model, progress=not args.no_progress)
    except ValueError as e:
        raise UserError(str(e)) from None
    out = args.out or Path(str(OUT).format(hand=args.hand))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    print(json.dumps({k: v for k, v in res.items() if k not in ("protocol", "scene_names")}, sort_keys=True))
    return 0
