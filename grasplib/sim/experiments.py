"""``python -m grasplib experiments`` — every committed robot-trial report of ``data/trials/``, remade by one command.

Each report is one run of ``python -m grasplib trials …`` with the arguments listed in :data:`REPORTS`; notebooks 05
and 09 read the reports, so they re-execute in the test budget while the trials themselves (the README gives how
long they take) do not. Reports are made one after another, or ``--jobs N`` at a time, and each is written
in one piece when its run finishes. Reports that already exist are kept unless named with ``--force``, so an
interrupted run resumes where it stopped (to remake everything resumably: delete the reports, then run).

Before any novel-object report, the fresh drops among its scenes are labelled by physics
(:mod:`grasplib.sim.drop_labelling`, ``data/trials/drop_labels/``), once: made only where missing, never by
``--force``, since they depend on the scenes and not on the detectors.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

from .. import paths
from ..files import atomic_write
from . import drop_labelling, drop_labels
from .trial_sets import novel_object_specs

OUT = paths.DATA / "trials"
JIANG_REAL = ("--method", "jiang2011-two-step-rgbd", "--model", "data/models/jiang2011-two-step-rgbd.npz")
JIANG_SIM = ("--method", "jiang2011-two-step-rgbd", "--model", "data/models/jiang2011-two-step-rgbd-sim.npz")
ZHANG_SIM = ("--method", "zhang2019-rf", "--model", "data/models/zhang2019-rf-sim.npz")
DETECTORS = {  # report name part → detector arguments
    "jiang2011-two-step-rgbd": JIANG_REAL,
    "jiang2011-two-step-rgbd-sim": JIANG_SIM,
    "oracle": ("--method", "oracle"),
    "centroid-axis": ("--method", "centroid-axis"),
    "random-candidate": ("--method", "random-candidate"),
    "zhang2019-rf-sim": ZHANG_SIM,
    "zhang2019-no-rf": ("--method", "zhang2019-no-rf"),
    "le2010-ndcg-sim": ("--method", "le2010-ndcg", "--model", "data/models/le2010-ndcg-sim.npz"),
    "le2010-accuracy-sim": ("--method", "le2010-accuracy", "--model", "data/models/le2010-accuracy-sim.npz"),
    "le2010-ndcg-three-finger-sim": ("--method", "le2010-ndcg-three-finger",
                                     "--model", "data/models/le2010-ndcg-three-finger-sim.npz"),
    "le2010-accuracy-three-finger-sim": ("--method", "le2010-accuracy-three-finger",
                                         "--model", "data/models/le2010-accuracy-three-finger-sim.npz"),
    "saxena2008-sim": ("--method", "saxena2008", "--model", "data/models/saxena2008-sim.npz"),
    "saxena2008-image-only-sim": ("--method", "saxena2008-image-only",
                                  "--model", "data/models/saxena2008-image-only-sim.npz"),
}
# Le 2010 Table III: the eight kinds, 20 trials each, Le's four detectors (both hands) and Jiang 2011; desk clearing
# of 2 to 8 objects, 10 scenes each, Le's NDCG ranking with each hand against Jiang 2011
LE2010_TRIALS, LE2010_CLEARING = 20, range(2, 9)
LE2010_DETECTORS = ("le2010-ndcg-sim", "le2010-accuracy-sim", "le2010-ndcg-three-finger-sim",
                    "le2010-accuracy-three-finger-sim", "jiang2011-two-step-rgbd-sim")
LE2010_CLEARING_DETECTORS = ("le2010-ndcg-sim", "le2010-ndcg-three-finger-sim", "jiang2011-two-step-rgbd-sim")
# Saxena 2008: Table 1 is the novel-object trials (every novel category, by size class); Table 2 one grasp on each
# of 40 piles of six novel objects ("more than five"); Table 3 one grasp on each of 50 dish racks; each against the
# image-only baseline
SAXENA2008_DETECTORS = ("saxena2008-sim", "saxena2008-image-only-sim")
SAXENA2008_CLUTTER, SAXENA2008_CLUTTER_TRIALS, SAXENA2008_RACK_TRIALS = 6, 40, 50
NOVEL_TRIALS, NOVEL_SEED = 10, 0
NOVEL = ("--objects", "test", "--trials", str(NOVEL_TRIALS), "--seed", str(NOVEL_SEED), "--rows")


def _primitives(trials: int = 10) -> tuple[str, ...]:
    return ("--objects", "primitives", "--trials", str(trials), "--seed", "0", "--rows")


def _reports() -> dict[str, tuple[str, ...]]:
    r: dict[str, tuple[str, ...]] = {}
    for name, det in DETECTORS.items():
        if name.startswith(("le2010-", "saxena2008")):  # Le's reports are Table III's, Saxena's its own, below
            continue
        r[f"novel_{name}"] = det + NOVEL
        r[f"primitives_{name}"] = det + _primitives()
    for name in LE2010_DETECTORS:
        r[f"le2010_{name}"] = DETECTORS[name] + ("--objects", "le2010", "--trials", str(LE2010_TRIALS), "--seed", "0",
                                                 "--rows")
    for n in LE2010_CLEARING:
        for name in LE2010_CLEARING_DETECTORS:
            r[f"desk{n}_{name}"] = DETECTORS[name] + ("--clear", str(n), "--trials", "10", "--seed", "0", "--rows")
    for name in SAXENA2008_DETECTORS:
        r[f"novel_{name}"] = DETECTORS[name] + NOVEL
        r[f"clutter{SAXENA2008_CLUTTER}_{name}"] = DETECTORS[name] + (
            "--clutter", str(SAXENA2008_CLUTTER), "--trials", str(SAXENA2008_CLUTTER_TRIALS), "--seed", "0", "--rows")
        r[f"rack_{name}"] = DETECTORS[name] + ("--rack", "--trials", str(SAXENA2008_RACK_TRIALS), "--seed", "0",
                                               "--rows")
    for name in ("jiang2011-two-step-rgbd-sim", "centroid-axis"):
        r[f"novel_{name}_open-rectangle"] = DETECTORS[name] + NOVEL + ("--open", "rectangle")
    for name in ("jiang2011-two-step-rgbd-sim", "oracle", "centroid-axis"):
        r[f"novel_{name}_no-clearance"] = DETECTORS[name] + NOVEL + ("--no-clearance",)
    r["primitives_centroid-axis_calib3mm"] = (DETECTORS["centroid-axis"] + _primitives(3) +
                                              ("--calibration-error", "0.003"))
    r["primitives_oracle_builtin-ik"] = DETECTORS["oracle"] + _primitives(3) + ("--ik", "builtin")
    for n in (5, 8):
        for name in ("jiang2011-two-step-rgbd-sim", "oracle", "centroid-axis", "random-candidate", "zhang2019-rf-sim",
                     "zhang2019-no-rf"):
            r[f"clearing{n}_{name}"] = DETECTORS[name] + ("--clear", str(n), "--trials", "3", "--seed", "0", "--rows")
    return r


REPORTS = _reports()


def command(name: str) -> list[str]:
    """The command line that makes report ``name``."""
    return ["python", "-m", "grasplib", "trials", *REPORTS[name]]


def make(name: str) -> tuple[str, float, str]:
    """Run report ``name``'s trials and write ``data/trials/<name>.json`` when they finish. Returns
    ``(name, seconds, error)``; a failed run leaves no report (and any earlier one untouched)."""
    OUT.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, *command(name)[1:]], capture_output=True, text=True, cwd=paths.REPO,
                         env={**os.environ, "OMP_NUM_THREADS": "1"})
    if res.returncode != 0:
        tail = res.stderr.strip().splitlines()[-1:] or [f"exit status {res.returncode}"]
        return name, time.perf_counter() - t0, tail[0]
    atomic_write(OUT / f"{name}.json", res.stdout)
    return name, time.perf_counter() - t0, ""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("names", nargs="*", metavar="NAME", help="reports to make (default: all; see --list)")
    parser.add_argument("--force", action="store_true", help="remake the reports even if they exist")
    parser.add_argument("--jobs", type=int, default=1, help="trial runs at a time (default 1)")
    parser.add_argument("--list", action="store_true", help="print each report's command and whether it exists")


def run(args: argparse.Namespace) -> int:
    from ..cli import UserError

    unknown = sorted(set(args.names) - set(REPORTS))
    if unknown:
        raise UserError(f"unknown report(s) {', '.join(unknown)}; `--list` shows them")
    names = args.names or list(REPORTS)
    if args.list:
        specs = novel_object_specs(NOVEL_TRIALS, NOVEL_SEED)
        n = len(drop_labels.drops(specs))
        print(f"drop labels (data/trials/drop_labels): {n - len(drop_labels.unlabelled(specs))} of {n} made")
        for n in names:
            state = "made" if (OUT / f"{n}.json").is_file() else "missing"
            print(f"{n:52s} {state:8s} {' '.join(command(n))}")
        return 0
    todo = [n for n in names if args.force or not (OUT / f"{n}.json").is_file()]
    if any(n.startswith("novel_") for n in todo):
        # the novel-object reports' fresh drops get their physics labels first (resumable, kept once made)
        made = drop_labelling.make_missing(novel_object_specs(NOVEL_TRIALS, NOVEL_SEED), args.jobs)
        print(f"drop labels: {made['made']} made, {made['already_made']} already made", flush=True)
    print(f"{len(todo)} of {len(names)} reports to make, {max(1, args.jobs)} at a time", flush=True)
    failed = []
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for name, seconds, error in pool.map(make, todo):
            print(f"  {name}: {'FAILED: ' + error if error else 'done'} in {seconds:.0f} s", flush=True)
            if error:
                failed.append(name)
    if failed:
        print(f"{len(failed)} failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
