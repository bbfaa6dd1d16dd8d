"""Labelling throughput on one core: physics trials per second and labelled images per minute.

Run: ``.venv/bin/python bench/bench_labelling.py [--scenes N]``. Prints one JSON object. Wall-clock figures depend
on the machine and its load (printed beside them), so CPU-time rates are printed too; they are measured here,
never asserted in a test.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from grasplib import candidates
from grasplib.sim import dataset as ds
from grasplib.sim import labelling as lab
from grasplib.sim import objects as objs
from grasplib.sim import scene as sc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=4, help="single-object scenes labelled end to end")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    catalogue = objs.load_catalogue()
    plan = ds.BuildPlan(seed=args.seed)
    # 1. trials/s: the trial loop alone (world built once, state restored per trial)
    trials, trial_time, trial_cpu = 0, 0.0, 0.0
    for index in range(args.scenes):
        ids = ds.scene_objects(plan, "single", index, catalogue)
        spec = sc.sample_scene("bench", "single", 1000 + index, ids, catalogue)
        frame, world, bodies = sc.render_frame(spec, catalogue)
        cands = candidates.sample_candidates(frame.meta["ideal_depth"], frame.object_ids, frame.K,
                                      np.random.default_rng(index))
        labeller = lab.Labeller(world, bodies, frame.meta["camera"], frame.meta["ideal_depth"])
        t0, c0 = time.perf_counter(), time.process_time()
        for i, c in enumerate(cands):
            labeller.label(c, seed=index, index=i)
        trial_time += time.perf_counter() - t0
        trial_cpu += time.process_time() - c0
        trials += labeller.trials_run
        world.close()
    # 2. images/minute: the whole per-scene job of the build (drop, settle, render, sample, label, encode)
    t0, c0 = time.perf_counter(), time.process_time()
    total_trials = 0
    for index in range(args.scenes):
        rec = ds.label_scene(plan, "single", index)
        ds.encode(rec)
        total_trials += rec["trials"]
    scene_time, scene_cpu = time.perf_counter() - t0, time.process_time() - c0
    print(json.dumps({
        "trials": trials, "trials_per_second_one_core": round(trials / trial_time, 2),
        "trials_per_cpu_second": round(trials / trial_cpu, 2),
        "target_trials_per_second": 10,
        "images": args.scenes, "images_per_minute_one_core": round(60 * args.scenes / scene_time, 2),
        "images_per_cpu_minute": round(60 * args.scenes / scene_cpu, 2),
        "trials_per_image": round(total_trials / args.scenes, 1),
        "load_average_1min": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(),
    }, sort_keys=True))


if __name__ == "__main__":
    main()
