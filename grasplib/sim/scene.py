"""Table-top scenes: sampled, dropped and settled by physics, then rebuilt exactly from their definition.

A :class:`SceneSpec` is everything needed to reproduce a scene without re-running the drop: the settled object
poses, the camera, the lighting and the table's background (plain, coloured or textured like a carpet, Jiang 2011
§VII-A). :func:`sample_scene` draws one from a seed (single object in a random pose, or clutter of 2–8 objects);
:func:`build` loads it into a world; :func:`render_frame` renders it through the sensor model into a
:class:`grasplib.frame.Frame` with its empty-table background frame and per-pixel object ids.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import cv2
import numpy as np

from .. import paths
from ..camera import Intrinsics
from ..files import atomic_write
from ..frame import Frame
from . import objects as objs
from .render import KINECT_FOCAL, Camera, Lighting, SensorModel, look_at, render
from .world import SettleConfig, World, create_world

TEXTURE_CACHE = paths.DATA / "cache" / "textures"
BACKGROUNDS = ("plain", "coloured", "carpet", "wood", "checker")


@dataclass(frozen=True)
class SceneConfig:
    """How scenes are drawn. Distances in metres, angles in degrees.

    ``spread`` half side of the square (m) where objects are dropped; ``camera_distance`` range of the
    camera's distance to its look-at point; ``camera_tilt`` largest angle between the optical axis and straight
    down; ``target_jitter`` offset (m) of the look-at point from the objects' centroid.
    """

    spread_single: float = 0.05
    spread_clutter: float = 0.11
    drop_gap: float = 0.02
    camera_distance: tuple[float, float] = (0.5, 0.62)
    camera_tilt: float = 15.0
    target_jitter: float = 0.02
    clutter_objects: tuple[int, int] = (2, 8)
    on_table: float = 0.3  # an object whose centre leaves |x|, |y| <= on_table after settling is rejected


@dataclass
class SceneSpec:
    """A settled scene. ``objects``: list of ``{"id", "pos" (3,), "quat" (4,) x y z w}`` in the world frame;
    ``background``: ``{"kind", "seed", "rgb"}``; ``camera``: :meth:`Camera.to_dict`; ``lighting``: the
    :class:`Lighting` fields; ``noise_seed`` seeds the sensor model; ``settle_steps`` steps the drop took."""

    scene_id: str
    kind: str
    seed: int
    objects: list[dict]
    camera: dict
    lighting: dict
    background: dict
    noise_seed: int
    settle_steps: int = 0
    meta: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"scene_id": self.scene_id, "kind": self.kind, "seed": self.seed, "objects": self.objects,
                "camera": self.camera, "lighting": self.lighting, "background": self.background,
                "noise_seed": self.noise_seed, "settle_steps": self.settle_steps, "meta": self.meta}

    @classmethod
    def from_dict(cls, d: dict) -> SceneSpec:
        return cls(**d)

    @property
    def camera_obj(self) -> Camera:
        return Camera.from_dict(self.camera)

    @property
    def lighting_obj(self) -> Lighting:
        d = dict(self.lighting)
        return Lighting(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


def _random_quat(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unit quaternion ``(x, y, z, w)`` (Shoemake's method)."""
    u1, u2, u3 = rng.random(3)
    a, b = np.sqrt(1 - u1), np.sqrt(u1)
    return np.array([a * np.sin(2 * np.pi * u2), a * np.cos(2 * np.pi * u2), b * np.sin(2 * np.pi * u3),
                     b * np.cos(2 * np.pi * u3)])


def _background(rng: np.random.Generator) -> dict:
    kind = BACKGROUNDS[int(rng.integers(len(BACKGROUNDS)))]
    if kind == "plain":
        g = rng.uniform(0.6, 0.95)
        rgb = [g, g * rng.uniform(0.95, 1.0), g * rng.uniform(0.9, 1.0)]
    else:
        rgb = list(objs._colour(rng, dark=0.0)[:3])
    return {"kind": kind, "seed": int(rng.integers(2**31)), "rgb": [round(float(c), 4) for c in rgb]}


