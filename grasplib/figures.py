"""Saving figures with stable bytes, and the plot helpers shared by the notebooks.

Plot functions take an ``ax`` and return it; they never call ``plt.show()``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from . import paths
from . import rectangles as rect

# Jiang 2011 Fig. 1–2 colours: blue where the plates sit, red along the opening.
PLATE_COLOUR = "#1f3fff"
OPENING_COLOUR = "#ff2020"


def savefig(fig: plt.Figure, name: str, dpi: int = 110, folder: Path | None = None) -> Path:
    """Write ``<name>.png`` into :func:`grasplib.paths.figures` (``figures/`` unless ``$GRASPLIB_FIGURES`` says
    otherwise) or into ``folder``, without volatile metadata (no software version or date), so a re-run writes the
    same bytes. Returns the path written."""
    folder = paths.figures() if folder is None else Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / f"{name}.png"
    fig.savefig(out, dpi=dpi, metadata={"Software": None}, bbox_inches="tight", pad_inches=0.05)
    return out


def draw_rectangles(ax: plt.Axes, corners: np.ndarray, plate=PLATE_COLOUR, opening=OPENING_COLOUR,
                    lw: float = 1.6, alpha: float = 1.0, ls: str = "-") -> plt.Axes:
    """Draw grasping rectangles ``(N, 4, 2)`` in Jiang's colours: plate edges ``v1→v2``, ``v3→v0`` in blue,
    opening edges ``v0→v1``, ``v2→v3`` in red."""
    for c in rect._as_corners(corners):
        for a, b, colour in ((0, 1, opening), (1, 2, plate), (2, 3, opening), (3, 0, plate)):
            ax.plot([c[a, 0], c[b, 0]], [c[a, 1], c[b, 1]], color=colour, lw=lw, alpha=alpha, ls=ls,
                    solid_capstyle="round")
    return ax


def show_image(ax: plt.Axes, image: np.ndarray, title: str | None = None, **kw) -> plt.Axes:
    """An image without axes ticks."""
    ax.imshow(image, **kw)
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=9)
    return ax
