"""Wall time per single-object robot trial (the target: at most 2 s on one core), printed as JSON.

One trial of each graspable primitive with the centroid-axis detector and the full protocol (30 s hold), once with
the trials' world (20 solver iterations) and once with the labelling's 50, so the speed-up and the agreement of
outcomes between the two are measured rather than assumed. Wall time and process CPU time are both reported (CPU
time is what the trial costs one core; wall time also counts waiting for the core on a loaded machine), with the
load average at the start.

    .venv/bin/python bench/bench_trials.py [--trials-per-object 1] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace

import numpy as np

from grasplib.sim import primitives as P
from grasplib.sim import trial_sets, trials
from grasplib.sim.trial_config import Setup
from grasplib.sim.world import WorldConfig


def measure(setup: Setup, specs: list, method: str) -> tuple[list, list, list]:
    walls, cpus, outcomes = [], [], []
    for spec in specs:
        w0, c0 = time.perf_counter(), time.process_time()
        o = trials.run_robot_trial(spec, method, setup)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
        outcomes.append((o.reached, o.held, o.failure))
    return walls, cpus, outcomes


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials-per-object", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--method", default="centroid-axis")
    args = ap.parse_args()
    specs = trial_sets.single_object_specs(P.PRIMITIVES[:-2], args.trials_per_object, args.seed)
    load = os.getloadavg()[0]
    with trials.native_stdout_to_stderr():
        trials.run_robot_trial(specs[0], args.method)  # warm up: imports, mesh and texture caches
        fast = measure(Setup(), specs, args.method)
        slow = measure(replace(Setup(), world=replace(WorldConfig(), solver_iterations=50)), specs, args.method)
    agree = float(np.mean([a == b for a, b in zip(fast[2], slow[2], strict=True)]))
    report = {
        "benchmark": "single-object robot trial, full protocol (30 s hold), one process",
        "method": args.method, "trials": len(specs), "load_average_1min": round(load, 2),
        "solver_iterations_20": {"wall_s_mean": round(float(np.mean(fast[0])), 3),
                                 "wall_s_median": round(float(np.median(fast[0])), 3),
                                 "cpu_s_mean": round(float(np.mean(fast[1])), 3),
                                 "held": int(sum(o[1] for o in fast[2]))},
        "solver_iterations_50": {"wall_s_mean": round(float(np.mean(slow[0])), 3),
                                 "wall_s_median": round(float(np.median(slow[0])), 3),
                                 "cpu_s_mean": round(float(np.mean(slow[1])), 3),
                                 "held": int(sum(o[1] for o in slow[2]))},
        "outcome_agreement_20_vs_50": round(agree, 3),
        "target_wall_s": 2.0,
    }
    json.dump(report, sys.stdout, sort_keys=True, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
