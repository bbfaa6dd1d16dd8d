"""The harness's own trial objects: simple rigid primitives (boxes, cylinders), the table-top scenes made of them,
and their *geometric* grasp labels (the antipodal rectangles across each side narrower than the gripper).

:data:`PRIMITIVES` holds 12 categories, all but the last two graspable by the Panda's 8 cm opening. A
:class:`TableSpec` places some of them at random (:func:`place`); :func:`spawn_primitive` creates one in a world;
:func:`primitive_labels` projects its labels into a camera's pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._pybullet import p
from .robot import EyeToHandCamera


@dataclass(frozen=True)
class Primitive:
    """A simple rigid object for the harness's own scenes: ``shape`` ``"box"`` (``size`` full extents
    ``(x, y, z)`` m), ``"cylinder"`` (``size`` ``(diameter, diameter, length)`` m, axis along local ``z``;
    ``lying`` puts the axis horizontal) or ``"sphere"`` (``size`` the diameter three times); ``mass`` kg,
    ``friction`` lateral coefficient, ``rgba`` colour."""

    name: str
    category: str
    shape: str
    size: tuple[float, float, float]
    mass: float = 0.15
    friction: float = 0.8
    rgba: tuple[float, float, float, float] = (0.8, 0.3, 0.2, 1.0)
    lying: bool = False

    @property
    def height(self) -> float:
        """Height (m) of the object resting on the table."""
        return self.size[0] if (self.shape == "cylinder" and self.lying) else self.size[2]


# The harness's own test objects: 12 categories of primitives, all but the last two graspable by a 0.08 m gripper.
PRIMITIVES = (
    Primitive("small box", "box", "box", (0.04, 0.06, 0.05), 0.12, 0.8, (0.85, 0.25, 0.2, 1.0)),
    Primitive("flat box", "flat_box", "box", (0.05, 0.10, 0.025), 0.10, 0.8, (0.2, 0.5, 0.85, 1.0)),
    Primitive("long block", "block", "box", (0.03, 0.14, 0.03), 0.10, 0.8, (0.9, 0.75, 0.2, 1.0)),
    Primitive("cube", "cube", "box", (0.045, 0.045, 0.045), 0.12, 0.8, (0.3, 0.75, 0.35, 1.0)),
    Primitive("tall box", "tall_box", "box", (0.04, 0.05, 0.11), 0.15, 0.8, (0.6, 0.3, 0.7, 1.0)),
    Primitive("can", "can", "cylinder", (0.055, 0.055, 0.09), 0.15, 0.8, (0.75, 0.75, 0.8, 1.0)),
    Primitive("marker", "marker", "cylinder", (0.022, 0.022, 0.13), 0.05, 0.8, (0.15, 0.35, 0.9, 1.0), lying=True),
    Primitive("tube", "tube", "cylinder", (0.035, 0.035, 0.15), 0.08, 0.8, (0.95, 0.55, 0.15, 1.0), lying=True),
    Primitive("lid", "lid", "cylinder", (0.07, 0.07, 0.02), 0.05, 0.9, (0.85, 0.15, 0.15, 1.0)),
    Primitive("stick", "stick", "box", (0.02, 0.16, 0.02), 0.05, 0.8, (0.55, 0.4, 0.25, 1.0)),
    Primitive("wide box", "wide_box", "box", (0.12, 0.14, 0.05), 0.20, 0.8, (0.4, 0.4, 0.45, 1.0)),
    Primitive("plate", "plate", "cylinder", (0.16, 0.16, 0.015), 0.15, 0.8, (0.9, 0.9, 0.85, 1.0)),
)
# A ball, for the object kinds of Le 2010's Table III (not one of the harness's 12 categories): 6 cm, rolling
# friction high enough that it stays where it is dropped
BALL = Primitive("ball", "ball", "sphere", (0.06, 0.06, 0.06), 0.10, 0.9, (0.9, 0.45, 0.1, 1.0))


def primitive(name: str) -> Primitive:
    """The :data:`PRIMITIVES` entry called ``name``."""
    for q in PRIMITIVES:
        if q.name == name:
            return q
    raise KeyError(f"no primitive called {name!r}; known: {', '.join(q.name for q in PRIMITIVES)}")


@dataclass(frozen=True)
class TableSpec:
    """A table-top scene of the harness's :class:`Primitive` objects (a dataset scene is
    :class:`grasplib.sim.scene.SceneSpec`; the trials' other scenes are in :mod:`grasplib.sim.trial_specs`): the
    objects, and the seed that places them (random positions within ``spread`` m of ``centre`` (m, the table
    centre by default), random yaw; kept ``min_gap`` m apart)."""

    objects: tuple[Primitive, ...]
    seed: int = 0
    spread: float = 0.10
    min_gap: float = 0.02
    centre: tuple[float, float] = (0.0, 0.0)


def spawn_primitive(client, q: Primitive, xy, yaw: float) -> int:
    """Create ``q`` resting on the table at ``xy`` (m) with yaw ``yaw`` (rad); returns its body id."""
    if q.shape == "box":
        half = [s / 2 for s in q.size]
        col = client.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        vis = client.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=list(q.rgba))
        orn = client.getQuaternionFromEuler([0.0, 0.0, yaw])
    elif q.shape == "cylinder":
        r, length = q.size[0] / 2, q.size[2]
        col = client.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=length)
        vis = client.createVisualShape(p.GEOM_CYLINDER, radius=r, length=length, rgbaColor=list(q.rgba))
        orn = client.getQuaternionFromEuler([np.pi / 2, 0.0, yaw] if q.lying else [0.0, 0.0, yaw])
    elif q.shape == "sphere":
        col = client.createCollisionShape(p.GEOM_SPHERE, radius=q.size[0] / 2)
        vis = client.createVisualShape(p.GEOM_SPHERE, radius=q.size[0] / 2, rgbaColor=list(q.rgba))
        orn = client.getQuaternionFromEuler([0.0, 0.0, yaw])
    else:
        raise ValueError(f"primitive {q.name!r}: unknown shape {q.shape!r} (box, cylinder or sphere)")
    body = client.createMultiBody(q.mass, col, vis, basePosition=[xy[0], xy[1], q.height / 2 + 1e-4],
                                  baseOrientation=orn)
    client.changeDynamics(body, -1, lateralFriction=q.friction, spinningFriction=0.002,
                          rollingFriction=0.01 if q.shape == "sphere" else 0.0005, restitution=0.0)
    return body


def place(spec: TableSpec, rng: np.random.Generator, max_tries: int = 200) -> list[tuple[float, float, float]]:
    """Random ``(x, y, yaw)`` per object, footprints (bounding circles) at least ``spec.min_gap`` apart.

    Raises ``ValueError`` if ``max_tries`` draws cannot place an object (the scene is too crowded).
    """
    placed: list[tuple[float, float, float]] = []
    radii = [0.5 * float(np.hypot(*sorted(q.size if not q.lying else (q.size[0], q.size[2], 0))[-2:]))
             for q in spec.objects]
    for i, _ in enumerate(spec.objects):
        for _try in range(max_tries):
            x, y = rng.uniform(-spec.spread, spec.spread, 2) + np.asarray(spec.centre)
            yaw = float(rng.uniform(-np.pi, np.pi))
            if all(np.hypot(x - a, y - b) >= radii[i] + radii[j] + spec.min_gap
                   for j, (a, b, _) in enumerate(placed)):
                placed.append((float(x), float(y), yaw))
                break
        else:
            raise ValueError(f"could not place object {i} ({spec.objects[i].name}) in {max_tries} draws "
                             f"within ±{spec.spread} m: scene too crowded")
    return placed


def primitive_labels(client, body: int, q: Primitive, camera: EyeToHandCamera, max_opening: float,
                     margin: float = 0.012, clearance: float = 0.01,
                     jaw: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Geometric grasp labels of a resting primitive: rectangles ``(N, 4, 2)`` (corners, pixels) and grades ``(N,)``.

    For every horizontal direction across which the object is narrower than ``max_opening - clearance`` the
    rectangle spans the object plus ``margin`` on each side (at most ``max_opening``) at its top surface, ``jaw`` m
    along the plates:
    centred (grade 2) and, for elongated objects, a quarter of the length off centre (grade 1). An upright cylinder
    gets six angles. Corners are projected with the camera's true pose; ``v0→v1`` is the closing direction.
    """
    pos, orn = client.getBasePositionAndOrientation(body)
    R = np.array(client.getMatrixFromQuaternion(orn)).reshape(3, 3)
    # a sphere is widest at its equator, where the plates close; the other shapes at their top surface
    top = np.array(pos) + np.array([0.0, 0.0, 0.0 if q.shape == "sphere" else q.height / 2])
    dirs: list[tuple[np.ndarray, float, float]] = []  # (closing direction, width across, length along)
    if q.shape == "box":
        ax, ay = R[:, 0], R[:, 1]
        dirs += [(ax, q.size[0], q.size[1]), (ay, q.size[1], q.size[0])]
    elif q.shape == "sphere" or not q.lying:  # round in plan: six closing directions
        dirs += [(np.array([np.cos(a), np.sin(a), 0.0]), q.size[0], q.size[0]) for a in np.arange(6) * np.pi / 6]
    elif q.lying:  # axis (local z) horizontal: close across it
        axis = R[:, 2]
        across = np.cross([0.0, 0.0, 1.0], axis)
        dirs.append((across / np.linalg.norm(across), q.size[0], q.size[2]))
    corners, grades = [], []
    for c, across, along in dirs:
        if across > max_opening - clearance:
            continue
        c = c - np.array([0.0, 0.0, c[2]])
        c /= np.linalg.norm(c)
        b = np.cross([0.0, 0.0, 1.0], c)
        offsets = [(0.0, 2)] + ([(-along / 4, 1), (along / 4, 1)] if along > 2.5 * jaw else [])
        for off, grade in offsets:
            centre = top + b * off
            hw, hj = min(across / 2 + margin, max_opening / 2), jaw / 2
            pts = np.array([centre - c * hw - b * hj, centre + c * hw - b * hj, centre + c * hw + b * hj,
                            centre - c * hw + b * hj])
            corners.append(camera.project(pts))
            grades.append(grade)
    if not corners:
        return np.zeros((0, 4, 2)), np.zeros(0, int)
    return np.array(corners), np.array(grades, int)

