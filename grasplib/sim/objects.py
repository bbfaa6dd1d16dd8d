"""The object catalogue: ≥120 graspable objects in named categories, procedural and from ``pybullet_data``.

Procedural objects are compounds of PyBullet primitives (box, cylinder, sphere, capsule), one convex collision
shape per part, so hollow things (mug, bowl, tape roll, container lip) stay hollow without a mesh decomposition;
their dimensions are drawn per object from category ranges that echo the papers' object lists (Jiang 2011
§VII-A, Zhang 2019 Fig. 1, Le 2010 Fig. 5, Saxena 2008 Fig. 6). ``pybullet_data`` objects (the duck, teddy, lego,
jenga block, mug, the toys and a sample of ``random_urdfs``) are scaled so that they fit a parallel gripper of
``MAX_OPENING`` across their narrowest horizontal side.

The catalogue is generated deterministically by :func:`build_catalogue` and committed as
``data/sim/catalogue.json`` with its object-wise split (whole test-only categories plus a share of every other
category: the "novel objects"); :func:`load_catalogue` reads it. Units: metres, kilograms.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pybullet_data

from .. import paths
from ..candidates import MAX_OPENING
from ..files import atomic_write
from ._pybullet import p

CATALOGUE_PATH = paths.DATA / "sim" / "catalogue.json"
CATALOGUE_SEED = 20110509  # ICRA 2011, Jiang et al.
# Categories whose every object is test-only ("novel objects", Jiang §VII-A); other categories hold out a share.
TEST_CATEGORIES = ("dumbbell", "martini_glass", "spoon")
TEST_SHARE = 0.2

_SHAPES = {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER, "sphere": p.GEOM_SPHERE, "capsule": p.GEOM_CAPSULE}


@dataclass(frozen=True)
class Part:
    """One convex primitive of a procedural object, in the object's frame.

    ``shape`` one of box / cylinder / sphere / capsule; ``size`` box half extents ``(x, y, z)``, or
    ``(radius, length)`` for a cylinder or capsule (axis along local ``z``), or ``(radius,)`` for a sphere, metres;
    ``pos`` ``(3,)`` metres and ``rpy`` ``(3,)`` radians place the part; ``rgba`` its colour.
    """

    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.5, 0.5, 0.5, 1.0)


@dataclass(frozen=True)
class ObjectSpec:
    """A catalogue entry. ``parts`` for procedural objects; ``urdf`` (relative to ``pybullet_data``) and
    ``scale`` for loaded ones. ``mass`` kg, ``friction`` lateral friction coefficient, ``rgba`` the colour applied
    to a loaded object (``None`` keeps its own texture), ``size`` its axis-aligned extent ``(3,)`` m in its own
    frame, ``split`` ``"train"`` or ``"test"``."""

    id: str
    name: str
    category: str
    source: str
    mass: float
    friction: float
    size: tuple[float, float, float]
    split: str = "train"
    parts: tuple[Part, ...] = ()
    urdf: str = ""
    scale: float = 1.0
    rgba: tuple[float, float, float, float] | None = None

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ObjectSpec:
        d = dict(d)
        d["parts"] = tuple(Part(**{k: tuple(v) if isinstance(v, list) else v for k, v in q.items()})
                           for q in d["parts"])
        d["size"] = tuple(d["size"])
        d["rgba"] = tuple(d["rgba"]) if d["rgba"] is not None else None
        return cls(**d)


# ----------------------------------------------------------------------------------------------- procedural shapes
def _r(x) -> float:
    return float(round(float(x), 4))


def _colour(rng: np.random.Generator, dark: float = 0.12) -> tuple[float, float, float, float]:
    """A random saturated or neutral colour; with probability ``dark`` a near-black one (a dark surface the
    sensor model cannot see, like Cornell's black objects)."""
    if rng.random() < dark:
        v = rng.uniform(0.03, 0.1)
        return (_r(v), _r(v), _r(v * 1.1), 1.0)
    h, s, v = rng.random(), rng.uniform(0.25, 0.95), rng.uniform(0.35, 0.95)
    i = int(h * 6) % 6
    f = h * 6 - int(h * 6)
    q, t, m = v * (1 - s * f), v * (1 - s * (1 - f)), v * (1 - s)
    rgb = [(v, t, m), (q, v, m), (m, v, t), (m, q, v), (t, m, v), (v, m, q)][i]
    return (_r(rgb[0]), _r(rgb[1]), _r(rgb[2]), 1.0)


def _ring(radius: float, wall: float, height: float, z: float, rgba, n: int = 12) -> list[Part]:
    """A hollow cylindrical wall of ``n`` boxes (outer radius ``radius``, thickness ``wall``, height ``height``)
    centred at height ``z``."""
    mid = radius - wall / 2
    half_len = mid * np.tan(np.pi / n) + wall / 2
    return [Part("box", (_r(wall / 2), _r(half_len), _r(height / 2)),
                 (_r(mid * np.cos(a)), _r(mid * np.sin(a)), _r(z)), (0.0, 0.0, _r(a)), rgba)
            for a in np.arange(n) * 2 * np.pi / n]


def _box(rng, c):
    return [Part("box", (_r(rng.uniform(0.015, 0.035)), _r(rng.uniform(0.02, 0.075)),
                         _r(rng.uniform(0.01, 0.04))), rgba=c)]


def _tube(rng, c):
    return [Part("cylinder", (_r(rng.uniform(0.012, 0.032)), _r(rng.uniform(0.06, 0.18))), rgba=c)]


def _mug(rng, c):
    r, h = rng.uniform(0.03, 0.038), rng.uniform(0.07, 0.1)
    parts = [Part("cylinder", (_r(r - 0.002), 0.008), (0, 0, _r(-h / 2 + 0.004)), rgba=c)]
    parts += _ring(r, 0.005, h, 0.0, c)
    hx = r + 0.012
    parts += [Part("box", (0.004, 0.006, _r(h * 0.3)), (_r(hx + 0.008), 0.0, 0.0), rgba=c),
              Part("box", (0.008, 0.006, 0.004), (_r(hx), 0.0, _r(h * 0.3)), rgba=c),
              Part("box", (0.008, 0.006, 0.004), (_r(hx), 0.0, _r(-h * 0.3)), rgba=c)]
    return parts


def _bowl(rng, c):
    r, h = rng.uniform(0.05, 0.07), rng.uniform(0.035, 0.06)
    return [Part("cylinder", (_r(r * 0.7), 0.008), (0, 0, _r(-h / 2 + 0.004)), rgba=c)] + _ring(r, 0.006, h, 0, c, 14)


def _plate(rng, c):
    r = rng.uniform(0.08, 0.1)
    return [Part("cylinder", (_r(r), 0.008), rgba=c)] + _ring(r, 0.006, 0.022, 0.007, c, 16)


def _marker(rng, c):
    r, length = rng.uniform(0.007, 0.011), rng.uniform(0.11, 0.14)
    cap = _colour(rng, 0.3)
    return [Part("cylinder", (_r(r), _r(length * 0.75)), (0, 0, _r(-length * 0.125)), rgba=c),
            Part("cylinder", (_r(r * 1.15), _r(length * 0.25)), (0, 0, _r(length * 0.375)), rgba=cap)]


def _screwdriver(rng, c):
    rh, lh, ls = rng.uniform(0.012, 0.018), rng.uniform(0.08, 0.1), rng.uniform(0.07, 0.1)
    return [Part("cylinder", (_r(rh), _r(lh)), (0, 0, _r(lh / 2)), rgba=c),
            Part("cylinder", (0.003, _r(ls)), (0, 0, _r(-ls / 2)), rgba=(0.7, 0.7, 0.72, 1.0))]


def _dumbbell(rng, c):
    re, le, lb = rng.uniform(0.025, 0.035), rng.uniform(0.025, 0.04), rng.uniform(0.07, 0.1)
    rb = rng.uniform(0.01, 0.014)
    return [Part("cylinder", (_r(rb), _r(lb)), rgba=(0.6, 0.6, 0.62, 1.0)),
            Part("cylinder", (_r(re), _r(le)), (0, 0, _r((lb + le) / 2)), rgba=c),
            Part("cylinder", (_r(re), _r(le)), (0, 0, _r(-(lb + le) / 2)), rgba=c)]


def _martini(rng, c):
    rb, ls, rc = rng.uniform(0.03, 0.037), rng.uniform(0.06, 0.08), rng.uniform(0.045, 0.055)
    parts = [Part("cylinder", (_r(rb), 0.005), (0, 0, 0.0025), rgba=c),
             Part("cylinder", (0.004, _r(ls)), (0, 0, _r(ls / 2)), rgba=c)]
    for k in range(3):  # the cone as three stacked discs of growing radius
        parts.append(Part("cylinder", (_r(rc * (k + 1) / 3), 0.015), (0, 0, _r(ls + 0.0075 + 0.015 * k)), rgba=c))
    return parts


def _spoon(rng, c):
    lh, rb = rng.uniform(0.09, 0.12), rng.uniform(0.017, 0.022)
    return [Part("box", (_r(lh / 2), 0.006, 0.0025), rgba=c),
            Part("cylinder", (_r(rb), 0.008), (_r(lh / 2 + rb * 0.8), 0, 0.001), rgba=c)]


def _tape(rng, c):
    r, h = rng.uniform(0.04, 0.05), rng.uniform(0.02, 0.05)
    return _ring(r, rng.uniform(0.008, 0.015), h, 0.0, c, 14)


def _lid(rng, c):
    r = rng.uniform(0.04, 0.06)
    return [Part("cylinder", (_r(r), 0.006), rgba=c),
            Part("cylinder", (_r(rng.uniform(0.009, 0.013)), 0.02), (0, 0, 0.013), rgba=_colour(rng, 0.2))]


def _brush(rng, c):
    lh = rng.uniform(0.12, 0.16)
    bristle = _colour(rng, 0.3)
    return [Part("box", (_r(lh / 2), 0.011, 0.007), rgba=c),
            Part("box", (0.03, 0.016, 0.012), (_r(lh / 2 + 0.03), 0, 0.004), rgba=bristle)]


def _container(rng, c):
    hx, hy, hz = rng.uniform(0.025, 0.034), rng.uniform(0.03, 0.06), rng.uniform(0.02, 0.035)
    lip = 0.005
    return [Part("box", (_r(hx), _r(hy), _r(hz)), rgba=c),
            Part("box", (_r(hx + lip), _r(hy + lip), 0.003), (0, 0, _r(hz - 0.003)), rgba=_colour(rng, 0.1))]


def _pencil_bag(rng, c):
    return [Part("capsule", (_r(rng.uniform(0.02, 0.032)), _r(rng.uniform(0.09, 0.14))), rgba=c)]


PROCEDURAL = {  # category -> (generator, count)
    "box": (_box, 9), "tube": (_tube, 8), "mug": (_mug, 7), "bowl": (_bowl, 6), "plate": (_plate, 5),
    "marker": (_marker, 8), "screwdriver": (_screwdriver, 7), "dumbbell": (_dumbbell, 6),
    "martini_glass": (_martini, 6), "spoon": (_spoon, 6), "tape_roll": (_tape, 6), "lid": (_lid, 6),
    "brush": (_brush, 6), "container": (_container, 7), "pencil_bag": (_pencil_bag, 6),
}
_DENSITY = {"box": 400, "tube": 500, "mug": 900, "bowl": 900, "plate": 900, "marker": 900, "screwdriver": 900,
            "dumbbell": 1500, "martini_glass": 1000, "spoon": 1500, "tape_roll": 700, "lid": 700, "brush": 700,
            "container": 300, "pencil_bag": 250}

# Loaded objects: (name, urdf relative to pybullet_data, category, keep its texture)
LOADED = [("duck", "duck_vhacd.urdf", "toy", True), ("teddy", "teddy_vhacd.urdf", "toy", True),
          ("lego", "lego/lego.urdf", "toy", False), ("jenga", "jenga/jenga.urdf", "toy", True),
          ("mug_pybullet", "objects/mug.urdf", "mug", False)]
N_RANDOM_URDF = 20


def _part_volume(q: Part) -> float:
    if q.shape == "box":
        return 8 * q.size[0] * q.size[1] * q.size[2]
    if q.shape == "cylinder":
        return np.pi * q.size[0] ** 2 * q.size[1]
    if q.shape == "sphere":
        return 4 / 3 * np.pi * q.size[0] ** 3
    return np.pi * q.size[0] ** 2 * q.size[1] + 4 / 3 * np.pi * q.size[0] ** 3


def _scaled_aabb(urdf: str, scale: float) -> np.ndarray:
    from .world import make_client

    client = make_client()
    try:
        body = client.loadURDF(urdf, globalScaling=scale)
        lo, hi = client.getAABB(body)
        return np.array(hi) - np.array(lo)
    finally:
        client.disconnect()


def build_catalogue(seed: int = CATALOGUE_SEED) -> list[ObjectSpec]:
    """Generate the catalogue deterministically: procedural objects, then loaded ones; then the split.

    Objects lying in their rest pose must fit the gripper across their narrowest horizontal extent
    (``< MAX_OPENING``); loaded objects are scaled to a target size drawn per object (sizes in the range of
    household objects, 5–16 cm).
    """
    rng = np.random.default_rng(seed)
    specs: list[dict] = []
    for category, (gen, count) in PROCEDURAL.items():
        for k in range(count):
            colour = _colour(rng)
            parts = tuple(gen(rng, colour))
            lo = np.min([np.array(q.pos) - _extent(q) for q in parts], axis=0)
            hi = np.max([np.array(q.pos) + _extent(q) for q in parts], axis=0)
            vol = sum(_part_volume(q) for q in parts)
            specs.append(dict(name=f"{category}_{k:02d}", category=category, source="procedural",
                              mass=_r(np.clip(vol * _DENSITY[category], 0.03, 0.6)),
                              friction=_r(rng.uniform(0.5, 1.0)), size=tuple(_r(s) for s in hi - lo),
                              parts=parts))
    data = Path(pybullet_data.getDataPath())
    randoms = sorted(rng.choice(1000, size=N_RANDOM_URDF, replace=False).tolist())
    loaded = list(LOADED) + [(f"random_{i:03d}", f"random_urdfs/{i:03d}/{i:03d}.urdf", "random_shape", False)
                             for i in randoms]
    for name, urdf, category, keep_texture in loaded:
        if not (data / urdf).is_file():
            raise FileNotFoundError(f"pybullet_data file {urdf} is missing from {data}")
        raw = _scaled_aabb(urdf, 1.0)
        target = rng.uniform(0.045, 0.08) if category == "random_shape" else rng.uniform(0.07, 0.12)
        scale = float(target / raw.max())
        size = raw * scale
        if np.sort(size)[1] >= MAX_OPENING:  # the second-largest side decides graspability when lying down
            scale *= 0.9 * MAX_OPENING / np.sort(size)[1]
        size = _scaled_aabb(urdf, scale)
        vol = float(np.prod(size)) * 0.5
        specs.append(dict(name=name, category=category, source="pybullet_data", urdf=urdf, scale=_r(scale),
                          mass=_r(np.clip(vol * 500, 0.03, 0.5)), friction=_r(rng.uniform(0.5, 1.0)),
                          size=tuple(_r(s) for s in size), rgba=None if keep_texture else _colour(rng)))
    # object-wise split: whole test categories, plus TEST_SHARE of every other category (at least one each)
    split = {}
    by_cat: dict[str, list[int]] = {}
    for i, s in enumerate(specs):
        by_cat.setdefault(s["category"], []).append(i)
    for cat in sorted(by_cat):
        idx = by_cat[cat]
        if cat in TEST_CATEGORIES:
            split.update({i: "test" for i in idx})
            continue
        n_test = max(1, int(round(TEST_SHARE * len(idx))))
        test = set(rng.choice(idx, size=n_test, replace=False).tolist())
        split.update({i: "test" if i in test else "train" for i in idx})
    return [ObjectSpec(id=f"obj{i:03d}", split=split[i], **s) for i, s in enumerate(specs)]


def _extent(q: Part) -> np.ndarray:
    """Conservative half extent ``(3,)`` of a part in the object frame (rotation about z only for boxes)."""
    if q.shape == "box":
        a = q.rpy[2]
        hx, hy, hz = q.size
        return np.array([abs(hx * np.cos(a)) + abs(hy * np.sin(a)), abs(hx * np.sin(a)) + abs(hy * np.cos(a)), hz])
    if q.shape == "sphere":
        return np.full(3, q.size[0])
    r, length = q.size
    return np.array([r, r, length / 2 + (r if q.shape == "capsule" else 0.0)])


def write_catalogue(specs: list[ObjectSpec], path: Path = CATALOGUE_PATH) -> Path:
    """Write the catalogue as JSON (sorted keys, one object per line) atomically."""
    lines = [json.dumps(s.to_dict(), sort_keys=True) for s in specs]
    return atomic_write(path, "[\n" + ",\n".join(lines) + "\n]\n")


def load_catalogue(path: Path = CATALOGUE_PATH) -> list[ObjectSpec]:
    """The committed catalogue, in id order."""
    if not path.is_file():
        raise FileNotFoundError(f"object catalogue {paths.relative(path)} is missing; "
                                "run grasplib.sim.objects.write_catalogue(build_catalogue())")
    return [ObjectSpec.from_dict(d) for d in json.loads(path.read_text())]


def by_id(specs: list[ObjectSpec]) -> dict[str, ObjectSpec]:
    return {s.id: s for s in specs}


def spawn(client, spec: ObjectSpec, position, orientation=(0.0, 0.0, 0.0, 1.0)) -> int:
    """Create ``spec`` in ``client`` at ``position`` ``(3,)`` m with quaternion ``orientation`` ``(x, y, z, w)``;
    returns the body id. Mass, friction and inertia (a solid box of the object's extent) are set explicitly, so
    loaded URDFs with placeholder inertias behave."""
    if spec.source == "procedural":
        types = [_SHAPES[q.shape] for q in spec.parts]
        half = [list(q.size) if q.shape == "box" else [0.0, 0.0, 0.0] for q in spec.parts]
        radii = [q.size[0] if q.shape != "box" else 0.0 for q in spec.parts]
        lengths = [q.size[1] if q.shape in ("cylinder", "capsule") else 0.0 for q in spec.parts]
        pos = [list(q.pos) for q in spec.parts]
        orn = [list(p.getQuaternionFromEuler(q.rpy)) for q in spec.parts]
        col = client.createCollisionShapeArray(types, radii=radii, halfExtents=half, lengths=lengths,
                                               collisionFramePositions=pos, collisionFrameOrientations=orn)
        vis = client.createVisualShapeArray(types, radii=radii, halfExtents=half, lengths=lengths,
                                            visualFramePositions=pos, visualFrameOrientations=orn)
        body = client.createMultiBody(spec.mass, col, vis, basePosition=list(position),
                                      baseOrientation=list(orientation))
        for i, q in enumerate(spec.parts):
            client.changeVisualShape(body, -1, shapeIndex=i, rgbaColor=list(q.rgba))
    else:
        body = client.loadURDF(spec.urdf, basePosition=list(position), baseOrientation=list(orientation),
                               globalScaling=spec.scale)
        if spec.rgba is not None:
            client.changeVisualShape(body, -1, rgbaColor=list(spec.rgba))
    sx, sy, sz = spec.size
    inertia = [spec.mass / 12 * (sy * sy + sz * sz), spec.mass / 12 * (sx * sx + sz * sz),
               spec.mass / 12 * (sx * sx + sy * sy)]
    client.changeDynamics(body, -1, mass=spec.mass, lateralFriction=spec.friction, localInertiaDiagonal=inertia,
                          spinningFriction=0.002, rollingFriction=0.002, restitution=0.0)
    return body
