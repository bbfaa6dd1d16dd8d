"""``python -m grasplib COMMAND …`` — one entry point; each command lives in the module that owns its concept.

A command module exposes ``add_arguments(parser)`` and ``run(args) -> int``; it is imported only when its command
runs, so a slow import (pybullet, scikit-learn) never delays another command.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# command -> (module, one-line help)
COMMANDS = {
    "inspect": ("grasplib.datasets.inspect", "describe a Cornell-layout folder as one JSON object"),
    "dataset": ("grasplib.sim.dataset", "build or extend the physics-labelled simulated dataset"),
    "evaluate": ("grasplib.evaluate", "train a detector on Cornell-layout folders and evaluate it on another"),
    "detect": ("grasplib.detect", "run a saved detector on one RGB(-D) image"),
    "bench": ("grasplib.bench", "speed benchmarks, printed as JSON"),
    "classifiers": ("grasplib.zhang2019_offline", "Zhang 2019 offline: RF and SVMs classifying labelled rectangles"),
    "le-labels": ("grasplib.sim.le_labelling", "physics labels of Le 2010's contact candidates (pairs and triples)"),
    "saxena-labels": ("grasplib.sim.saxena_labelling", "physics labels of Saxena 2008's gripper configurations"),
    "le-ranking": ("grasplib.le2010_offline", "Le 2010 Tables I-II offline: NDCG against accuracy training"),
    "saxena-ablation": ("grasplib.saxena2008_offline", "Saxena 2008 offline: what the image and cloud terms add"),
    "trials": ("grasplib.sim.trials", "robot grasp trials in PyBullet"),
    "experiments": ("grasplib.sim.experiments", "remake the committed trial reports of data/trials/"),
    "notebooks": ("grasplib.notebooks", "execute the notebooks in order, in place"),
}


class UserError(Exception):
    """An error caused by the user's input (a file, a flag): printed as one line, exit status 2."""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m grasplib", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    wanted = argv[0] if argv and argv[0] in COMMANDS else None
    modules = {}
    for name, (module, help_) in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if name == wanted:  # import only the module of the command being run
            modules[name] = importlib.import_module(module)
            modules[name].add_arguments(p)
    args = parser.parse_args(argv)
    try:
        return int(modules[args.command].run(args) or 0)
    except UserError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
