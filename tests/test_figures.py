"""savefig writes stable bytes: re-running a notebook does not change a committed figure."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from grasplib import figures  # noqa: E402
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
