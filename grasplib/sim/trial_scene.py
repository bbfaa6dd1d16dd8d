"""A robot trial's scene, built: a fresh ``p.DIRECT`` world with the Panda at rest and the objects settled, the
eye-to-hand camera (with the pose the robot *believes* it has), and the frame it sees with its labels.

:meth:`Scene.build` takes any trial spec: a :class:`~grasplib.sim.primitives.TableSpec` of primitives (geometric
labels), a :class:`~grasplib.sim.trial_specs.CatalogueScene` drop (physics labels from its
:mod:`grasplib.sim.drop_labels` record, when made) or a :class:`~grasplib.sim.trial_specs.DatasetScene` (the
dataset's own frame and physics labels) or a :class:`~grasplib.sim.trial_specs.RackScene` (a dish rack, the rack
in the empty scene's image as the table is; unlabelled). :meth:`Scene.cloud` and :meth:`Scene.clearance_points`
give the points the finger-clearance check works on, as the robot believes them.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from .. import paths
from ..camera import depth_to_points
from ..frame import Frame
from . import drop_labels
from ._pybullet import quiet_native_stdout
from .primitives import Primitive, TableSpec, place, primitive_labels, spawn_primitive
from .render import Lighting
from .robot import EyeToHandCamera, Panda, load_panda
from .trial_config import RobotTrialConfig, Setup
from .trial_specs import CatalogueScene, DatasetScene, RackScene
from .world import World, create_world


@dataclass
class SceneObject:
    """An object on the trial table: its ``name``, ``category``, body id, and the :class:`Primitive` it was made
    from (``None`` for a catalogue object)."""

    name: str
    category: str
    body: int
    primitive: Primitive | None = None


class Scene:
    """A built scene: a fresh world with the robot and the objects settled, the camera, and the frame it sees.

    Build with :meth:`build`; ``frame`` is rendered through the dataset's sensor model
    (:class:`grasplib.sim.render.SensorModel`; ideal depth in ``meta["ideal_depth"]``) and carries the labels
    (``positives`` and ``grades``; ``meta["labelled"]``), the empty-table ``background`` frame, ``object_ids``
    (1-based index into ``objects``, 0 = none) and ``meta["seed"]``.
    """

    def __init__(self, world: World, robot: Panda, camera: EyeToHandCamera, setup: Setup, seed: int,
                 lighting: Lighting):
        self.world, self.robot, self.camera, self.setup, self.seed = world, robot, camera, setup, seed
        self.lighting = lighting
        self.objects: list[SceneObject] = []
        self.frame: Frame | None = None
        self.background: Frame | None = None
        self._shots = 0
        self._cloud: tuple[Frame, np.ndarray, np.ndarray] | None = None
        self._clearance: tuple[Frame, tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None

    @property
    def bodies(self) -> list[int]:
        return [o.body for o in self.objects]

    @classmethod
    def build(cls, spec: TableSpec | CatalogueScene | DatasetScene | RackScene, setup: Setup | None = None
              ) -> Scene:
        """A fresh world, the robot at rest, the empty-table background image, then the objects (settled) and
        the scene image (a dataset scene: its own frame, rendered as the dataset did). ``setup`` defaults to
        :class:`~grasplib.sim.trial_config.Setup`."""
        with quiet_native_stdout():
            return cls._build(spec, Setup() if setup is None else setup)

    @classmethod
    def _build(cls, spec: TableSpec | CatalogueScene | DatasetScene | RackScene, setup: Setup) -> Scene:
        if isinstance(spec, DatasetScene):
            return cls._from_dataset(spec, setup)
        rng = np.random.default_rng(spec.seed)
        world = create_world(setup.world)
        camera = believed(EyeToHandCamera.from_config(setup.camera), spec.seed, setup.trial)
        if isinstance(spec, RackScene):
            from . import objects as objs
            from . import rack

            scene = cls(world, load_panda(world.client, setup.robot), camera, setup, spec.seed, Lighting())
            rack.spawn_rack(world.client)  # furniture: in the empty scene's image, as the table is
            scene.background = scene._capture(labels=False)
            layout = rack.rack_layout(spec.layout_seed)
            specs = objs.by_id(objs.load_catalogue())
            for d, body in zip(layout, rack.place_dishes(world, layout), strict=True):
                scene.objects.append(SceneObject(specs[d.object_id].name, specs[d.object_id].category, body))
        elif isinstance(spec, CatalogueScene):
            from . import objects as objs
            from . import scene as dscene

            catalogue = objs.load_catalogue()
            specs = objs.by_id(catalogue)
            kind = "single" if len(spec.object_ids) == 1 else "clutter"
            ds = dscene.sample_scene(f"trial-{spec.seed}", kind, spec.seed, list(spec.object_ids), catalogue)
            dscene.apply_background(world, ds.background)
            scene = cls(world, load_panda(world.client, setup.robot), camera, setup, spec.seed, ds.lighting_obj)
            scene.background = scene._capture(labels=False)
            for o in ds.objects:
                body = objs.spawn(world.client, specs[o["id"]], o["pos"], o["quat"])
                scene.objects.append(SceneObject(specs[o["id"]].name, specs[o["id"]].category, body))
        else:
            scene = cls(world, load_panda(world.client, setup.robot), camera, setup, spec.seed, Lighting())
            poses = place(spec, rng)
            scene.background = scene._capture(labels=False)
            for q, (x, y, yaw) in zip(spec.objects, poses, strict=True):
                scene.objects.append(SceneObject(q.name, q.category, spawn_primitive(world.client, q, (x, y), yaw),
                                                 q))
        world.step(int(setup.trial.settle_time / world.dt))
        scene.reimage()
        if isinstance(spec, CatalogueScene):
            drop_labels.attach(scene, spec)
        return scene

    @classmethod
    def _from_dataset(cls, spec: DatasetScene, setup: Setup) -> Scene:
        from . import dataset as ds
        from . import objects as objs
        from . import scene as dscene

        path = ds.DEFAULT_OUT / "scenes" / f"{spec.name}.json.gz"
        if not path.is_file():
            raise FileNotFoundError(f"dataset scene {paths.relative(path)} does not exist; build it with "
                                    "`python -m grasplib dataset build`")
        record = ds.decode(path)
        sspec = dscene.SceneSpec.from_dict(record["scene"])
        catalogue = objs.load_catalogue()
        # the dataset's renderer (its sensor model and noise seed) gives exactly the labelled frame; it builds the
        # scene in this one world's client (reset first), and the trial's physics settings are put back after it
        frame, rebuilt, bodies = dscene.render_frame(sspec, catalogue, world=create_world(setup.world))
        world = replace(rebuilt, config=setup.world)
        c = world.client
        c.setGravity(0.0, 0.0, -setup.world.gravity)
        c.setPhysicsEngineParameter(fixedTimeStep=setup.world.time_step,
                                    numSolverIterations=setup.world.solver_iterations,
                                    deterministicOverlappingPairs=1)
        rc = sspec.camera_obj
        cam_cfg = replace(setup.camera, K=rc.K, near=rc.near, far=rc.far)
        camera = EyeToHandCamera(config=cam_cfg, T_world_cam=rc.T_world_cam, T_world_cam_believed=rc.T_world_cam)
        camera = believed(camera, spec.seed, setup.trial)
        scene = cls(world, load_panda(c, setup.robot), camera, setup, spec.seed, sspec.lighting_obj)
        by_id = objs.by_id(catalogue)
        for o, body in zip(sspec.objects, bodies, strict=True):
            scene.objects.append(SceneObject(by_id[o["id"]].name, by_id[o["id"]].category, body))
        labels = ds.record_labels(record)
        frame.positives, frame.grades = labels.positives, labels.grades
        frame.meta.update(seed=spec.seed, labelled=True, dataset_scene=spec.name, split=record["split"],
                          objects=[o.name for o in scene.objects])
        scene.background = frame.background
        scene.frame = frame
        scene._shots = 1
        return scene

    def remove(self, body: int) -> None:
        """Take an object off the table (table clearing); call :meth:`reimage` afterwards."""
        self.world.client.removeBody(body)
        self.objects = [o for o in self.objects if o.body != body]

    def reimage(self) -> None:
        """Render the scene again (after the robot moved or an object was removed)."""
        self.frame = self._capture(labels=True)
        self.frame.background = self.background

    def _capture(self, labels: bool) -> Frame:
        rgb, ideal, seg = self.camera.capture(self.world.client, self.lighting)
        sensor = self.setup.sensor
        if sensor is not None:
            depth = sensor.apply(ideal, rgb, self.camera.K, np.random.default_rng([self.seed, self._shots]))
        else:
            depth = ideal.copy()
        self._shots += 1
        ids = np.zeros(seg.shape, np.int32)
        positives, grades = [], []
        labelled = labels and all(o.primitive is not None for o in self.objects)
        for i, o in enumerate(self.objects):
            ids[seg == o.body] = i + 1
            if labelled:
                c, g = primitive_labels(self.world.client, o.body, o.primitive, self.camera,
                                        self.robot.config.max_opening)
                positives.append(c)
                grades.append(g)
        pos = np.concatenate(positives) if positives else np.zeros((0, 4, 2))
        gr = np.concatenate(grades) if grades else np.zeros(0, int)
        return Frame(rgb=rgb, depth=depth, K=self.camera.K, positives=pos, grades=gr, object_ids=ids,
                     meta={"seed": self.seed, "image_id": f"trial-{self.seed}", "labelled": labelled,
                           "ideal_depth": ideal, "objects": [o.name for o in self.objects]})

    def cloud(self, median: int = 5, fill: int = 7) -> tuple[np.ndarray, np.ndarray]:
        """The points ``(N, 3)`` of the current frame in the world, as the robot believes them, and the mask
        ``(N,)`` of those whose depth the sensor did not return: the sensor's depth map with its holes filled by
        the nearest surface within ``fill`` px (the sensor drops the pixels along depth edges, just where the
        fingers pass an object's rim; the nearer surface is the cautious guess), median-filtered over ``median``
        px against its noise, through the believed camera pose; the pixels still without depth (the inside of a
        dark object) are put where their ray meets the table, the farthest they can be."""
        if self._cloud is None or self._cloud[0] is not self.frame:
            d = self.frame.depth.astype(np.float32)
            valid = np.isfinite(d) & (d > 0)
            far = np.float32(1e3)
            d = np.where(valid, d, far)
            d = np.where(valid, d, cv2.erode(d, np.ones((fill, fill), np.uint8)))
            if median > 1:
                d = cv2.medianBlur(d, median)
            eye = self.camera.to_world(np.zeros(3))
            rays = self.camera.to_world(depth_to_points(np.ones_like(d), self.frame.K)) - eye  # depth 1 m each
            down = rays[..., 2] < 0
            to_table = np.where(down, -eye[2] / np.where(down, rays[..., 2], -1.0), far)
            unseen = d >= far
            d = np.where(unseen, to_table, d)
            keep = d < far
            pts = self.camera.to_world(depth_to_points(d, self.frame.K)[keep])
            self._cloud = (self.frame, pts, (unseen | ~valid)[keep])
        return self._cloud[1], self._cloud[2]

    def clearance_points(self, config: RobotTrialConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the clearance check needs of the current frame, made once per frame and setting: the points of
        :meth:`cloud` that are obstacles or unseen (the seen table is left out: it is known geometry, kept off by
        ``min_tcp_height``, and its points would only add the sensor's noise), the mask of those within
        ``table_band`` of the table, and the area (m²) each unseen point stands for, one pixel's footprint,
        (distance / focal length)² seen head-on (0 for the points the sensor saw)."""
        key = (config.depth_filter, config.hole_fill, config.table_band)
        if self._clearance is None or self._clearance[0] is not self.frame or self._clearance[1] != key:
            pts, unseen = self.cloud(config.depth_filter, config.hole_fill)
            table = pts[:, 2] <= config.table_band
            keep = ~table | unseen
            pts, unseen, table = pts[keep], unseen[keep], table[keep]
            K, eye = self.frame.K, self.camera.to_world(np.zeros(3))
            area = np.where(unseen, np.sum((pts - eye) ** 2, axis=1) / (K.fx * K.fy), 0.0)
            self._clearance = (self.frame, key, (pts, table, area))
        return self._clearance[2]

    def close(self) -> None:
        self.world.close()


def believed(camera: EyeToHandCamera, seed: int, config: RobotTrialConfig) -> EyeToHandCamera:
    """The camera with the believed pose off by ``config.calibration_error`` (none when it is 0). Its own generator
    ``[seed, 7]``, so that the scene (placement, sensor noise) is the same with and without the error."""
    if config.calibration_error <= 0:
        return camera
    return camera.with_calibration_error(np.random.default_rng([seed, 7]), config.calibration_error)