def texture_image(background: dict, size: int = 1024) -> np.ndarray:
    """The table texture ``size×size×3`` uint8 of a background definition (deterministic in its seed):
    plain / coloured (uniform with faint grain), carpet (multi-octave coloured noise), wood (warped stripes),
    checker (tiles)."""
    rng = np.random.default_rng(background["seed"])
    base = np.array(background["rgb"], dtype=np.float64) * 255
    kind = background["kind"]
    if kind in ("plain", "coloured"):
        img = base + rng.normal(0, 3.0, (size, size, 1))
    elif kind == "carpet":
        img = np.zeros((size, size, 3))
        for octave in (4, 16, 64, 256):
            layer = rng.normal(0, 1, (octave, octave, 3))
            img += cv2.resize(layer, (size, size), interpolation=cv2.INTER_CUBIC) * (40.0 / np.sqrt(octave / 4))
        img += rng.normal(0, 30.0, (size, size, 3))
        other = np.array(objs._colour(rng, dark=0.0)[:3]) * 255
        mix = (cv2.resize(rng.random((8, 8)), (size, size), interpolation=cv2.INTER_CUBIC) > 0.5)[..., None]
        img += np.where(mix, base, other)
    elif kind == "wood":
        yy, xx = np.mgrid[0:size, 0:size] / size
        warp = cv2.resize(rng.normal(0, 1, (6, 6)), (size, size), interpolation=cv2.INTER_CUBIC)
        stripes = np.sin(2 * np.pi * (yy * rng.uniform(20, 40) + warp * 1.5)) * 0.5 + 0.5
        img = base * (0.65 + 0.35 * stripes[..., None]) + rng.normal(0, 6, (size, size, 1))
    elif kind == "checker":
        n = int(rng.integers(30, 80))
        yy, xx = np.mgrid[0:size, 0:size] * n // size
        other = np.array(objs._colour(rng, dark=0.0)[:3]) * 255
        img = np.where(((yy + xx) % 2 == 0)[..., None], base, other)
    else:
        raise ValueError(f"unknown background kind {kind!r}; known: {', '.join(BACKGROUNDS)}")
    return np.clip(img, 0, 255).astype(np.uint8)


def _texture_file(background: dict):
    key = hashlib.sha1(repr(sorted(background.items())).encode()).hexdigest()[:16]
    path = TEXTURE_CACHE / f"{background['kind']}_{key}.png"
    if not path.is_file():
        ok, png = cv2.imencode(".png", texture_image(background)[..., ::-1])
        if not ok:
            raise RuntimeError(f"could not encode the table texture {paths.relative(path)} as PNG")
        atomic_write(path, png.tobytes())
    return path


def apply_background(world: World, background: dict) -> None:
    """Texture the table with the background definition (the texture is cached under ``data/cache``)."""
    tex = world.client.loadTexture(str(_texture_file(background)))
    world.client.changeVisualShape(world.table, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1])


