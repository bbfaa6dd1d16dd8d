"""savefig writes stable bytes: re-running a notebook does not change a committed figure; and it writes where
``$GRASPLIB_FIGURES`` says, so a test run never touches ``figures/``."""

import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from grasplib import figures, paths  # noqa: E402
from grasplib import rectangles as R  # noqa: E402


def make_figure():
    fig, ax = plt.subplots(figsize=(3, 2))
    figures.show_image(ax, np.random.default_rng(0).integers(0, 255, (40, 60, 3), dtype=np.uint8), title="t")
    figures.draw_rectangles(ax, R.centre_to_corners([[30, 20, 0.3, 20, 8]]))
    return fig


def test_savefig_bytes_are_stable(tmp_path):
    a = figures.savefig(make_figure(), "a", folder=tmp_path).read_bytes()
    b = figures.savefig(make_figure(), "b", folder=tmp_path).read_bytes()
    assert a == b
    assert b"Software" not in a and b"Matplotlib" not in a
    plt.close("all")


def test_draw_rectangles_uses_jiangs_colours():
    fig, ax = plt.subplots()
    figures.draw_rectangles(ax, R.centre_to_corners([[0, 0, 0, 10, 4]]))
    colours = [line.get_color() for line in ax.lines]
    # v0→v1 (opening) red, v1→v2 (plate) blue, alternating
    assert colours == [figures.OPENING_COLOUR, figures.PLATE_COLOUR] * 2
    plt.close(fig)


def _tree(folder):
    return {p.name: p.stat().st_mtime_ns for p in folder.iterdir()} if folder.is_dir() else {}


def test_savefig_writes_into_the_folder_the_environment_names_and_not_into_figures(tmp_path, monkeypatch):
    committed = paths.REPO / "figures"
    before = _tree(committed)
    monkeypatch.setenv("GRASPLIB_FIGURES", str(tmp_path / "out"))
    out = figures.savefig(make_figure(), "00_probe")
    plt.close("all")
    assert out == tmp_path / "out" / "00_probe.png" and out.is_file()
    assert paths.relative(out) == "figures/00_probe.png"  # what a notebook prints does not depend on the folder
    assert _tree(committed) == before
    monkeypatch.setenv("GRASPLIB_FIGURES", "")  # empty is unset: the repository's figures/
    assert paths.figures() == committed


def test_the_test_run_sends_figures_to_a_temporary_folder_that_kernels_inherit():
    # conftest.py sets it before any test; nbval's kernels are child processes and see the same value
    folder = os.environ.get("GRASPLIB_FIGURES")
    assert folder and not paths.figures().resolve().is_relative_to(paths.REPO.resolve())
    child = subprocess.run([sys.executable, "-c", "from grasplib import paths; print(paths.figures())"],
                           capture_output=True, text=True, check=True).stdout.strip()
    assert child == folder
