"""Robot grasp trials in PyBullet (issue #5): Jiang 2011 §VII-B's protocol on a simulated Panda.

A trial: render the frame with the eye-to-hand camera → a detector from the registry → its ranked rectangles → the
7-D gripper pose of each (:func:`grasplib.camera.rectangle_to_pose`, camera frame) in the robot frame through the
camera's *believed* extrinsics → the finger-clearance check on the depth map (:mod:`grasplib.clearance`; it sets
the opening and how deep to go, and passes over rectangles that leave the open hand no room) → IK (Zhang 2019
§3.4, :mod:`grasplib.sim.ik`) → move to the pregrasp, 10 cm back along the approach → straight approach → close →
lift 20 cm → hold 30 simulated seconds. As Jiang's Table II (footnote 3) a trial records three stages:

* **prediction correct** — the rectangle metric (:func:`grasplib.metrics.rectangle_metric`) of the executed
  rectangle (the detector's best, or the first clear one after it) against the scene's labels;
* **reaching success** — the arm reaches the grasp pose without hitting the object first: no contact with a
  normal force above :attr:`TrialConfig.contact_force` on the way to the pregrasp, and on the straight approach
  none that stops the hand farther than ``reach_position_tol`` from the grasp pose (the approach is a guarded move,
  :attr:`TrialConfig.stop_on_contact`);
* **grasp-and-hold success** — the object is lifted and still held after the hold.

and the reason of any failure (:data:`FAILURES`); a trial never raises for a physical outcome. The arm is driven by
its position motors (``setJointMotorControlArray``) while the simulation is stepped; nothing sleeps. A trial builds
its own fresh ``p.DIRECT`` world, so the same seed gives the same outcome.

Scenes are the harness's own table-top scenes of :class:`Primitive` objects (boxes, cylinders) with *geometric*
labels (the antipodal rectangles across each graspable side, :func:`primitive_labels`), and the novel objects of
the simulated dataset (:func:`novel_object_specs`: its physics-labelled test scenes, then fresh drops, labelled
by the same physics in the trial camera's frame once :mod:`grasplib.sim.drop_labels` has made their records).

Command line: ``python -m grasplib trials --method NAME --objects primitives --trials N --seed S`` prints one JSON
object (sorted keys): the rate of each stage, per-object rows and failure reasons.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace

import cv2
import numpy as np

from .. import clearance, metrics, paths
from .. import rectangles as rect
from ..camera import DepthMissingError, depth_to_points, rectangle_to_pose
from ..detectors import create, names
from ..frame import Frame
from . import drop_labels
from . import ik as ikmod
from ._pybullet import p, quiet_native_stdout
from .labelling import CandidateConfig
from .render import Lighting, SensorModel
from .robot import (
    CameraConfig,
    EyeToHandCamera,
    Panda,
    RobotConfig,
    gripper_rotation,
    load_panda,
)
from .world import World, WorldConfig, create_world

# Failure reasons, in the order a trial can meet them.
FAILURES = (
    "no_detection",  # the detector returned no rectangle
    "no_depth",  # the rectangle holds no valid depth reading: no 3-D pose
    "no_clearance",  # none of the rectangles tried leaves the open hand room on the depth map
    "unreachable",  # the grasp or pregrasp pose lies beyond the arm's reach
    "ik_failure",  # IK did not converge on a pose within reach
    "collision_on_approach",  # the robot touched an object (the target or a neighbour) before closing
    "timeout",  # a motion did not reach its goal in the time allowed
    "missed",  # the fingers closed on nothing
    "slipped",  # the object was grasped but fell during the lift or the hold
    "physics_blowup",  # the simulation diverged (non-finite or absurd velocities)
)


@dataclass(frozen=True)
class TrialConfig:
    """Durations (simulated seconds), distances (m) and success criteria of a trial (Jiang 2011 §VII-B).

    ``pregrasp`` distance back along the approach (10 cm); ``lift`` height (20 cm); ``hold`` seconds held after
    the lift (30 s, Jiang footnote 3); ``grasp_depth`` how far past the seen surface the TCP goes along the
    approach; ``min_tcp_height`` lowest TCP height above the table (9 mm: the Panda's fingertips, 7.2 mm beyond
    the TCP, stop 1.8 mm above it, low enough to pinch an object a few millimetres thick);
    ``contact_force`` N — a contact with an object above this normal force before closing fails the reaching;
    ``reach_position_tol`` m / ``reach_orientation_tol`` rad — how close to the grasp pose counts as reached;
    ``approach_step`` m between Cartesian waypoints of the straight approach and lift; ``close_time`` s to close
    the fingers; ``min_opening`` m — fingers closer than this after closing hold nothing; ``held_fraction`` —
    held means the object is above its start by at least this fraction of ``lift``; ``check_every`` steps
    between hold checks; ``blowup_speed`` m/s; ``settle_time`` s before imaging; ``move_timeout`` s extra for a
    motion to converge (the straight approach is a guarded move: stopped by something it does not watch, such
    as the table under a tilted pad's edge, it ends there, and ``reach_position_tol`` decides); ``stop_on_contact``
    — the straight approach also stops where the robot first touches an object above ``contact_force``, and the
    fingers close there if that is within ``reach_position_tol`` of the grasp pose (a pad landing on a lid's rim
    in the last millimetres); farther out, or on the way to the pregrasp, the touch fails the reaching
    (``False``: any such touch fails it, the behaviour before); ``level_closing`` — a grasp whose TCP would go
    below ``min_tcp_height`` (a flat object) has its closing line turned level with the table, so that both
    fingertips close at the floor's height instead of the lower one pressing on the table while the upper one
    passes above the object (the camera's tilt tilts the rectangle's closing line); ``ik_method``
    ``"jacobian"`` (Zhang §3.4) or ``"builtin"``; ``calibration_error`` m of
    the believed camera pose (Jiang: 3 mm; 0 = perfect calibration); ``open_to`` ``"max"`` — the widest
    opening the grasp may use is the gripper's full opening (the clearance check below may narrow it) — or
    ``"rectangle"``, the rectangle's opening width and nothing else (Jiang §III reads the rectangle's width as the
    gripper's opening, and the dataset's box gripper was labelled so). ``"max"`` is the default because it is
    measured better with the Panda, above all for detectors whose rectangles are narrower than the object
    (notebook 05, "How far the fingers open").

    ``clearance`` — check each grasp against the depth map before moving (:mod:`grasplib.clearance`, on the
    believed camera's points, :meth:`Scene.cloud`): the opening (``"max"``: from fully open down in
    ``opening_step`` steps to the rectangle's width) and the depth are chosen so that the hand's leading surface,
    grown sideways by ``lateral_margin``, stops ``clearance_margin`` short of every seen point; a grasp whose
    fingertips would then not pass the top of the object between the pads by ``engagement`` (or half a flat
    object's height) is not executed. The robot takes the first clear one of the detector's best
    ``clearance_candidates`` rectangles (every detector alike; the oracle's are its labels, best grade first);
    a trial without one fails as ``no_clearance``. The depth map's holes are filled with the nearest surface
    within ``hole_fill`` px and it is median-filtered over ``depth_filter`` px; points less than ``table_band`` m
    above the table are left out (the table itself is kept off by ``min_tcp_height``; the sensor's noise and
    quantisation put its points up to about 4 mm above it). Where the sensor returned no depth between the pads (a
    dark object), the object's top is unknown: the grasp is checked on the fingers' paths alone rather than
    refused as empty (the hand cannot know how tall such an object is, and may meet a tall one). A rectangle wider
    than the hand's largest opening plus ``width_allowance`` asks for a grasp the hand cannot make and is not
    clear either: the dataset's labeller spans an object plus ``CandidateConfig.margin`` on each side, so no
    label is wider than 8 cm + 2 × 12 mm, while a detector's size prior can reach beyond it (a martini glass's rim,
    a dark container seen only in colour). That limit comes from the labeller's rule, not from a measurement.

    All of it was chosen on the labelled scenes of the dataset's *training* objects (the oracle's 135 trials and
    the sim-trained Jiang model's 140), not on the reported trials, whose failures only showed where to look.
    What each setting and each rejected alternative measured there is in one place: notebook 05's section
    "Finger clearance on the depth map".
    """

    pregrasp: float = 0.10
    lift: float = 0.20
    hold: float = 30.0
    grasp_depth: float = 0.02
    min_tcp_height: float = 0.009
    contact_force: float = 1.0
    reach_position_tol: float = 0.01
    reach_orientation_tol: float = np.radians(5.0)
    approach_step: float = 0.01
    close_time: float = 0.6
    min_opening: float = 0.002
    held_fraction: float = 0.5
    check_every: int = 24
    blowup_speed: float = 20.0
    settle_time: float = 0.5
    move_timeout: float = 1.5
    ik_method: str = "jacobian"
    calibration_error: float = 0.0
    open_to: str = "max"
    clearance: bool = True
    clearance_candidates: int = 100
    clearance_margin: float = 0.002
    lateral_margin: float = 0.0
    table_band: float = 0.005
    engagement: float = 0.01
    width_allowance: float = 2 * CandidateConfig.margin
    opening_step: float = 0.01
    depth_filter: int = 5
    hole_fill: int = 7
    stop_on_contact: bool = True
    level_closing: bool = True

    def __post_init__(self):
        if self.open_to not in ("rectangle", "max"):
            raise ValueError(f"open_to must be 'rectangle' or 'max', got {self.open_to!r}")


@dataclass(frozen=True)
class Primitive:
    """A simple rigid object for the harness's own scenes: ``shape`` ``"box"`` (``size`` full extents
    ``(x, y, z)`` m) or ``"cylinder"`` (``size`` ``(diameter, diameter, length)`` m, axis along local ``z``;
    ``lying`` puts the axis horizontal); ``mass`` kg, ``friction`` lateral coefficient, ``rgba`` colour."""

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


def primitive(name: str) -> Primitive:
    """The :data:`PRIMITIVES` entry called ``name``."""
    for q in PRIMITIVES:
        if q.name == name:
            return q
    raise KeyError(f"no primitive called {name!r}; known: {', '.join(q.name for q in PRIMITIVES)}")


@dataclass(frozen=True)
class TableSpec:
    """A table-top scene of the harness's :class:`Primitive` objects (a dataset scene is
    :class:`grasplib.sim.scene.SceneSpec`): the objects, and the seed that places them (random positions within
    ``spread`` m of ``centre`` (m, the table centre by default), random yaw; kept ``min_gap`` m apart)."""

    objects: tuple[Primitive, ...]
    seed: int = 0
    spread: float = 0.10
    min_gap: float = 0.02
    centre: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class TrialOutcome:
    """One trial (Jiang Table II's three stages, and why it failed).

    ``objects`` / ``categories`` names and categories of the objects on the table at the start;
    ``prediction_correct`` rectangle metric of the executed rectangle against the scene's labels (``False`` when
    the scene has no positive label, ``None`` when nothing was detected); ``reached`` reaching success;
    ``grasped`` the object was between the closed fingers and rose with them; ``held`` grasp-and-hold success;
    ``failure`` one of :data:`FAILURES` or ``""``; ``detail`` human-readable specifics; ``target`` the name of
    the object the grasp went to (the object under the rectangle's centre, ``""`` if none); ``width`` m the
    opening the rectangle asked for; ``ik_iterations`` summed over the IK solves; ``sim_time`` simulated seconds;
    ``rank`` which of the detector's rectangles was executed (0 = its best; later ones when the finger clearance
    ruled out the better ones); ``opening`` m the fingers opened to before the approach (0 if they never did).
    """

    seed: int
    method: str
    objects: tuple[str, ...]
    categories: tuple[str, ...]
    prediction_correct: bool | None
    reached: bool
    grasped: bool
    held: bool
    failure: str
    detail: str
    target: str
    width: float
    ik_iterations: int
    sim_time: float
    rank: int = 0
    opening: float = 0.0

    @classmethod
    def from_dict(cls, d: dict) -> TrialOutcome:
        """The inverse of :meth:`to_dict` (a row of a ``trials --rows`` report)."""
        return cls(**{**d, "objects": tuple(d["objects"]), "categories": tuple(d["categories"])})

    def to_dict(self) -> dict:
        d = asdict(self)
        d["objects"] = list(self.objects)
        d["categories"] = list(self.categories)
        d["width"] = round(self.width, 4)
        d["opening"] = round(self.opening, 4)
        d["sim_time"] = round(self.sim_time, 3)
        return d


# -- scenes ------------------------------------------------------------------------------------------------------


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
    else:
        raise ValueError(f"primitive {q.name!r}: unknown shape {q.shape!r} (box or cylinder)")
    body = client.createMultiBody(q.mass, col, vis, basePosition=[xy[0], xy[1], q.height / 2 + 1e-4],
                                  baseOrientation=orn)
    client.changeDynamics(body, -1, lateralFriction=q.friction, spinningFriction=0.002, rollingFriction=0.0005,
                          restitution=0.0)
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
    top = np.array(pos) + np.array([0.0, 0.0, q.height / 2])
    dirs: list[tuple[np.ndarray, float, float]] = []  # (closing direction, width across, length along)
    if q.shape == "box":
        ax, ay = R[:, 0], R[:, 1]
        dirs += [(ax, q.size[0], q.size[1]), (ay, q.size[1], q.size[0])]
    elif q.lying:  # axis (local z) horizontal: close across it
        axis = R[:, 2]
        across = np.cross([0.0, 0.0, 1.0], axis)
        dirs.append((across / np.linalg.norm(across), q.size[0], q.size[2]))
    else:
        dirs += [(np.array([np.cos(a), np.sin(a), 0.0]), q.size[0], q.size[0]) for a in np.arange(6) * np.pi / 6]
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


# -- motion -----------------------------------------------------------------------------------------------------


class Blowup(Exception):
    """The simulation diverged (raised inside the harness, turned into a ``physics_blowup`` outcome)."""


@dataclass
class _Run:
    """The state of one trial while it runs: world, robot, kinematics, the scene's bodies, and the observer."""

    world: World
    robot: Panda
    kin: ikmod.Kinematics
    config: TrialConfig
    bodies: list[int]
    observer: Callable[[str, float], None] | None = None
    steps: int = 0
    stage: str = "setup"

    @property
    def client(self):
        return self.world.client

    def step(self) -> None:
        self.client.stepSimulation()
        self.steps += 1
        if self.steps % self.config.check_every == 0:
            self._check_blowup()
            if self.observer is not None:
                self.observer(self.stage, self.steps * self.world.dt)

    def _check_blowup(self) -> None:
        for b in self.bodies:
            lin, ang = self.client.getBaseVelocity(b)
            pos, _ = self.client.getBasePositionAndOrientation(b)
            v = np.concatenate([lin, ang, pos])
            if not np.all(np.isfinite(v)) or np.linalg.norm(lin) > self.config.blowup_speed or \
                    np.linalg.norm(pos) > 10.0:
                raise Blowup(f"body {b} diverged: speed {np.linalg.norm(lin):.1f} m/s at {np.round(pos, 2)}")

    def object_contact(self, bodies: list[int]) -> tuple[int, float]:
        """The body among ``bodies`` touched by the robot with the largest normal force (N), or ``(-1, 0)``."""
        best, force = -1, 0.0
        for b in bodies:
            for c in self.client.getContactPoints(bodyA=self.robot.body, bodyB=b):
                if c[9] > force:
                    best, force = b, float(c[9])
        return best, force

    def move(self, q_goal: np.ndarray, watch: list[int] | None = None, speed: float | None = None) -> str:
        """Drive the arm to ``q_goal`` (7,) rad along a joint-space line at ``speed`` × the velocity limits,
        stepping the simulation. Returns ``""``, ``"collision: …"`` (a robot contact above the force threshold
        with a body of ``watch``) or ``"timeout: …"``."""
        q0 = self.robot.joint_positions()
        speed = self.robot.config.speed_scale if speed is None else speed
        dt = self.world.dt
        duration = float(np.max(np.abs(q_goal - q0) / (self.robot.max_velocity * speed)))
        n = max(1, int(np.ceil(duration / dt)))
        for k in range(1, n + 1):
            self.robot.command_arm(q0 + (q_goal - q0) * k / n)
            self.step()
            if watch:
                b, f = self.object_contact(watch)
                if f > self.config.contact_force:
                    return f"collision: robot touched body {b} with {f:.1f} N"
        for _ in range(int(self.config.move_timeout / dt)):
            if np.max(np.abs(self.robot.joint_positions() - q_goal)) < 2e-3:
                return ""
            self.step()
            if watch:
                b, f = self.object_contact(watch)
                if f > self.config.contact_force:
                    return f"collision: robot touched body {b} with {f:.1f} N"
        err = float(np.max(np.abs(self.robot.joint_positions() - q_goal)))
        return f"timeout: joint error {err:.3f} rad after {self.config.move_timeout} s"

    def hold_steps(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.world.dt))):
            self.step()


