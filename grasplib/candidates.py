"""Candidate grasping rectangles sampled on a depth map: the dataset labeller's candidates and the random-candidate
baseline's, with no simulator behind them.

Candidates (:func:`sample_candidates`) cover every visible object: *antipodal* pairs — two points where a line
through the object meets a depth edge (or the object's silhouette) with edge normals within ``antipodal_deg`` of
the line, the rectangle spanning them plus a margin — and *random* rectangles centred on the object's mask with a
random angle and width — and, optionally, *near misses* centred on the table just outside the object.
Rectangles follow :mod:`grasplib.rectangles` (centre form ``(x, y, theta, w, h)``, pixels / radians).

The parallel-jaw hand the candidates are sized for is stated here, once: :data:`MAX_OPENING` and :data:`JAW`
(the simulated catalogue's objects are scaled to fit the opening, the labeller's box gripper has these plates).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from . import camera as cam
from . import rectangles as rect

MAX_OPENING = 0.08  # m, the parallel gripper's largest opening
JAW = 0.025  # m, the extent of the gripper's plates


@dataclass(frozen=True)
class CandidateConfig:
    """The candidate sampler (pixels unless stated). ``margin`` m added on each side of an antipodal pair;
    ``random_width`` range (m) of random rectangles' openings; ``near_per_object`` near-miss rectangles centred
    ``near_offset`` (m) outside the silhouette; ``min_pixels`` smallest visible object labelled."""

    antipodal_per_object: int = 12
    random_per_object: int = 8
    antipodal_deg: float = 30.0
    margin: float = 0.012
    random_width: tuple[float, float] = (0.02, 0.10)
    near_per_object: int = 0
    near_offset: tuple[float, float] = (0.015, 0.04)
    edge_jump: float = 0.006
    min_pixels: int = 150
    max_attempts: int = 200


def depth_edges(ideal_depth: np.ndarray, jump: float) -> np.ndarray:
    """Pixels ``H×W`` bool where the depth jumps by more than ``jump`` metres to a 4-neighbour."""
    z = np.nan_to_num(ideal_depth, nan=10.0)
    e = np.zeros(z.shape, bool)
    dy = np.abs(np.diff(z, axis=0)) > jump
    dx = np.abs(np.diff(z, axis=1)) > jump
    e[1:] |= dy
    e[:-1] |= dy
    e[:, 1:] |= dx
    e[:, :-1] |= dx
    return e


def sample_candidates(ideal_depth: np.ndarray, object_ids: np.ndarray, K: cam.Intrinsics, rng: np.random.Generator,
                      config: CandidateConfig = CandidateConfig(), max_opening: float = MAX_OPENING,
                      jaw: float = JAW) -> list[dict]:
    """Candidate rectangles covering every visible object (see the module docstring), plus optional near misses.

    ``ideal_depth`` ``H×W`` float metres along the optical axis (NaN: none); ``object_ids`` ``H×W`` int, 1-based
    object index per pixel (0: none); ``max_opening`` / ``jaw`` m the hand's largest opening and plate extent.
    Returns dicts ``{"rect": [x, y, theta, w, h] (centre form, pixels / radians, rounded to 1e-3), "object": i
    (1-based index in the scene), "source": "antipodal" | "random" | "near"}``, objects in index order.
    """
    edges = depth_edges(ideal_depth, config.edge_jump)
    gy, gx = np.gradient(np.nan_to_num(ideal_depth, nan=10.0).astype(np.float64))
    out = []
    H, W = object_ids.shape
    cos_tol = np.cos(np.radians(config.antipodal_deg))
    for obj in range(1, int(object_ids.max(initial=0)) + 1):
        mask = object_ids == obj
        if mask.sum() < config.min_pixels:
            continue
        rows, cols = np.nonzero(mask)
        z_obj = float(np.nanmedian(ideal_depth[mask]))
        px = K.fx / z_obj  # pixels per metre at the object
        # erode so that random centres are on the object, not on its rim
        inner = cv2.erode(mask.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        irows, icols = np.nonzero(inner) if inner.any() else (rows, cols)
        found, attempts = 0, 0
        while found < config.antipodal_per_object and attempts < config.max_attempts:
            attempts += 1
            k = int(rng.integers(len(irows)))
            c0 = np.array([icols[k], irows[k]], float)
            theta = float(rng.uniform(-np.pi / 2, np.pi / 2))
            u = np.array([np.cos(theta), np.sin(theta)])
            ends = []
            for sgn in (-1.0, 1.0):
                hit = None
                for t in range(1, 400):
                    q = c0 + sgn * u * t
                    xi, yi = int(round(q[0])), int(round(q[1]))
                    if not (0 <= xi < W and 0 <= yi < H):
                        break
                    if edges[yi, xi] or not mask[yi, xi]:
                        hit = (q, xi, yi)
                        break
                if hit is None:
                    break
                ends.append(hit)
            if len(ends) < 2:
                continue
            ok = True
            for _q, xi, yi in ends:
                g = np.array([gx[yi, xi], gy[yi, xi]])
                ng = np.linalg.norm(g)
                if ng == 0 or abs(g @ u) / ng < cos_tol:
                    ok = False
            if not ok:
                continue
            (qa, *_), (qb, *_) = ends
            centre = (qa + qb) / 2
            w = float(np.linalg.norm(qb - qa)) + 2 * config.margin * px
            if w > (max_opening + 2 * config.margin) * px:
                continue
            out.append(_cand(centre, theta, w, jaw * px, obj, "antipodal"))
            found += 1
        for _ in range(config.random_per_object):
            k = int(rng.integers(len(irows)))
            theta = float(rng.uniform(-np.pi / 2, np.pi / 2))
            w = float(rng.uniform(*config.random_width)) * px
            out.append(_cand(np.array([icols[k], irows[k]], float), theta, w, jaw * px, obj, "random"))
        if config.near_per_object:
            # near misses: centred on the table just outside the silhouette (the kind of rectangle a detector
            # gets wrong by a few centimetres), pushed out from the mask's centroid through a boundary pixel
            boundary = mask & ~cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
            brows, bcols = np.nonzero(boundary)
            centroid = np.array([cols.mean(), rows.mean()])
            for _ in range(config.near_per_object):
                k = int(rng.integers(len(brows)))
                b = np.array([bcols[k], brows[k]], float)
                d = b - centroid
                d = d / (np.linalg.norm(d) or 1.0)
                centre = b + d * float(rng.uniform(*config.near_offset)) * px
                theta = float(rng.uniform(-np.pi / 2, np.pi / 2))
                w = float(rng.uniform(*config.random_width)) * px
                out.append(_cand(centre, theta, w, jaw * px, obj, "near"))
    return out


def _cand(centre, theta, w, h, obj, source) -> dict:
    r = [round(float(centre[0]), 3), round(float(centre[1]), 3), round(float(rect.wrap_angle(theta)), 4),
         round(float(w), 3), round(float(h), 3)]
    return {"rect": r, "object": int(obj), "source": source}
