"""Measured time of Jiang 2011's fast search against brute force as the score map grows (one orientation).

Run: ``.venv/bin/python bench/bench_search_scaling.py [--sizes 16 32 64 128 256] [--repeats 5]``. Prints ONE JSON
object: the map sizes (square, ``size × size``), the median wall time of :func:`grasplib.search.max_sum_rectangles`
and of :func:`grasplib.search.brute_force` in milliseconds, their ratio and whether the two agreed, for the stated
opening-width range ``n_range`` (rows), free jaw size, ``top`` = 100 and the default suppression. Single-threaded.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402

import numpy as np  # noqa: E402

from grasplib import search  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 64, 128, 256])
    parser.add_argument("--n-range", type=int, nargs=2, default=[3, 25], metavar=("N_MIN", "N_MAX"))
    parser.add_argument("--top", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--brute-budget-s", type=float, default=20.0,
                        help="skip brute force at a size whose predicted time exceeds this")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    table = search.scaling_table(sizes=args.sizes, n_range=tuple(args.n_range), top=args.top,
                                 repeats=args.repeats, brute_budget_s=args.brute_budget_s, seed=args.seed)
    plain = search.scaling_table(sizes=args.sizes, n_range=tuple(args.n_range), top=args.top, suppress=None,
                                 repeats=args.repeats, brute_budget_s=0.0, seed=args.seed)
    out = {"benchmark": "search_scaling", "task": "one orientation, square standard-normal score maps F1-F3",
           "threads": 1, "python": platform.python_version(), "numpy": np.__version__,
           "processor": platform.processor() or platform.machine(), **table,
           "fast_ms_without_suppression": plain["fast_ms"]}
    print(json.dumps(out, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
