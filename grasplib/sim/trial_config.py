"""What a robot trial is configured by and what it records: the trial's durations, distances and success
criteria (:class:`RobotTrialConfig`), everything fixed across an experiment (:class:`Setup`), the failure reasons
(:data:`FAILURES`) and one trial's outcome (:class:`TrialOutcome`, Jiang 2011 Table II's three stages).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ..candidates import CandidateConfig
from . import ik as ikmod
from .render import SensorModel
from .robot import CameraConfig, RobotConfig
from .world import WorldConfig

# Failure reasons, in the order a trial can meet them.
FAILURES = (
    "no_detection",  # the detector returned no rectangle
    "no_depth",  # the rectangle holds no valid depth reading: no 3-D pose
    "no_clearance",  # none of the candidates tried leaves the open hand room on the depth map (or fits the hand)
    "unreachable",  # the grasp or pregrasp pose lies beyond the arm's reach
    "ik_failure",  # IK did not converge on a pose within reach
    "collision_on_approach",  # the robot touched an object (the target or a neighbour) before closing
    "timeout",  # a motion did not reach its goal in the time allowed
    "missed",  # the fingers closed on nothing
    "slipped",  # the object was grasped but fell during the lift or the hold
    "physics_blowup",  # the simulation diverged (non-finite or absurd velocities)
)


@dataclass(frozen=True)
class RobotTrialConfig:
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
    (notebook 09, "How far the fingers open").

    ``clearance`` — check each grasp against the depth map before moving (:mod:`grasplib.clearance`, on the believed
    camera's points, :meth:`grasplib.sim.trial_scene.Scene.cloud`): the opening (``"max"``: from fully open down in
    ``opening_step`` steps to the rectangle's width) and the depth are chosen so that the hand's leading surface,
    grown sideways by ``lateral_margin``, stops ``clearance_margin`` short of every seen point; a grasp whose
    fingertips would then not pass the top of the object between the pads by ``engagement`` (or half a flat object's
    height) is not executed. The robot takes the first clear one of the detector's best ``clearance_candidates``
    rectangles (every detector alike; the oracle's are its labels, best grade first); a trial without one fails as
    ``no_clearance``. The depth map's holes are filled with the nearest surface within ``hole_fill`` px and it is
    median-filtered over ``depth_filter`` px; points less than ``table_band`` m above the table are left out (the
    table itself is kept off by ``min_tcp_height``; the sensor's noise and quantisation put its points up to about 4
    mm above it). Where the sensor returned no depth between the pads (a dark object), the object's top is unknown:
    the grasp is checked on the fingers' paths alone rather than refused as empty (the hand cannot know how tall
    such an object is, and may meet a tall one). A rectangle wider than the hand's largest opening plus
    ``width_allowance`` asks for a grasp the hand cannot make and is not clear either: the dataset's labeller spans
    an object plus ``CandidateConfig.margin`` on each side, so no label is wider than 8 cm + 2 × 12 mm, while a
    detector's size prior can reach beyond it (a martini glass's rim, a dark container seen only in colour). That
    limit comes from the labeller's rule, not from a measurement. A pose the detector gave (``Detections.poses``)
    may approach from any side, so its hand's leading surface is also checked against the table's plane at the grasp
    and at the pregrasp: one that would reach below the table is not clear either.

    All of it was chosen on the labelled scenes of the dataset's *training* objects (the oracle's 135 trials and
    the sim-trained Jiang model's 140), not on the reported trials, whose failures only showed where to look.
    What each setting and each rejected alternative measured there is in one place: notebook 09's section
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




# Trials step the world with 20 solver iterations instead of the labelling's 50: a 30 s hold is 7200 steps.
# bench/bench_trials.py measures both settings: the time per trial and whether the outcomes agree.
TRIAL_WORLD = replace(WorldConfig(), solver_iterations=20)


@dataclass(frozen=True)
class Setup:
    """Everything fixed across the trials of an experiment: world, robot (and the hand on it, ``robot.hand``),
    camera and trial configuration."""

    trial: RobotTrialConfig = RobotTrialConfig()
    robot: RobotConfig = RobotConfig()
    camera: CameraConfig = CameraConfig()
    world: WorldConfig = TRIAL_WORLD
    ik: ikmod.IKConfig = field(default_factory=ikmod.IKConfig)
    sensor: SensorModel | None = field(default_factory=SensorModel)

    def with_hand(self, hand: str) -> Setup:
        """This setup with ``hand`` on the robot (:attr:`grasplib.sim.robot.RobotConfig.hand`)."""
        return self if self.robot.hand == hand else replace(self, robot=replace(self.robot, hand=hand))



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
    ruled out the better ones); ``opening`` m the fingers opened to before the approach (0 if they never did);
    ``approach`` the unit approach direction (world) of the TCP pose the robot went for (empty if it had none:
    nothing detected, no depth, no clearance); ``given_pose`` whether that pose was the detector's own
    (``Detections.poses``) rather than derived from the rectangle; ``detect_ms`` the wall time of the detector's
    ``detect`` on the scene's frame (a measurement, so not part of a trial's equality; 0 in rows written before it
    was recorded).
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
    approach: tuple[float, ...] = ()
    given_pose: bool = False
    detect_ms: float = field(default=0.0, compare=False)

    @classmethod
    def from_dict(cls, d: dict) -> TrialOutcome:
        """The inverse of :meth:`to_dict` (a row of a ``trials --rows`` report; rows written before a field
        existed take its default)."""
        return cls(**{**d, "objects": tuple(d["objects"]), "categories": tuple(d["categories"]),
                      "approach": tuple(d.get("approach", ()))})

    def to_dict(self) -> dict:
        d = asdict(self)
        d["objects"] = list(self.objects)
        d["categories"] = list(self.categories)
        d["width"] = round(self.width, 4)
        d["opening"] = round(self.opening, 4)
        d["sim_time"] = round(self.sim_time, 3)
        d["approach"] = [round(float(v), 4) for v in self.approach]
        d["detect_ms"] = round(self.detect_ms, 2)
        return d