def _target_poses(T_grasp: np.ndarray, config: TrialConfig, n_approach: int) -> list[np.ndarray]:
    """TCP poses from the pregrasp (``config.pregrasp`` back along the approach) to the grasp, ``n_approach`` + 1
    of them evenly spaced on the straight line."""
    a = T_grasp[:3, 2]
    out = []
    for k in range(n_approach + 1):
        T = T_grasp.copy()
        T[:3, 3] = T_grasp[:3, 3] - a * config.pregrasp * (1 - k / n_approach)
        out.append(T)
    return out


def _solve_path(run: _Run, poses: list[np.ndarray], q0: np.ndarray) -> tuple[list[np.ndarray], str, str, int]:
    """IK for a sequence of poses, each warm-started from the last. Returns ``(qs, failure, detail, iterations)``."""
    qs, q, total = [], q0, 0
    for T in poses:
        r = ikmod.solve(run.kin, T, q, run.config.ik_method)
        total += r.iterations
        if not r.success:
            return qs, ("unreachable" if r.failure_kind == "unreachable" else "ik_failure"), r.reason, total
        q = r.q
        qs.append(q)
    return qs, "", "", total


# -- the trial --------------------------------------------------------------------------------------------------


# Trials step the world with 20 solver iterations instead of the labelling's 50: a 30 s hold is 7200 steps.
# bench/bench_trials.py measures both: 1.36 vs 1.51 CPU seconds per trial, identical outcomes on 10 of 10 objects.
TRIAL_WORLD = replace(WorldConfig(), solver_iterations=20)


