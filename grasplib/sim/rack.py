"""Saxena 2008 Table 3's dishwasher as a dish rack on the table, built from primitives, with dishes in it.

The paper's STAIR 1 unloaded plates, bowls and mugs from a cluttered dishwasher rack ("3 or more objects placed
randomly"). Here the rack is one static body of boxes (:class:`RackConfig`): a floor, and rows of upright tines
across it that make slots. Plates and bowls stand on edge in the slots, their faces across the rack's length,
the tines on either side holding them up; mugs stand upside down on the floor's open end, as a dishwasher's mugs
do. The dishes are the catalogue's novel plate, bowl and mugs (:data:`DISHES`, objects no detector trained on), so
a rack is what a robot sees at a dishwasher: dishes on edge or upside down among tines, close together, which a
top-down grasp of the table does not meet.

:func:`rack_layout` draws a rack's load from a seed — which dishes (two plates, a bowl and a mug, four objects),
which slots they take, and small offsets and tilts; :func:`spawn_rack` creates the rack in a world and
:func:`place_dishes` the dishes, which it lets settle. A dish that falls over or out of its slot (a layout physics
will not hold) is refused with ``RuntimeError``; :func:`grasplib.sim.trial_sets.rack_specs` draws again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import objects as objs
from ._pybullet import p

# the dishes by kind: the catalogue's novel (test) plate, bowl and mugs
DISHES = {"plate": ("obj031",), "bowl": ("obj027",), "mug": ("obj020", "obj022")}
LOAD = ("plate", "plate", "bowl", "mug")  # a rack's load: four objects, as "3 or more"


@dataclass(frozen=True)
class RackConfig:
    """The rack, in metres, world frame (table top ``z = 0``): its floor centred at ``centre`` (near the robot's
    side of the table, within the Panda's reach from above and from the side), ``length`` along ``x`` by
    ``width`` along ``y``, ``floor`` thick; ``slots`` slots along ``x`` from the floor's far end, each
    ``slot_width`` between two rows of tines, the rows ``tine`` square and ``tine_height`` tall, two tines a row
    at ``y = ±tine_y``; the floor's near end beyond the slots is open, for mugs. ``jitter`` m and ``tilt`` rad:
    the largest random offset of a dish in its place and turn of it about the vertical."""

    centre: tuple[float, float] = (-0.08, 0.0)
    length: float = 0.30
    width: float = 0.22
    floor: float = 0.008
    slots: int = 5
    slot_width: float = 0.034
    tine: float = 0.006
    tine_height: float = 0.07
    tine_y: float = 0.055
    jitter: float = 0.004
    tilt: float = np.radians(6.0)
    rgba: tuple[float, float, float, float] = (0.55, 0.58, 0.62, 1.0)

    def slot_x(self, k: int) -> float:
        """The centre ``x`` of slot ``k`` (0 at the far end)."""
        x0 = self.centre[0] + self.length / 2 - self.tine
        return x0 - (k + 0.5) * (self.slot_width + self.tine)

    @property
    def open_x(self) -> tuple[float, float]:
        """The open end's span in ``x``, past the last row of tines."""
        end = self.slot_x(self.slots - 1) - (self.slot_width + self.tine) / 2
        return self.centre[0] - self.length / 2, end


DEFAULT = RackConfig()


@dataclass(frozen=True)
class Placement:
    """One dish of a rack: catalogue ``object_id``, ``kind``, world ``position`` ``(3,)`` and ``orientation``
    quaternion ``(x, y, z, w)`` before settling."""

    object_id: str
    kind: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


def rack_layout(seed: int, config: RackConfig = DEFAULT) -> list[Placement]:
    """A rack's load drawn from ``seed`` (module docstring): the dishes of :data:`LOAD`, the mug one of the
    catalogue's novel mugs, the plates and the bowl in distinct slots, every dish offset by up to ``jitter`` and
    turned by up to ``tilt`` about the vertical."""
    rng = np.random.default_rng(seed)
    catalogue = objs.by_id(objs.load_catalogue())
    slots = rng.permutation(config.slots)
    out, k = [], 0
    for kind in LOAD:
        oid = DISHES[kind][int(rng.integers(len(DISHES[kind])))]
        size = catalogue[oid].size
        dx, dy = rng.uniform(-config.jitter, config.jitter, 2)
        yaw = float(rng.uniform(-config.tilt, config.tilt))
        if kind == "mug":
            lo, hi = config.open_x
            pos = ((lo + hi) / 2 + dx, dy, config.floor + size[2] / 2 + 0.002)
            quat = p.getQuaternionFromEuler([np.pi, 0.0, yaw])  # upside down
        else:
            # on edge: the dish's axis (its local z) along the rack's x, its rim on the floor
            pos = (config.slot_x(int(slots[k])) + dx, dy, config.floor + max(size[0], size[1]) / 2 + 0.002)
            quat = p.getQuaternionFromEuler([0.0, np.pi / 2, yaw])
            k += 1
        out.append(Placement(oid, kind, tuple(float(v) for v in pos), tuple(float(v) for v in quat)))
    return out


def spawn_rack(client, config: RackConfig = DEFAULT) -> int:
    """The rack as one static body of boxes (the floor and its tines); returns its body id."""
    cx, cy = config.centre
    boxes = [((config.length / 2, config.width / 2, config.floor / 2), (cx, cy, config.floor / 2))]
    h = config.tine_height
    for k in range(config.slots + 1):
        x = config.slot_x(0) + (config.slot_width + config.tine) / 2 - k * (config.slot_width + config.tine)
        for y in (-config.tine_y, config.tine_y):
            boxes.append(((config.tine / 2, config.tine / 2, h / 2), (x, cy + y, config.floor + h / 2)))
    half = [list(b[0]) for b in boxes]
    pos = [list(b[1]) for b in boxes]
    col = client.createCollisionShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=half,
                                           collisionFramePositions=pos)
    vis = client.createVisualShapeArray([p.GEOM_BOX] * len(boxes), halfExtents=half, visualFramePositions=pos,
                                        rgbaColors=[list(config.rgba)] * len(boxes))
    body = client.createMultiBody(0.0, col, vis, basePosition=[0.0, 0.0, 0.0])
    client.changeDynamics(body, -1, lateralFriction=0.8)
    return body


def place_dishes(world, layout: list[Placement], config: RackConfig = DEFAULT) -> list[int]:
    """Create ``layout``'s dishes in ``world`` (the rack already in it, :func:`spawn_rack`) and let them settle;
    returns their body ids in ``layout`` order. ``RuntimeError`` when a dish fell over or out of the rack."""
    catalogue = objs.by_id(objs.load_catalogue())
    bodies = [objs.spawn(world.client, catalogue[d.object_id], d.position, d.orientation) for d in layout]
    world.settle(bodies)
    for d, body in zip(layout, bodies, strict=True):
        pos, quat = world.client.getBasePositionAndOrientation(body)
        axis = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)[:, 2]
        upright = abs(axis[2]) > 0.9 if d.kind == "mug" else abs(axis[2]) < 0.35
        inside = (abs(pos[0] - config.centre[0]) < config.length / 2
                  and abs(pos[1] - config.centre[1]) < config.width / 2)
        if not (upright and inside):
            raise RuntimeError(f"rack: the {d.kind} {d.object_id} did not stay in its place (at "
                               f"{np.round(pos, 3)}, axis {np.round(axis, 2)})")
    return bodies
