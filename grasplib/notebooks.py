"""Execute the notebooks in order, in place: the command that regenerates every figure and table.

Each ``notebooks/NN_topic.ipynb`` runs top to bottom in a fresh ``python3`` kernel started in ``notebooks/``; its
outputs are written back with volatile metadata (execution timestamps) removed, so that a re-run of unchanged code
changes no byte of the notebook.
"""

from __future__ import annotations

import argparse
import time

import nbformat
from nbclient import NotebookClient

from . import paths


def notebook_files() -> list:
    """Every ``NN_topic.ipynb`` of ``notebooks/``, in reading order."""
    return sorted(paths.NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def strip_volatile(nb: nbformat.NotebookNode) -> None:
    """Remove what changes on every run without meaning anything (timestamps, kernel versions)."""
    nb.metadata.pop("widgets", None)
    nb.metadata.get("language_info", {}).pop("version", None)
    for cell in nb.cells:
        cell.metadata.pop("execution", None)


def execute(path, timeout: int = 1800) -> float:
    """Run one notebook in place; returns its wall time in seconds. Raises on the first failing cell."""
    nb = nbformat.read(path, as_version=4)
    start = time.perf_counter()
    NotebookClient(nb, timeout=timeout, kernel_name="python3",
                   resources={"metadata": {"path": str(paths.NOTEBOOKS)}}).execute()
    strip_volatile(nb)
    nbformat.write(nb, path)
    return time.perf_counter() - start


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("names", nargs="*", help="notebook names or prefixes (default: all, in order)")


def run(args: argparse.Namespace) -> int:
    files = notebook_files()
    if args.names:
        files = [f for f in files if any(f.name.startswith(n) or f.stem == n for n in args.names)]
    for f in files:
        print(f"running {paths.relative(f)} …", flush=True)
        print(f"  done in {execute(f):.0f} s", flush=True)
    return 0
