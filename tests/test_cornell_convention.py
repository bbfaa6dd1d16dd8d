"""The corner convention of :mod:`grasplib.rectangles` checked on the real Cornell depth maps.

If ``v0→v1`` is the closing direction (the opening, across the object), the middle third of that edge lies
over the object and is nearer the camera than its outer thirds, which reach the table on either side. Along
``v1→v2`` (a plate edge, along the object) there is no such contrast. Measured on the 227 positive rectangles
of the 49 shared images with depth: 0.806 of the ``v0→v1`` edges and 0.467 of the ``v1→v2`` edges have a
nearer middle third.
"""

from __future__ import annotations

import numpy as np
import pytest

from grasplib import paths
from grasplib.datasets import cornell


def middle_is_nearer(depth: np.ndarray, a: np.ndarray, b: np.ndarray, samples: int = 61) -> bool:
    """Median depth of the middle third of segment ``a→b`` (pixels ``(x, y)``) < median of its outer
    thirds."""
    t = np.linspace(0.0, 1.0, samples)
    pts = a[None] + t[:, None] * (b - a)[None]
    cols = np.clip(np.round(pts[:, 0]).astype(int), 0, depth.shape[1] - 1)
    rows = np.clip(np.round(pts[:, 1]).astype(int), 0, depth.shape[0] - 1)
    d = depth[rows, cols]
    middle = (t >= 1 / 3) & (t <= 2 / 3)
    return bool(np.nanmedian(d[middle]) < np.nanmedian(d[~middle]))


@pytest.fixture(scope="module")
def fractions() -> dict[str, float]:
    opening, plate = [], []
    for frame in cornell.iter_frames(paths.cornell_root()):
        if frame.depth is None:
            continue
        for c in frame.positives:
            opening.append(middle_is_nearer(frame.depth, c[0], c[1]))
            plate.append(middle_is_nearer(frame.depth, c[1], c[2]))
    return {"rectangles": len(opening), "opening": float(np.mean(opening)), "plate": float(np.mean(plate))}


def test_opening_edge_crosses_the_object(fractions):
    print(
        f"positive rectangles on images with depth: {fractions['rectangles']}; middle third of v0→v1 nearer: "
        f"{fractions['opening']:.3f}; of v1→v2: {fractions['plate']:.3f}"
    )
    assert fractions["rectangles"] == 227
    assert fractions["opening"] >= 0.7  # a clear majority
    assert fractions["plate"] <= 0.6  # and the other edge shows no such effect
    assert fractions["opening"] - fractions["plate"] >= 0.2