@dataclass(frozen=True)
class Setup:
    """Everything fixed across the trials of an experiment: world, robot, camera and trial configuration."""

    trial: TrialConfig = TrialConfig()
    robot: RobotConfig = RobotConfig()
    camera: CameraConfig = CameraConfig()
    world: WorldConfig = TRIAL_WORLD
    ik: ikmod.IKConfig = field(default_factory=ikmod.IKConfig)
    sensor: SensorModel | None = field(default_factory=SensorModel)


@dataclass(frozen=True)
class CatalogueScene:
    """A scene of catalogue objects (issue #3's :mod:`grasplib.sim.objects`): ``object_ids`` dropped and settled
    by :func:`grasplib.sim.scene.sample_scene` from ``seed``, imaged by the trial's fixed camera. Its physics labels
    are attached from its :mod:`grasplib.sim.drop_labels` record when one has been made (``python -m grasplib
    experiments`` makes them); without one the scene is unlabelled and ``prediction_correct`` is ``None``."""

    object_ids: tuple[str, ...]
    seed: int = 0


@dataclass(frozen=True)
class DatasetScene:
    """A labelled scene of the physics-labelled dataset (issue #3, :mod:`grasplib.sim.dataset`): its settled
    objects, its camera (used as the trial's eye-to-hand camera, so that the labels stay valid in its pixels), its
    sensor-model frame and its physics labels (positives of grade ≥ 1, Le 2010 grades). ``name`` is the record's
    name (``single_0002`` …); ``seed`` seeds the trial's own draws (calibration error, detector)."""

    name: str
    seed: int = 0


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
    def build(cls, spec: TableSpec | CatalogueScene, setup: Setup = Setup()) -> Scene:
        """A fresh world, the robot at rest, the empty-table background image, then the objects (settled) and
        the scene image."""
        with quiet_native_stdout():
            return cls._build(spec, setup)

    @classmethod
    def _build(cls, spec: TableSpec | CatalogueScene | DatasetScene, setup: Setup) -> Scene:
        rng = np.random.default_rng(spec.seed)
        world = create_world(setup.world)
        camera = EyeToHandCamera.from_config(setup.camera)
        camera = _believed(camera, spec.seed, setup.trial)
        if isinstance(spec, DatasetScene):
            return cls._from_dataset(spec, setup, rng)
        if isinstance(spec, CatalogueScene):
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
    def _from_dataset(cls, spec: DatasetScene, setup: Setup, rng: np.random.Generator) -> Scene:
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
        world = create_world(setup.world)
        # the dataset's renderer (its sensor model and noise seed) gives exactly the labelled frame
        frame, _, bodies = dscene.render_frame(sspec, catalogue, world=world)
        c = world.client
        c.setGravity(0.0, 0.0, -setup.world.gravity)
        c.setPhysicsEngineParameter(fixedTimeStep=setup.world.time_step,
                                    numSolverIterations=setup.world.solver_iterations,
                                    deterministicOverlappingPairs=1)
        rc = sspec.camera_obj
        cam_cfg = replace(setup.camera, K=rc.K, near=rc.near, far=rc.far)
        camera = EyeToHandCamera(config=cam_cfg, T_world_cam=rc.T_world_cam, T_world_cam_believed=rc.T_world_cam)
        camera = _believed(camera, spec.seed, setup.trial)
        scene = cls(world, load_panda(c, setup.robot), camera, setup, spec.seed, sspec.lighting_obj)
        by_id = objs.by_id(catalogue)
        for o, body in zip(sspec.objects, bodies, strict=True):
            scene.objects.append(SceneObject(by_id[o["id"]].name, by_id[o["id"]].category, body))
        pos, _ = ds.positives_negatives(record)
        frame.positives = rect.centre_to_corners(np.array([q["rect"] for q in pos]).reshape(-1, 5))
        frame.grades = np.array([q["grade"] for q in pos], dtype=np.int64)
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

    def clearance_points(self, config: TrialConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def _believed(camera: EyeToHandCamera, seed: int, config: TrialConfig) -> EyeToHandCamera:
    """The camera with the believed pose off by ``config.calibration_error`` (none when it is 0). Its own generator
    ``[seed, 7]``, so that the scene (placement, sensor noise) is the same with and without the error."""
    if config.calibration_error <= 0:
        return camera
    return camera.with_calibration_error(np.random.default_rng([seed, 7]), config.calibration_error)


def grasp_pose_world(frame: Frame, params: np.ndarray, camera: EyeToHandCamera,
                     config: TrialConfig) -> tuple[np.ndarray, float]:
    """The TCP world pose ``4×4`` of a rectangle (centre form) and the opening it asks for (m).

    The pose of :func:`rectangle_to_pose` (camera frame) goes to the world through the believed extrinsics; the TCP
    goes ``grasp_depth`` past the seen surface along the approach, but no lower than ``min_tcp_height`` above the
    table, with the closing line levelled there (``level_closing``). Raises
    :class:`grasplib.camera.DepthMissingError` when the rectangle holds no depth.
    """
    pose = rectangle_to_pose(params, frame.depth, frame.K)
    G = camera.rotation_to_world(pose.rotation)  # columns: closing, plates, approach
    surface = camera.to_world(pose.position)
    if config.level_closing and (surface + G[:, 2] * config.grasp_depth)[2] < config.min_tcp_height:
        G = _levelled(G)
    R = gripper_rotation(G)
    pos = surface + R[:, 2] * config.grasp_depth
    pos[2] = max(pos[2], config.min_tcp_height)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, pos
    return T, pose.width


def _levelled(G: np.ndarray) -> np.ndarray:
    """The grasp frame ``G`` (columns: closing, plates, approach; world) turned so that its closing line lies
    level with the table and its approach stays as near the original as that allows. A grasp at the TCP's floor
    with a tilted closing line has its lower fingertip on the table and its upper one above a flat object. A
    vertical closing line (a camera looking along the table) has no level turn and is kept."""
    c = G[:, 0] * np.array([1.0, 1.0, 0.0])
    if np.linalg.norm(c) < 1e-6:
        return G
    c /= np.linalg.norm(c)
    a = G[:, 2] - c * (G[:, 2] @ c)
    a /= np.linalg.norm(a)
    return np.column_stack([c, np.cross(a, c), a])


def _flip(T: np.ndarray) -> np.ndarray:
    """The same parallel-jaw grasp turned half a turn about its approach axis."""
    F = T.copy()
    F[:3, 0], F[:3, 1] = -T[:3, 0], -T[:3, 1]
    return F


def _openings(width: float, max_opening: float, config: TrialConfig) -> list[float]:
    """The openings a grasp may use: from fully open down in ``opening_step`` steps to the rectangle's width
    (``open_to="max"``), or the rectangle's width alone (``"rectangle"``)."""
    if config.open_to == "rectangle":
        return [min(width, max_opening)]
    n = max(0, int(np.floor((max_opening - width) / config.opening_step + 1e-9)))
    return [max_opening - k * config.opening_step for k in range(n + 1)]


def clear_pose(scene: Scene, T_grasp: np.ndarray, width: float, config: TrialConfig,
               kin: ikmod.Kinematics) -> tuple[np.ndarray | None, float, str]:
    """The grasp ``T_grasp`` (TCP, world) made clear of what the camera sees (:func:`grasplib.clearance.plan`):
    ``(T, opening, "")`` with the TCP moved back along the approach as far as needed, or ``(None, 0, reason)``."""
    widest = scene.robot.config.max_opening + config.width_allowance
    if width > widest:
        return None, 0.0, (f"the rectangle is {width * 1000:.0f} mm wide, more than the hand's opening plus the "
                           f"labels' margins ({widest * 1000:.0f} mm)")
    pts, table, area = scene.clearance_points(config)
    local = (pts - T_grasp[:3, 3]) @ T_grasp[:3, :3]
    profiles = [kin.gripper_profile(o).inflated(config.lateral_margin)
                for o in _openings(width, scene.robot.config.max_opening, config)]
    grid = profiles[0]  # every profile spans the same columns, centred on the TCP
    near = (np.abs(local[:, 0]) < -grid.x0) & (np.abs(local[:, 1]) < -grid.y0)
    pl, why = clearance.plan(local[near], profiles, config.clearance_margin, config.engagement, table=table[near],
                             unseen=area[near])
    if pl is None:
        return None, 0.0, why
    T = T_grasp.copy()
    T[:3, 3] += T_grasp[:3, 2] * pl.shift
    return T, pl.opening, ""


def first_clear(scene: Scene, corners: np.ndarray, config: TrialConfig, kin: ikmod.Kinematics) -> int:
    """The index of the first of ``corners`` ``(N, 4, 2)`` (best first, at most ``clearance_candidates``) whose
    grasp is clear in either half turn; ``0`` when none is (its trial then fails as ``no_clearance``)."""
    for k, c in enumerate(corners[:config.clearance_candidates]):
        try:
            T, width = grasp_pose_world(scene.frame, rect.corners_to_centre(c)[0], scene.camera, config)
        except DepthMissingError:
            continue
        if any(clear_pose(scene, q, width, config, kin)[0] is not None for q in (T, _flip(T))):
            return k
    return 0


def execute(scene: Scene, corners: np.ndarray, config: TrialConfig, kin: ikmod.Kinematics,
            observer: Callable[[str, float], None] | None = None) -> dict:
    """Run the robot part of a trial on a built scene for one rectangle ``(4, 2)``.

    Returns a dict with ``reached``, ``grasped``, ``held``, ``failure``, ``detail``, ``target`` (body id or -1),
    ``width``, ``opening``, ``ik_iterations``, ``sim_time``.
    """
    out = dict(reached=False, grasped=False, held=False, failure="", detail="", target=-1, width=0.0,
               opening=0.0, ik_iterations=0, sim_time=0.0)
    frame = scene.frame
    params = rect.corners_to_centre(corners)[0]
    # the object the rectangle's centre falls on (for the hold check and the per-object table)
    u, v = int(round(params[0])), int(round(params[1]))
    h, w = frame.shape
    if 0 <= v < h and 0 <= u < w and frame.object_ids[v, u] > 0:
        out["target"] = scene.bodies[frame.object_ids[v, u] - 1]
    run = _Run(scene.world, scene.robot, kin, config, list(scene.bodies), observer)
    try:
        try:
            T_grasp, width = grasp_pose_world(frame, params, scene.camera, config)
        except DepthMissingError as e:
            out.update(failure="no_depth", detail=str(e))
            return out
        out["width"] = width
        # choose the half turn of the grasp that is clear and that the wrist reaches with the smaller joint-7
        # rotation
        n_app = max(1, int(round(config.pregrasp / config.approach_step)))
        best, last, blocked = None, None, []
        for T in (T_grasp, _flip(T_grasp)):
            opening = _openings(width, scene.robot.config.max_opening, config)[0]  # the widest allowed
            if config.clearance:
                T, opening, why = clear_pose(scene, T, width, config, kin)
                if T is None:
                    blocked.append(why)
                    continue
            r = ikmod.solve(kin, T, scene.robot.joint_positions(), config.ik_method)
            out["ik_iterations"] += r.iterations
            if r.success and (best is None or abs(r.q[6] - scene.robot.config.rest[6]) <
                              abs(best[1].q[6] - scene.robot.config.rest[6])):
                best = (T, r, opening)
            elif best is None and not r.success:
                last = r
        if best is None:
            if last is None:
                out.update(failure="no_clearance", detail=blocked[0])
                return out
            kind = "unreachable" if last.failure_kind == "unreachable" else "ik_failure"
            out.update(failure=kind, detail=f"grasp pose: {last.reason}")
            return out
        T_grasp, r_grasp, opening = best
        out["opening"] = opening
        poses = _target_poses(T_grasp, config, n_app)
        qs_rev, fail, detail, its = _solve_path(run, poses[::-1], r_grasp.q)  # from the grasp back out
        out["ik_iterations"] += its
        if fail:
            out.update(failure=fail, detail=f"approach path: {detail}")
            return out
        qs = qs_rev[::-1]
        # 1. to the pregrasp, gripper open
        run.stage = "pregrasp"
        scene.robot.command_gripper(opening)
        res = run.move(qs[0], watch=run.bodies)
        # 2. straight approach along the approach vector, a guarded move: where something the robot does not
        # watch stops it (the table under a tilted pad's edge), or it touches an object (stop_on_contact), the
        # approach ends there and the reach check below decides whether that is close enough to the grasp
        touched = ""
        if not res:
            run.stage = "approach"
            for q in qs[1:]:
                res = run.move(q, watch=run.bodies, speed=0.25)
                touched = res if config.stop_on_contact and res.startswith("collision") else ""
                if touched or res.startswith("timeout"):
                    res = ""
                    break
                if res:
                    break
        if res:
            out.update(failure="collision_on_approach" if res.startswith("collision") else "timeout",
                       detail=f"{run.stage}: {res}")
            return out
        T_now = scene.robot.tcp_pose()
        pe = float(np.linalg.norm(T_now[:3, 3] - T_grasp[:3, 3]))
        oe = float(np.linalg.norm(ikmod.rotation_error(T_grasp[:3, :3], T_now[:3, :3])))
        if pe > config.reach_position_tol or oe > config.reach_orientation_tol:
            missed = f"grasp pose missed by {pe * 1000:.1f} mm, {np.degrees(oe):.1f} deg"
            out.update(failure="collision_on_approach" if touched else "timeout",
                       detail=f"approach: {touched}, {missed}" if touched else missed)
            return out
        out["reached"] = True
        # 3. close
        run.stage = "close"
        scene.robot.command_gripper(0.0)
        run.hold_steps(config.close_time)
        # 4. lift 20 cm straight up
        run.stage = "lift"
        target = out["target"]
        z0 = {b: scene.world.client.getBasePositionAndOrientation(b)[0][2] for b in run.bodies}
        lift_poses = []
        n_lift = max(1, int(round(config.lift / config.approach_step)))
        for k in range(1, n_lift + 1):
            T = T_grasp.copy()
            T[2, 3] += config.lift * k / n_lift
            lift_poses.append(T)
        qs_lift, fail, detail, its = _solve_path(run, lift_poses, scene.robot.joint_positions())
        out["ik_iterations"] += its
        if fail:
            out.update(failure=fail, detail=f"lift path: {detail}")
            return out
        for q in qs_lift:
            res = run.move(q, speed=0.25)
            if res:
                break
        # 5. hold
        run.stage = "hold"
        lifted = _lifted(scene, run.bodies, z0, config)
        opening = scene.robot.finger_opening()
        if lifted and target not in lifted:
            target = lifted[0]  # the grasp took a neighbour: judge what is in the hand
        out["target"] = target
        if not lifted:
            out.update(failure="missed" if opening < config.min_opening else "slipped",
                       detail=f"nothing rose with the gripper (finger opening {opening * 1000:.1f} mm)")
            return out
        out["grasped"] = True
        for _ in range(int(round(config.hold / scene.world.dt / config.check_every))):
            for _ in range(config.check_every):
                run.step()
            if target not in _lifted(scene, [target], z0, config):
                out.update(failure="slipped", detail=f"dropped after {run.steps * scene.world.dt:.1f} s")
                return out
        out["held"] = True
        return out
    except Blowup as e:
        out.update(failure="physics_blowup", detail=str(e))
        return out
    finally:
        out["sim_time"] = run.steps * scene.world.dt
        if observer is not None:
            observer("end", run.steps * scene.world.dt)


def _lifted(scene: Scene, bodies: list[int], z0: dict, config: TrialConfig) -> list[int]:
    """Bodies risen at least ``held_fraction × lift`` above their height before the lift."""
    return [b for b in bodies
            if scene.world.client.getBasePositionAndOrientation(b)[0][2] - z0[b] >= config.held_fraction * config.lift]


def run_trial(spec: TableSpec | CatalogueScene, method: str, setup: Setup = Setup(), detector=None,
              observer: Callable[[Scene, str, float], None] | None = None) -> TrialOutcome:
    """One complete trial on a fresh scene: image → ``method``'s top rectangle → robot → outcome.

    ``detector`` an already created (and fitted) detector, else ``create(method)``; ``observer(scene, stage, t)``
    is called during the motion (e.g. a meshcat recorder).
    """
    scene = Scene.build(spec, setup)
    kin = ikmod.Kinematics(setup.robot)
    try:
        return _trial_on(scene, method, setup, detector, kin, observer)[0]
    finally:
        kin.close()
        scene.close()


def _trial_on(scene: Scene, method: str, setup: Setup, detector, kin, observer) -> tuple[TrialOutcome, int]:
    """A trial on a built scene; returns the outcome and the body id the grasp went to (-1 if none)."""
    det = create(method) if detector is None else detector
    dets = det.detect(scene.frame)
    names_ = tuple(o.name for o in scene.objects)
    cats = tuple(o.category for o in scene.objects)
    if len(dets) == 0:
        return TrialOutcome(scene.seed, method, names_, cats, None, False, False, False, "no_detection",
                            "the detector returned no rectangle", "", 0.0, 0, 0.0), -1
    rank = first_clear(scene, dets.corners, setup.trial, kin) if setup.trial.clearance else 0
    best = dets.corners[rank]
    # a labelled scene without positives (an object wider than the gripper): no prediction can be correct
    correct = bool(metrics.rectangle_metric(best, scene.frame.positives)) if scene.frame.meta["labelled"] else None
    obs = None if observer is None else (lambda stage, t: observer(scene, stage, t))
    r = execute(scene, best, setup.trial, kin, obs)
    target = r["target"]
    tname = scene.objects[scene.bodies.index(target)].name if target in scene.bodies else ""
    return TrialOutcome(scene.seed, method, names_, cats, correct, r["reached"], r["grasped"], r["held"],
                        r["failure"], r["detail"], tname, float(r["width"]), int(r["ik_iterations"]),
                        float(r["sim_time"]), rank, float(r["opening"])), target


# -- table clearing ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClearingOutcome:
    """Table clearing (Zhang 2019 Table 1's multi-object rows; Le 2010's desk cleaning): pick and remove until the
    table is clear or ``max_consecutive_failures`` attempts in a row fail. ``attempts`` the trial outcomes in
    order; ``cleared`` objects removed; ``n_objects`` at the start."""

    seed: int
    method: str
    n_objects: int
    cleared: int
    attempts: tuple[TrialOutcome, ...]

    @property
    def grasp_success(self) -> float:
        return metrics.rate([a.held for a in self.attempts])

    @property
    def percent_cleared(self) -> float:
        return 100.0 * self.cleared / self.n_objects if self.n_objects else 0.0


def clear_table(spec: TableSpec | CatalogueScene, method: str, setup: Setup = Setup(),
                max_consecutive_failures: int = 3, detector=None) -> ClearingOutcome:
    """Clear a table scene: each attempt images the scene, grasps with ``method``'s top rectangle, and a held
    object is removed; after each attempt the arm returns to rest. Attempts are capped at ``2 × objects + 3``."""
    scene = Scene.build(spec, setup)
    kin = ikmod.Kinematics(setup.robot)
    n0 = len(scene.objects)
    attempts: list[TrialOutcome] = []
    fails = 0
    det = create(method) if detector is None else detector
    try:
        while scene.objects and fails < max_consecutive_failures and len(attempts) < 2 * n0 + 3:
            scene.frame.meta["seed"] = spec.seed * 1000 + len(attempts)
            o, body = _trial_on(scene, method, setup, det, kin, None)
            attempts.append(o)
            if o.held and body in scene.bodies:
                scene.remove(body)
                fails = 0
            else:
                fails += 1
            scene.robot.reset()  # back to rest (teleport: the return motion is not part of the protocol)
            scene.world.step(int(setup.trial.settle_time / scene.world.dt))
            scene.reimage()
        left = len(scene.objects)
    finally:
        kin.close()
        scene.close()
    return ClearingOutcome(spec.seed, method, n0, n0 - left, tuple(attempts))


# -- experiments and the command line ----------------------------------------------------------------------------


def single_object_specs(objects: tuple[Primitive, ...], trials: int, seed: int) -> list[TableSpec]:
    """``trials`` scenes per object, each with its own seed derived from ``seed`` (object-major order)."""
    return [TableSpec((q,), seed=seed * 100_000 + i * 1000 + k) for i, q in enumerate(objects)
            for k in range(trials)]


def clearing_spec(n: int, seed: int, pool: tuple[Primitive, ...] = PRIMITIVES[:-2], max_draws: int = 20) -> TableSpec:
    """A table-clearing scene of ``n`` distinct graspable primitives (``n ≤ len(pool)``), spread over
    ``±(0.12 + 0.012 n)`` m around a point 8 cm nearer the robot than the table centre (a top-down grasp 0.8 m
    from the base is at the limit of the Panda's reach); objects and placement are redrawn (up to ``max_draws``
    times) until they fit apart."""
    if not 1 <= n <= len(pool):
        raise ValueError(f"a clearing scene takes 1 to {len(pool)} objects, got {n}")
    for draw in range(max_draws):
        rng = np.random.default_rng([seed, draw])
        objs = tuple(pool[i] for i in rng.choice(len(pool), size=n, replace=False))
        spec = TableSpec(objs, seed=seed, spread=0.12 + 0.012 * n, min_gap=0.015, centre=(-0.08, 0.0))
        try:
            place(spec, np.random.default_rng(spec.seed))
            return spec
        except ValueError:
            continue
    raise ValueError(f"no placement of {n} objects found in {max_draws} draws (seed {seed})")


def novel_object_specs(trials: int, seed: int, split: str = "test",
                       use_dataset: bool = True) -> list[DatasetScene | CatalogueScene]:
    """``trials`` single-object scenes per category of the catalogue's ``split`` (the novel objects of issue #3);
    categories in sorted order. Each category takes the labelled dataset scenes of that split that exist (sorted by
    name) first, then fresh :class:`CatalogueScene` drops of the category's objects (cycling through them) to reach
    ``trials``."""
    from .objects import load_catalogue

    by_cat: dict[str, list[str]] = {}
    for o in load_catalogue():
        if o.split == split:
            by_cat.setdefault(o.category, []).append(o.id)
    labelled: dict[str, list[str]] = {}
    if use_dataset:
        for cat, name, positives in _dataset_single_scenes(split):
            if positives > 0:
                labelled.setdefault(cat, []).append(name)
    out: list[DatasetScene | CatalogueScene] = []
    for i, (cat, ids) in enumerate(sorted(by_cat.items())):
        names_ = labelled.get(cat, [])[:trials]
        out += [DatasetScene(n, seed=seed * 100_000 + i * 1000 + k) for k, n in enumerate(names_)]
        out += [CatalogueScene((ids[k % len(ids)],), seed=seed * 100_000 + i * 1000 + k)
                for k in range(len(names_), trials)]
    return out


def _dataset_single_scenes(split: str) -> list[tuple[str, str, int]]:
    """``(category, name, positives)`` of every single-object scene of ``split`` the dataset build made, in name
    order (positives: physics-verified rectangles of grade ≥ 1)."""
    from . import dataset as ds

    out = []
    for f in sorted((ds.DEFAULT_OUT / "scenes").glob("single_*.json.gz")):
        r = ds.decode(f)
        if r["split"] == split and len(r["objects"]) == 1:
            out.append((r["objects"][0]["category"], r["name"], int(r.get("positives", 0))))
    return out


def dataset_graspable_share(split: str = "test") -> dict[str, tuple[int, int]]:
    """Per category of ``split``: ``(scenes, graspable)``, the single-object scenes the dataset build made and how
    many of them have at least one physics-verified grasp. The drops of :func:`novel_object_specs` are new scenes
    of the same objects, so this share estimates how many of them can be grasped at all (by the labeller's free
    gripper and its candidates: an estimate, not a bound on the arm)."""
    out: dict[str, list[int]] = {}
    for cat, _, positives in _dataset_single_scenes(split):
        n = out.setdefault(cat, [0, 0])
        n[0] += 1
        n[1] += positives > 0
    return {cat: (n[0], n[1]) for cat, n in sorted(out.items())}


def summarise(outcomes: list[TrialOutcome]) -> dict:
    """Rates of each stage (Jiang Table II), per-object rows and failure counts (sorted keys, 4 decimals)."""

    def stage_rates(rows: list[TrialOutcome]) -> dict:
        preds = [o.prediction_correct for o in rows if o.prediction_correct is not None]
        return {"trials": len(rows),
                "prediction_correct": round(metrics.rate(preds), 4) if preds else None,
                "reaching_success": round(metrics.rate([o.reached for o in rows]), 4),
                "grasp_hold_success": round(metrics.rate([o.held for o in rows]), 4)}

    per_object: dict[str, list[TrialOutcome]] = {}
    per_category: dict[str, list[TrialOutcome]] = {}
    for o in outcomes:
        per_object.setdefault(" + ".join(o.objects), []).append(o)
        per_category.setdefault(" + ".join(o.categories), []).append(o)
    held = sum(o.held for o in outcomes)
    lo, hi = metrics.wilson_interval(held, len(outcomes))
    return {
        **stage_rates(outcomes),
        "grasp_hold_wilson95": [round(lo, 4), round(hi, 4)],
        "failures": dict(sorted(Counter(o.failure for o in outcomes if o.failure).items())),
        "per_object": {k: {**stage_rates(v), "failures": dict(sorted(Counter(o.failure for o in v
                                                                               if o.failure).items()))}
                       for k, v in sorted(per_object.items())},
        "per_category": {k: stage_rates(v) for k, v in sorted(per_category.items())},
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--method", required=True, help="a registered detector name")
    parser.add_argument("--model", metavar="FILE", help="a trained model saved by `evaluate --save-model` (for the "
                                                        "learnt methods; its method must be --method)")
    parser.add_argument("--objects", default="primitives",
                        help="the objects of the single-object trials: 'test' (the catalogue's novel objects, "
                             "--trials per category), 'primitives' (all 12), 'graspable' (the 10 narrower than the "
                             "gripper) or comma-separated primitive names")
    parser.add_argument("--trials", type=int, default=10, help="trials per object (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="experiment seed (default 0)")
    parser.add_argument("--clear", type=int, default=0, metavar="N",
                        help="instead: table clearing of N objects, --trials scenes")
    parser.add_argument("--ik", default="jacobian", choices=["jacobian", "builtin"], help="IK solver")
    parser.add_argument("--calibration-error", type=float, default=0.0, help="camera calibration error (m)")
    parser.add_argument("--hold", type=float, default=30.0, help="hold time in simulated seconds (default 30)")
    parser.add_argument("--open", dest="open_to", default="max", choices=["max", "rectangle"],
                        help="open the fingers fully (default) or to the rectangle's width before the approach")
    parser.add_argument("--no-clearance", dest="clearance", action="store_false",
                        help="execute the detector's best rectangle as it is, without the finger-clearance check "
                             "on the depth map (opening, depth, and the next rectangle when blocked)")
    parser.add_argument("--rows", action="store_true", help="also print every trial's outcome")
    parser.add_argument("--labelled-only", action="store_true",
                        help="with --objects test: only the dataset's own labelled scenes (no fresh drops)")


@contextlib.contextmanager
def native_stdout_to_stderr():
    """Send what C code prints on file descriptor 1 (PyBullet prints ``argv[0]=`` on every connect) to stderr
    for the duration, so that the command's stdout holds only its JSON."""
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def run(args: argparse.Namespace) -> int:
    from ..cli import UserError

    if args.method not in names():
        raise UserError(f"unknown method {args.method!r}; registered: {', '.join(names())}")
    if args.trials < 1:
        raise UserError(f"--trials must be at least 1, got {args.trials}")
    detector = None
    if args.model:
        from ..detect import load_detector

        detector = load_detector(args.model)
        if detector.name != args.method:
            raise UserError(f"{args.model} holds a {detector.name!r} model, not {args.method!r}")
    elif getattr(create(args.method), "fitted", True) is False:
        raise UserError(f"method {args.method!r} must be trained first: pass --model FILE "
                        "(made by `python -m grasplib evaluate --save-model FILE`)")
    args.detector = detector
    setup = Setup(trial=replace(TrialConfig(), ik_method=args.ik, calibration_error=args.calibration_error,
                                hold=args.hold, open_to=args.open_to, clearance=args.clearance))
    objects: tuple[Primitive, ...] = ()
    if args.objects == "test":
        if args.method == "oracle" and not args.labelled_only:
            missing = drop_labels.unlabelled(novel_object_specs(args.trials, args.seed))
            if missing:
                raise UserError(f"the oracle needs labelled scenes, and {len(missing)} drops have no physics labels "
                                f"(first: {paths.relative(drop_labels.path(missing[0]))}): `python -m grasplib "
                                "experiments` makes those of the committed trials (--trials 10 --seed 0); or add "
                                "--labelled-only (dataset scenes only)")
        if args.clear:
            raise UserError("--clear runs on primitive scenes (use --objects primitives)")
    elif args.objects == "primitives":
        objects = PRIMITIVES
    elif args.objects == "graspable":
        objects = PRIMITIVES[:-2]
    else:
        try:
            objects = tuple(primitive(n.strip()) for n in args.objects.split(","))
        except KeyError as e:
            raise UserError(f"--objects {args.objects!r}: {e.args[0]}") from None
    report: dict = {"method": args.method, "model": paths.relative(args.model) if args.model else None,
                    "objects": args.objects, "seed": args.seed, "ik": args.ik,
                    "calibration_error": args.calibration_error, "hold_s": args.hold, "open_to": args.open_to,
                    "clearance": args.clearance,
                    "protocol": "Jiang 2011 §VII-B: pregrasp 0.10 m, straight approach, close, lift 0.20 m, hold; "
                                + ("novel objects: dataset test scenes with physics labels, then fresh drops, "
                                   "physics-labelled in the trial camera's frame where data/trials/drop_labels holds "
                                   "their record" if args.objects == "test"
                                   else "labels: geometric antipodal rectangles of the primitives")}
    with native_stdout_to_stderr():
        _experiment(args, setup, objects, report)
    json.dump(report, sys.stdout, sort_keys=True)
    sys.stdout.write("\n")
    return 0


def _experiment(args: argparse.Namespace, setup: Setup, objects: tuple[Primitive, ...], report: dict) -> None:
    """Run the trials or clearing scenes the arguments ask for; fill ``report``."""
    if args.clear:
        outs = []
        for k in range(args.trials):
            outs.append(clear_table(clearing_spec(args.clear, args.seed * 1000 + k), args.method, setup,
                                    detector=args.detector))
        report["clearing"] = {
            "n_objects": args.clear, "scenes": len(outs),
            "grasp_success": round(metrics.rate([a.held for o in outs for a in o.attempts]), 4),
            "percent_cleared": round(float(np.mean([o.percent_cleared for o in outs])), 2),
            "attempts": sum(len(o.attempts) for o in outs),
            "failures": dict(sorted(Counter(a.failure for o in outs for a in o.attempts if a.failure).items())),
            "per_scene": [{"objects": [q.name for q in clearing_spec(args.clear, args.seed * 1000 + k).objects],
                           "cleared": o.cleared, "attempts": len(o.attempts)} for k, o in enumerate(outs)],
        }
        if args.rows:
            report["rows"] = [[a.to_dict() for a in o.attempts] for o in outs]
    else:
        if args.objects == "test":
            specs = novel_object_specs(args.trials, args.seed)
            if args.labelled_only:
                specs = [q for q in specs if isinstance(q, DatasetScene)]
            report["labelled_dataset_scenes"] = sum(isinstance(q, DatasetScene) for q in specs)
            report["dataset_scenes"] = sorted(q.name for q in specs if isinstance(q, DatasetScene))
            report["catalogue_drops"] = len(drop_labels.drops(specs))
            report["labelled_drops"] = report["catalogue_drops"] - len(drop_labels.unlabelled(specs))
        else:
            specs = single_object_specs(objects, args.trials, args.seed)
        outs, skipped = [], Counter()
        for spec in specs:
            try:
                outs.append(run_trial(spec, args.method, setup, detector=args.detector))
            except FileNotFoundError as e:  # a dataset scene removed while the experiment ran (a rebuild)
                print(f"skipped: {e}", file=sys.stderr)
                skipped["dataset scene missing"] += 1
        report["skipped"] = dict(sorted(skipped.items()))
        report.update(summarise(outs))
        if args.rows:
            report["rows"] = [o.to_dict() for o in outs]


# -- notebook helpers --------------------------------------------------------------------------------------------


class Snapshots:
    """A trial observer that renders the scene from a side "witness" camera at every stage change (the strip of
    Jiang 2011 Figs. 7–8): ``images`` ``[(stage, t, rgb uint8 H×W×3), …]``. The witness camera is not the robot's
    camera and plays no part in the trial."""

    def __init__(self, eye=(0.28, -0.42, 0.34), target=(-0.08, 0.0, 0.10), width: int = 320, height: int = 240,
                 fov_y: float = 45.0):
        from ..camera import Intrinsics
        from .render import Camera
        from .render import look_at as gl_look_at

        T = gl_look_at(np.asarray(eye, float), np.asarray(target, float))
        self.camera = Camera(Intrinsics.from_fov(width, height, fov_y), T)
        self.images: list[tuple[str, float, np.ndarray]] = []
        self._stage = None

    def __call__(self, scene: Scene, stage: str, t: float) -> None:
        if stage == self._stage:
            return
        from .render import render

        self._stage = stage
        rgb, _, _ = render(scene.world.client, self.camera, scene.lighting)
        self.images.append((stage, round(t, 2), rgb))


def first_trials(report: dict, n: int) -> dict:
    """:func:`summarise` of the rows of a single-object report whose trial index (``seed % 1000``) is below ``n``:
    the same scenes as a run made with ``--trials n`` and the same ``--seed``."""
    return summarise([TrialOutcome.from_dict(r) for r in report["rows"] if r["seed"] % 1000 < n])


def load_report(name: str) -> dict | None:
    """A committed ``trials`` report ``data/trials/<name>.json``, or ``None`` if it has not been made."""
    path = paths.DATA / "trials" / f"{name}.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _pct(x) -> str:
    return "  –  " if x is None else f"{100 * x:5.1f}"


def stage_table(reports: dict[str, dict], key: str = "per_object") -> str:
    """Jiang Table II's layout for one or more reports: a row per object (or category, ``key="per_category"``),
    for each method the prediction / reaching / grasp-and-hold success rates (%), then the totals."""
    methods = list(reports)
    rows = sorted({k for r in reports.values() for k in r[key]})
    width = max(len(k) for k in rows + ["Total"]) + 2
    cw = 27
    lines = [" " * width + "".join(f"{m[:cw - 2]:^{cw}}" for m in methods),
             f"{'object':<{width}}" + "".join(f"{' pred reach  hold     n':<{cw}}" for _ in methods)]
    for k in rows + ["Total"]:
        cells = []
        for m in methods:
            r = reports[m] if k == "Total" else reports[m][key].get(k)
            if r is None:
                cells.append(" " * cw)
                continue
            cells.append(f"{_pct(r['prediction_correct'])} {_pct(r['reaching_success'])} "
                         f"{_pct(r['grasp_hold_success'])} {r['trials']:5d}".ljust(cw))
        lines.append(f"{k:<{width}}" + "".join(cells))
    return "\n".join(lines)