def _lighting(rng: np.random.Generator) -> dict:
    az, el = rng.uniform(0, 2 * np.pi), rng.uniform(np.radians(35), np.radians(85))
    direction = [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
    warm = rng.uniform(-0.08, 0.08)
    return {"direction": [round(float(v), 6) for v in direction],
            "colour": [round(1.0, 4), round(float(1 - abs(warm) / 2), 4), round(float(1 - warm), 4)],
            "ambient": round(float(rng.uniform(0.35, 0.7)), 4), "diffuse": round(float(rng.uniform(0.3, 0.65)), 4),
            "specular": round(float(rng.uniform(0.0, 0.3)), 4), "shadow": bool(rng.random() < 0.7)}


def sample_scene(scene_id: str, kind: str, seed: int, object_ids: list[str], catalogue: list[objs.ObjectSpec],
                 config: SceneConfig = SceneConfig(), world: World | None = None) -> SceneSpec:
    """Drop ``object_ids`` in random poses on the table, settle them by physics, and draw camera, lighting and
    background from ``seed``. Objects are dropped one at a time from just above the pile (no initial overlap);
    an object that ends off the table raises ``RuntimeError`` (the caller draws again).
    """
    rng = np.random.default_rng(seed)
    specs = objs.by_id(catalogue)
    own = world is None
    world = create_world(client=None if own else world.client)
    try:
        spread = config.spread_single if kind == "single" else config.spread_clutter
        bodies = []
        top = 0.0
        steps = 0
        for oid in object_ids:
            spec = specs[oid]
            radius = float(np.linalg.norm(spec.size)) / 2
            pos = [rng.uniform(-spread, spread), rng.uniform(-spread, spread), top + radius + config.drop_gap]
            quat = _random_quat(rng)
            body = objs.spawn(world.client, spec, pos, quat)
            # meshes need not be centred on their base frame: put the AABB's bottom centre where it was meant to be
            lo, hi = (np.array(v) for v in world.client.getAABB(body))
            shift = np.array([pos[0] - (lo[0] + hi[0]) / 2, pos[1] - (lo[1] + hi[1]) / 2,
                              top + config.drop_gap - lo[2]])
            world.client.resetBasePositionAndOrientation(body, (np.array(pos) + shift).tolist(), quat.tolist())
            bodies.append(body)
            _, n = world.settle(bodies, SettleConfig(max_steps=480))
            steps += n
            top = max(world.client.getAABB(b)[1][2] for b in bodies)
        settled, n = world.settle(bodies)
        steps += n
        placed = []
        for oid, body in zip(object_ids, bodies, strict=True):
            pos, quat = world.client.getBasePositionAndOrientation(body)
            if max(abs(pos[0]), abs(pos[1])) > config.on_table or pos[2] < world.config.table_top - 0.01:
                raise RuntimeError(f"scene {scene_id}: object {oid} left the table (at {np.round(pos, 3)})")
            placed.append({"id": oid, "pos": [float(v) for v in pos], "quat": [float(v) for v in quat]})
        centre = np.mean([q["pos"] for q in placed], axis=0)
        target = np.array([centre[0], centre[1], world.config.table_top]) + np.append(
            rng.uniform(-config.target_jitter, config.target_jitter, 2), 0.0)
        dist = rng.uniform(*config.camera_distance)
        tilt, az = np.radians(rng.uniform(0, config.camera_tilt)), rng.uniform(0, 2 * np.pi)
        eye = target + dist * np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        K = Intrinsics(KINECT_FOCAL, KINECT_FOCAL, 319.5, 239.5, 640, 480)
        camera = Camera(K, look_at(eye, target, roll=rng.uniform(-np.pi, np.pi)))
        return SceneSpec(scene_id=scene_id, kind=kind, seed=int(seed), objects=placed, camera=camera.to_dict(),
                         lighting=_lighting(rng), background=_background(rng),
                         noise_seed=int(rng.integers(2**31)), settle_steps=int(steps),
                         meta={"settled": bool(settled)})
    finally:
        if own:
            world.close()


def build(spec: SceneSpec, catalogue: list[objs.ObjectSpec], world: World | None = None,
          background: bool = True) -> tuple[World, list[int]]:
    """Load the scene's objects at their settled poses into a (new or reset) world; returns it and the body ids
    in ``spec.objects`` order."""
    world = create_world(client=None if world is None else world.client)
    if background:
        apply_background(world, spec.background)
    specs = objs.by_id(catalogue)
    bodies = [objs.spawn(world.client, specs[o["id"]], o["pos"], o["quat"]) for o in spec.objects]
    return world, bodies


def render_frame(spec: SceneSpec, catalogue: list[objs.ObjectSpec], sensor: SensorModel | None = None,
                 world: World | None = None) -> tuple[Frame, World, list[int]]:
    """Render the scene and its empty table through the sensor model.

    Returns the :class:`Frame` (sensor depth in ``depth``; ``object_ids`` 1..n in ``spec.objects`` order, 0 for
    the table; ``meta`` holds ``ideal_depth``, ``camera``, the scene definition and object names) with its
    ``background`` frame, and the built world with the object bodies (for labelling in the same world).
    ``sensor`` defaults to :class:`SensorModel`.
    """
    sensor = SensorModel() if sensor is None else sensor
    camera, lighting = spec.camera_obj, spec.lighting_obj
    rng = np.random.default_rng(spec.noise_seed)
    world = create_world(client=None if world is None else world.client)
    apply_background(world, spec.background)
    bg_rgb, bg_ideal, _ = render(world.client, camera, lighting)
    bg_depth = sensor.apply(bg_ideal, bg_rgb, camera.K, rng)
    specs = objs.by_id(catalogue)
    bodies = [objs.spawn(world.client, specs[o["id"]], o["pos"], o["quat"]) for o in spec.objects]
    rgb, ideal, seg = render(world.client, camera, lighting)
    depth = sensor.apply(ideal, rgb, camera.K, rng)
    ids = np.zeros(seg.shape, np.int32)
    for i, b in enumerate(bodies):
        ids[seg == b] = i + 1
    background = Frame(rgb=bg_rgb, depth=bg_depth, K=camera.K, meta={"ideal_depth": bg_ideal})
    names = [specs[o["id"]].name for o in spec.objects]
    frame = Frame(rgb=rgb, depth=depth, K=camera.K, background=background, object_ids=ids,
                  meta={"image_id": spec.scene_id, "ideal_depth": ideal, "camera": camera, "scene": spec.to_dict(),
                        "object_names": names, "object_catalogue_ids": [o["id"] for o in spec.objects]})
    return frame, world, bodies


def thumbnail(spec: objs.ObjectSpec, size: int = 96, background=(0.92, 0.92, 0.92)) -> np.ndarray:
    """A ``size×size×3`` uint8 top-down picture of one catalogue object resting on a plain table (for the
    catalogue figure): dropped from its catalogue orientation, settled, framed to its extent."""
    world = create_world()
    try:
        world.client.changeVisualShape(world.table, -1, rgbaColor=[*background, 1.0])
        # tall things (tubes, markers, screwdrivers) are shown lying down, as they mostly rest in the scenes
        quat = [np.sin(np.pi / 4), 0.0, 0.0, np.cos(np.pi / 4)] if spec.size[2] > max(spec.size[:2]) else [0, 0, 0, 1]
        body = objs.spawn(world.client, spec, [0.0, 0.0, 0.0], quat)
        lo, _ = (np.array(v) for v in world.client.getAABB(body))
        world.client.resetBasePositionAndOrientation(body, [0.0, 0.0, 0.003 - lo[2]], quat)
        world.settle([body], SettleConfig(max_steps=600))
        lo, hi = (np.array(v) for v in world.client.getAABB(body))
        centre = (lo + hi) / 2
        extent = float(max(hi[0] - lo[0], hi[1] - lo[1])) * 1.25
        K = Intrinsics.from_fov(size, size, 30.0)
        dist = hi[2] + extent / 2 / np.tan(np.radians(15.0))
        camera = Camera(K, look_at([centre[0], centre[1], dist], [centre[0], centre[1], 0.0]))
        rgb, _, _ = render(world.client, camera, Lighting(shadow=False))
        return rgb
    finally:
        world.close()
