"""Finger clearance on the depth map: can the open gripper reach a grasp without hitting what the camera sees?

A grasping rectangle says where the jaws close, not where the rest of the hand goes. On the way down, the open
fingers sweep the columns beside the rectangle and the hand sweeps a wide box behind them; a mug's far wall, a
plate's floor or the top of a tall neighbour in those columns stops the robot before it closes (in the robot
trials this was the commonest failure of every detector, the physics-labelled oracle included).

This module checks a planned grasp against the scene's points, as a real system would check it against its point
cloud, before any motion:

* :class:`GripperProfile` is the gripper's *leading surface* seen from in front at one opening: on a grid of
  columns ``(x, y)`` of the TCP frame (``+z`` the approach, ``+y`` the closing direction), the farthest point
  along the approach the gripper occupies in that column (``-inf`` where the gripper has no part). It comes from
  the robot's collision geometry (:func:`grasplib.sim.robot.gripper_profile` casts rays at the Panda's).
* :func:`advance` is how far the gripper can move along its approach, from the planned TCP pose, before its
  leading surface meets a scene point: negative when it has to stop short.
* :func:`plan` chooses, among the openings it is given, the one that lets the TCP go deepest (at most to the
  planned pose), and says no when the fingertips would then not pass the top of the object between the pads by
  ``engagement`` (or by half the object's seen height there, for objects flatter than twice that): a grasp the
  robot can reach only by stopping above the object holds nothing. Where the sensor returned no depth between
  the pads (a dark object), the object's top is unknown and only the fingers' paths are checked.

Everything is in metres, points already in the planned TCP frame (``R.T @ (p - t)``), so the check does not care
where the camera is or which sensor made the points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

#: the share of the space between the pads whose surface the sensor did not see above which an empty-looking
#: space there is taken for an object the depth sensor cannot see (see :func:`plan`); a bare table loses about
#: 0.2 % of its pixels to random dropout, a dark object between the pads covers a quarter of it or more
UNSEEN_SHARE = 0.2


@dataclass(frozen=True)
class GripperProfile:
    """The leading surface of the gripper at ``opening`` (m): ``lead[i, j]`` is the largest approach coordinate
    ``z`` the gripper occupies in the column ``x ∈ [x0 + i·cell, x0 + (i+1)·cell)``,
    ``y ∈ [y0 + j·cell, y0 + (j+1)·cell)`` of the TCP frame (``-inf``: no part of the gripper there).
    ``pad_half_width`` (m) is half the pads' extent along ``x``; the space between the pads is
    ``|x| ≤ pad_half_width, |y| < opening / 2``."""

    opening: float
    cell: float
    x0: float
    y0: float
    lead: np.ndarray
    pad_half_width: float

    def __post_init__(self):
        if self.lead.ndim != 2 or self.cell <= 0:
            raise ValueError(f"a gripper profile needs a 2-D lead grid and a positive cell, got "
                             f"{self.lead.shape} and {self.cell}")

    @property
    def tip(self) -> float:
        """The approach coordinate of the fingertips (the gripper's farthest point)."""
        return float(np.max(self.lead))

    def inflated(self, margin: float) -> GripperProfile:
        """The same gripper grown sideways by ``margin`` m (each column takes the farthest lead within
        ``margin`` in ``x`` and ``y``): the contact engine's collision margin and the pads' rounded edges touch
        a surface that the bare columns just miss."""
        r = int(np.ceil(margin / self.cell - 1e-9))
        if r <= 0:
            return self
        lead = ndimage.maximum_filter(self.lead, size=2 * r + 1, mode="constant", cval=-np.inf)
        return GripperProfile(self.opening, self.cell, self.x0, self.y0, lead, self.pad_half_width)

    def between(self, points: np.ndarray) -> np.ndarray:
        """The mask of points ``(N, 3)`` (TCP frame) in the space between the pads."""
        return (np.abs(points[:, 0]) <= self.pad_half_width) & (np.abs(points[:, 1]) < self.opening / 2)

    def columns(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For points ``(N, 3)`` of the TCP frame: the mask of those inside the grid and their cell indices."""
        i = np.floor((points[:, 0] - self.x0) / self.cell).astype(np.int64)
        j = np.floor((points[:, 1] - self.y0) / self.cell).astype(np.int64)
        inside = (i >= 0) & (i < self.lead.shape[0]) & (j >= 0) & (j < self.lead.shape[1])
        return inside, i[inside], j[inside]


def advance(points: np.ndarray, profile: GripperProfile) -> float:
    """How far (m) the gripper can move along ``+z`` from the planned pose before touching one of ``points``
    ``(N, 3)`` (TCP frame): ``min(z_point − lead)`` over the points in occupied columns; ``inf`` when none is."""
    inside, i, j = profile.columns(points)
    lead = profile.lead[i, j]
    occupied = np.isfinite(lead)
    if not occupied.any():
        return float("inf")
    return float(np.min(points[inside][occupied, 2] - lead[occupied]))


@dataclass(frozen=True)
class Plan:
    """A clear grasp: open to ``opening`` (m) and stop ``shift`` (m, ≤ 0) along the approach from the planned
    TCP pose; ``engagement`` (m) how far the fingertips then pass the top of the object between the pads."""

    opening: float
    shift: float
    engagement: float


def plan(points: np.ndarray, profiles: list[GripperProfile], margin: float = 0.002,
         engagement: float = 0.01, tolerance: float = 0.002, table: np.ndarray | None = None,
         unseen: np.ndarray | None = None) -> tuple[Plan | None, str]:
    """The opening, among ``profiles``, that lets the TCP go deepest without touching ``points`` (TCP frame),
    stopping ``margin`` short of the first contact and never past the planned pose; of the openings that go
    within ``tolerance`` of the deepest (sensor noise on a wider patch of table must not narrow the grasp), the
    widest, which leaves the most room for errors of perception and calibration. Returns ``(plan, "")``, or
    ``(None, reason)`` when no opening leaves the fingertips ``min(engagement, h / 2)`` past the top of what lies
    between the pads, ``h`` the depth range of the points there (from a flat object's top to its lowest seen
    point).

    ``table`` (N,) marks points of the known support surface (not obstacles: the caller keeps the fingers off
    it). ``unseen`` (N,) is, for each point whose depth the sensor did not return (placed at a guess), the area
    (m²) of surface it stands for, 0 for the points it saw: when no obstacle lies between the pads but unseen
    points cover at least :data:`UNSEEN_SHARE` of the space there, the object there is one the depth sensor
    cannot see (a dark surface), so its top is unknown and the grasp goes ahead on the fingers' paths alone
    (``engagement`` NaN) instead of being refused as empty. The seen table itself is not needed.
    """
    if not profiles:
        raise ValueError("plan() needs at least one gripper profile")
    points = np.asarray(points, float).reshape(-1, 3)
    n = len(points)
    table = np.zeros(n, bool) if table is None else np.asarray(table, bool)
    unseen = np.zeros(n) if unseen is None else np.asarray(unseen, float)
    if table.shape != (n,) or unseen.shape != (n,):
        raise ValueError(f"table and unseen must have one entry per point ({n},), got {table.shape} and "
                         f"{unseen.shape}")
    finite = np.all(np.isfinite(points), axis=1)
    points, table, unseen = points[finite], table[finite], unseen[finite]
    obstacles = points[~table]
    feasible: list[Plan] = []
    reasons = []
    for prof in sorted(profiles, key=lambda q: -q.opening):
        shift = min(0.0, advance(obstacles, prof) - margin)
        between = prof.between(obstacles)
        if not between.any():
            space = 2 * prof.pad_half_width * prof.opening  # the area between the pads
            if unseen[prof.between(points)].sum() >= UNSEEN_SHARE * space:
                feasible.append(Plan(prof.opening, shift, float("nan")))
            else:
                reasons.append(f"{prof.opening * 1000:.0f} mm: nothing between the pads")
            continue
        top, low = float(np.min(obstacles[between, 2])), float(np.max(obstacles[between, 2]))
        reach = prof.tip + shift - top
        if reach < min(engagement, (low - top) / 2):
            reasons.append(f"{prof.opening * 1000:.0f} mm: fingertips stop {reach * 1000:.1f} mm past the top")
            continue
        feasible.append(Plan(prof.opening, shift, reach))
    if not feasible:
        return None, "no opening clears the depth map (" + "; ".join(reasons) + ")"
    deepest = max(q.shift for q in feasible)
    return next(q for q in feasible if q.shift >= deepest - tolerance), ""  # the widest of the deepest
