"""Time to physics-label the novel-object trials' fresh drops on one core (``grasplib.sim.drop_labelling``).

Run: ``taskset -c 0 .venv/bin/python bench/bench_drop_labels.py [--every K]``. Labels every K-th of the 87 drops
(default 9: 10 drops over the categories) exactly as ``python -m grasplib experiments`` does, without writing
anything, and prints one JSON object: seconds per drop (mean, median, range), trials per drop and per second, and
the projected time of the whole pass. Measured here, never asserted in a test.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from grasplib.sim import drop_labelling, trial_sets
from grasplib.sim import drop_labels as D


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=9, help="label every K-th drop (default 9)")
    args = parser.parse_args()
    drops = D.drops(trial_sets.novel_object_specs(10, 0))
    seconds, trials = [], []
    for q in drops[:: max(1, args.every)]:
        t0 = time.perf_counter()
        with trials.native_stdout_to_stderr():
            record = drop_labelling.label(q)
        seconds.append(time.perf_counter() - t0)
        trials.append(record["trials"])
    s = np.array(seconds)
    print(json.dumps({
        "drops_timed": len(s), "drops_in_pass": len(drops),
        "seconds_per_drop_mean": round(float(s.mean()), 2), "seconds_per_drop_median": round(float(np.median(s)), 2),
        "seconds_per_drop_range": [round(float(s.min()), 2), round(float(s.max()), 2)],
        "trials_per_drop_mean": round(float(np.mean(trials)), 1),
        "trials_per_second": round(float(np.sum(trials) / s.sum()), 1),
        "projected_pass_minutes_one_core": round(float(s.mean()) * len(drops) / 60, 1),
        "load_average_1min": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(),
    }, sort_keys=True))


if __name__ == "__main__":
    main()
