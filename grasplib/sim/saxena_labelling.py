"""``python -m grasplib saxena-labels``: physics labels of Saxena 2008's gripper configurations, for both hands.

Saxena, Wong, Ng 2008 learn ``P(y | α, R)`` from configurations α labelled good or bad. Here each configuration is
graded the way the simulated dataset grades its rectangles (:mod:`grasplib.sim.labelling`) and Le's candidates
(:mod:`grasplib.sim.le_labelling`) are graded, with the free-floating hand it is for, on the dataset's own scenes
(``data/sim``):

1. The scene is re-rendered from its record (deterministic: same frame, same sensor noise). Hand-centre seed
   points are taken on the objects' seen surface: the pixels of the frame's ``object_ids`` with an ideal depth,
   ordered along their principal axis and cut into ``points`` equal-count strata, one drawn per stratum
   (:func:`grasplib.le2010_candidates.stratified`), deprojected with the ideal depth (:func:`seed_points`).
2. About each point ``per_point`` feasible configurations are drawn by
   :func:`grasplib.saxena2008_sampling.sample_configurations` (its default :class:`SamplingConfig`) with the
   scene's true table plane (:func:`~grasplib.saxena2008_sampling.pose_table_plane`: the camera pose and the
   world's table top): the hand centre and every fingertip ``table_clearance`` above the table
   (:func:`~grasplib.saxena2008_sampling.feasible`); a point where the sampler's rounds find fewer keeps fewer,
   and the file counts those points (``short_points``). Default plan: 10 points × 3 configurations a scene and
   hand. They are kept in the file in the camera frame, rounded (0.1 µm, 1e-9 of a unit vector) before they are
   executed, so that the stored configurations are the executed ones.
3. Each is executed in the world frame (``camera.T_world_cam``). The **parallel jaw**: the box gripper of
   :class:`~grasplib.sim.labelling.Gripper` with its TCP ``tcp_from_tip`` back from the hand centre along the
   approach (the centre is at the fingertips), by :func:`~grasplib.sim.labelling.run_gripper_trial`, each try
   perturbed by :func:`~grasplib.sim.labelling.perturb`. The **three-finger hand**
   (:class:`~grasplib.sim.three_finger.Hand`, in a world rebuilt from the scene so that neither hand is in the
   other's trials): the palm placed by :func:`grasplib.sim.three_finger_plan.centre_pose` so that the fingertips,
   closed to the configuration's opening, are at the centre, by :func:`~grasplib.sim.three_finger.execute_grasp`
   on the object under the seed point (perturbed there). Trials take the record's trial settings
   (:func:`grasplib.sim.le_labelling.trial_config`, the hand's own closing time; not its ``grasp_depth`` and
   ``table_clearance``, which lift rectangles: a configuration says itself how deep it goes) and the protocol
   (:func:`grasplib.sim.labelling.graded_tries`: up to ``max_tries`` with early stop, graded, a provisional Good
   confirmed by ``confirm_tries`` more). Side approaches are real approaches: a configuration whose fingers
   would still end below the table top (the parallel fingers' end faces, wider than their tips; the three-finger
   hand's straight fingertip spheres, the deepest a closing passes through — a guard behind the sampler's
   feasibility), whose unperturbed pregrasp pose touches anything, or that the three-finger hand cannot take
   (``unreachable``; no object under the seed point: ``no_object``) is graded 0 with that reason and no tries.

One gzipped JSON file per scene, ``data/saxena2008/labels/<scene>.json.gz`` (:data:`FORMAT`), written atomically:
the record's ``name``, ``kind``, ``index`` and ``split``, the ``plan``, ``trial``, ``hand_trial`` and ``sampling``
settings, ``down`` (camera frame) and ``table_offset`` (m, the table plane ``down · p = table_offset``), and per
hand its ``trials``, ``hand`` (the three-finger hand's spec, :func:`~grasplib.sim.scene_label_files.hand_spec`),
``draws`` (configurations drawn, feasible or not), ``short_points`` (seed points with fewer than ``per_point``
feasible configurations) and ``labels``, one per feasible configuration: its seed
``pixel`` ``(x, y)``, ``centre``, ``approach``, ``closing`` (camera frame), ``opening``, ``spread``, ``grade``,
``successes``, ``tries`` and ``reason``. A scene whose file holds every asked hand is skipped (an interrupted run
resumes), one that lacks a hand gets it added (the files and their run: :mod:`grasplib.sim.scene_label_files`,
shared with Le 2010's labels). Everything is deterministic for a plan: the points come from
``default_rng([s, 0])``, hand ``h``'s configurations from ``default_rng([s, 1, h])`` and configuration ``i``'s
perturbations from ``default_rng([s, stream_h + i])`` (``s`` the scene's seed), independent of order and worker.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import paths
from ..camera import deproject
from ..features import saxena
from ..le2010_candidates import stratified
from ..saxena2008_sampling import SamplingConfig, pose_table_plane, sample_configurations
from .le_labelling import hand_trial_config, trial_config
from .scene_label_files import SceneLabelFiles, hand_spec

OUT = paths.DATA / "saxena2008" / "labels"
FORMAT = 2  # 2: feasible configurations only (the table plane given to the sampler), draws and short points
HANDS = saxena.HANDS  # "parallel", "three-finger": the order seeds their configurations
SAMPLING = SamplingConfig()
STREAMS = {"parallel": 0, "three-finger": 1 << 30}  # the hands' perturbation streams start here
NO_TRIES = ("below_table", "pregrasp_collision", "no_object", "unreachable")  # reasons graded 0 untried


@dataclass(frozen=True)
class LabelPlan:
    """What a run labels: ``points`` seed points a scene and ``per_point`` configurations about each, per hand;
    ``seed`` mixed with each scene's noise seed; ``max_tries`` caps the record's tries for a quick run (then Good
    needs at most that many successes and no confirmation follows), ``None`` keeps the dataset's protocol."""

    seed: int = 0
    points: int = 10
    per_point: int = 3
    max_tries: int | None = None


@dataclass(frozen=True)
class HandLabels:
    """One hand's labels of a scene: ``configurations`` (a :class:`~grasplib.features.saxena.Configuration`,
    camera frame), ``pixels`` ``(N, 2)`` int64 the seed pixel ``(x, y)`` of each, ``grades`` ``(N,)`` 0/1/2,
    ``successes`` and ``tries`` ``(N,)``, ``reasons`` (N,)."""

    configurations: saxena.Configuration
    pixels: np.ndarray
    grades: np.ndarray
    successes: np.ndarray
    tries: np.ndarray
    reasons: list[str]


@dataclass(frozen=True)
class SceneLabels:
    """A scene's labels without its images: the dataset record's ``name``, ``kind``, ``index`` and ``split``,
    ``down`` ``(3,)`` the direction into the table in the camera frame and ``table_offset`` (m) the table's
    offset along it, and ``hands`` (:data:`HANDS` → :class:`HandLabels`). Re-render the frame with
    :func:`grasplib.sim.dataset.record_frame`."""

    name: str
    kind: str
    index: int
    split: str
    down: np.ndarray
    table_offset: float
    hands: dict


# ------------------------------------------------------------------------------------------------ configurations
def seed_points(frame, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` hand-centre seed points on the objects' seen surface of a rendered ``frame`` (module docstring, step
    1): their pixels ``(n, 2)`` int64 ``(x, y)`` and camera-frame points ``(n, 3)`` from ``meta["ideal_depth"]``;
    fewer when fewer pixels show an object."""
    z = np.asarray(frame.meta["ideal_depth"], float)
    rows, cols = np.nonzero((frame.object_ids > 0) & np.isfinite(z) & (z > 0))
    xy = np.column_stack([cols, rows]).astype(np.int64)
    xy = xy[stratified(xy.astype(float), n, rng)]
    return xy, deproject(xy[:, 0], xy[:, 1], z[xy[:, 1], xy[:, 0]], frame.K)


def rounded(configs: saxena.Configuration) -> saxena.Configuration:
    """The configurations as the labels file holds them: lengths to 0.1 µm, directions and spreads to 1e-9."""
    r = np.round
    return saxena.Configuration(r(configs.centre, 7), r(configs.approach, 9), r(configs.closing, 9),
                                r(configs.opening, 7), r(configs.spread, 9), configs.hand)


def _finger_ends(configs: saxena.Configuration, gripper) -> np.ndarray:
    """The corners ``(N, 8, 3)`` of the parallel fingers' end faces (``gripper``: a ``GripperConfig``)."""
    out = []
    for s in (-1.0, 1.0):
        for k in (0.0, 1.0):
            for j in (-1.0, 1.0):
                out.append(configs.centre + s * (configs.opening[:, None] / 2 + k * gripper.finger_thickness)
                           * configs.closing + j * gripper.jaw / 2 * configs.plate)
    return np.stack(out, axis=1)


def _entry(successes: int, tries: int, grade: int, reason: str) -> dict:
    return {"grade": int(grade), "successes": int(successes), "tries": int(tries), "reason": reason}


def _untried(reason: str) -> dict:
    return _entry(0, 0, 0, reason)


def label_parallel(world, bodies: list[int], configs: saxena.Configuration, seed: int, trial
                   ) -> tuple[list[dict], int]:
    """Grade parallel-jaw ``configs`` (world frame) in ``world`` holding ``bodies`` (module docstring, step 3);
    returns one entry (``grade``, ``successes``, ``tries``, ``reason``) per configuration and the trials run."""
    from . import labelling as lab

    c = world.client
    gripper = lab.Gripper(world)
    gripper.park()
    state = c.saveState()
    low = _finger_ends(configs, gripper.config)[:, :, 2].min(axis=1)
    out, trials = [], 0
    for i in range(len(configs)):
        R, a = configs.rotation[i], configs.approach[i]
        base = lab.Grasp(configs.centre[i] - a * gripper.config.tcp_from_tip, R, float(configs.opening[i]))
        if low[i] < world.config.table_top:
            out.append(_untried("below_table"))
            continue
        c.restoreState(state)
        gripper.place(base.position - a * trial.pregrasp, R, base.opening)
        c.performCollisionDetection()
        if c.getContactPoints(bodyA=gripper.body):
            out.append(_untried("pregrasp_collision"))
            continue
        rng = np.random.default_rng([seed, STREAMS["parallel"] + i])

        def attempt(base=base, rng=rng) -> tuple[bool, str]:
            g = lab.perturb(base, rng, trial)
            c.restoreState(state)
            ok, why, _ = lab.run_gripper_trial(world, gripper, bodies, g, trial)
            return ok, why

        outcomes, reasons, grade = lab.graded_tries(attempt, trial)
        trials += len(outcomes)
        out.append(_entry(sum(outcomes), len(outcomes), grade, lab.commonest_failure(outcomes, reasons)))
    c.restoreState(state)
    return out, trials


def label_three_finger(world, bodies: list[int], configs: saxena.Configuration, objects: np.ndarray, seed: int,
                       trial) -> tuple[list[dict], int]:
    """Grade three-finger ``configs`` (world frame) in ``world``, configuration ``i`` on ``bodies[objects[i]]``
    (``objects`` ``(N,)``, −1: no object); returns entries and the trials run, as :func:`label_parallel`."""
    from . import labelling as lab
    from . import three_finger as tf
    from . import three_finger_plan as tp

    c, config = world.client, hand_trial_config(trial)
    hand = tf.Hand(c)
    geometry = hand.hand
    state = c.saveState()
    out, trials = [], 0
    for i in range(len(configs)):
        if objects[i] < 0:
            out.append(_untried("no_object"))
            continue
        spread = float(configs.spread[i])
        try:
            pose, _ = tp.centre_pose(configs.centre[i], configs.rotation[i], float(configs.opening[i]), spread,
                                     geometry)
        except ValueError as e:
            out.append(_untried(f"unreachable: {e}"))
            continue
        tips = pose.position + geometry.straight_tips(spread) @ pose.rotation.T
        if np.min(tips[:, 2]) - geometry.finger_radius < world.config.table_top:
            out.append(_untried("below_table"))
            continue
        c.restoreState(state)
        hand.place(pose.moved(-pose.approach * config.pregrasp), spread)
        c.performCollisionDetection()
        if c.getContactPoints(bodyA=hand.body):
            out.append(_untried("pregrasp_collision"))
            continue
        rng = np.random.default_rng([seed, STREAMS["three-finger"] + i])
        body = bodies[int(objects[i])]

        def attempt(pose=pose, spread=spread, body=body, rng=rng) -> tuple[bool, str]:
            c.restoreState(state)
            return tf.execute_grasp(world, body, pose, spread, config, hand=hand, rng=rng)

        outcomes, reasons, grade = lab.graded_tries(attempt, trial)
        trials += len(outcomes)
        out.append(_entry(sum(outcomes), len(outcomes), grade, lab.commonest_failure(outcomes, reasons)))
    c.restoreState(state)
    return out, trials


def label_scene(record: dict, plan: LabelPlan = LabelPlan(), hands=HANDS) -> dict:
    """Saxena configurations about seed points of one dataset scene record, graded by physics with each of
    ``hands``; returns the JSON-able labels (deterministic in the record and the plan)."""
    from . import labelling as lab
    from . import objects as objs
    from . import scene as sc

    catalogue = objs.load_catalogue()
    spec = sc.SceneSpec.from_dict(record["scene"])
    frame, world, bodies = sc.render_frame(spec, catalogue)
    seed, trial = lab.labelling_seed(plan.seed, record), trial_config(record, plan)
    T = frame.meta["camera"].T_world_cam
    down, offset = pose_table_plane(T, world.config.table_top, f"scene {record['name']!r}: its camera pose")
    pixels, points = seed_points(frame, plan.points, np.random.default_rng([seed, 0]))
    under = frame.object_ids[pixels[:, 1], pixels[:, 0]].astype(np.int64) - 1  # each seed point's object
    out = {"format": FORMAT, "name": record["name"], "kind": record["kind"], "index": record["index"],
           "split": record["split"], "plan": asdict(plan), "trial": asdict(trial),
           "hand_trial": asdict(hand_trial_config(trial)), "sampling": asdict(SAMPLING),
           "down": np.round(down, 9).tolist(), "table_offset": round(offset, 9), "hands": {}}
    try:
        for h, hand in enumerate(HANDS):
            if hand not in hands:
                continue
            sampled = sample_configurations(points, down, plan.per_point, hand, np.random.default_rng([seed, 1, h]),
                                            SAMPLING, table_offset=offset)
            configs, point = rounded(sampled.configurations), sampled.point
            in_world = configs.transformed(T)
            if hand == "parallel":
                entries, trials = label_parallel(world, bodies, in_world, seed, trial)
            else:
                world.close()  # the three-finger hand gets a world of its own, rebuilt from the scene
                world, bodies = sc.build(spec, catalogue, background=False)
                entries, trials = label_three_finger(world, bodies, in_world, under[point], seed, trial)
            labels = []
            for k, e in enumerate(entries):
                labels.append({"pixel": pixels[point[k]].tolist(), "centre": configs.centre[k].tolist(),
                               "approach": configs.approach[k].tolist(), "closing": configs.closing[k].tolist(),
                               "opening": float(configs.opening[k]), "spread": float(configs.spread[k]), **e})
            out["hands"][hand] = {"trials": trials, "draws": int(sampled.draws.sum()),
                                  "short_points": sampled.short, "labels": labels}
            if hand_spec(hand) is not None:
                out["hands"][hand]["hand"] = hand_spec(hand)
    finally:
        world.close()
    return out


# ------------------------------------------------------------------------------------------------------- files
FILES = SceneLabelFiles(label_scene, LabelPlan, FORMAT, HANDS, called="Saxena 2008", command="saxena-labels",
                        plan_flags=(("points", "hand-centre seed points per scene"),
                                    ("per_point", "configurations per seed point")),
                        out_help="data/saxena2008/labels")
decode = FILES.decode  # a labels file; ``ValueError`` naming it when it is unreadable or not one of ours


def run_labels(records: list[dict], plan: LabelPlan = LabelPlan(), hands=HANDS, out: Path | None = None,
               jobs: int = 1, progress: bool = False) -> dict:
    """Label ``records`` (dataset scene records) into ``out`` (default :data:`OUT`), skipping the scenes whose
    file holds every one of ``hands``; ``jobs`` local processes. Returns counts
    (:meth:`~grasplib.sim.scene_label_files.SceneLabelFiles.run_labels`)."""
    return FILES.run_labels(records, plan, tuple(hands), OUT if out is None else out, jobs, progress)


def hand_labels(hand: str, entry: dict, where: str = "labels") -> HandLabels:
    """One hand's part of a labels file (``entry``: its ``labels`` list) as arrays; ``ValueError`` naming
    ``where`` when a configuration is malformed."""
    labels = entry["labels"]
    col = lambda k, shape: np.array([c[k] for c in labels], float).reshape(shape)  # noqa: E731
    try:
        configs = saxena.Configuration(col("centre", (-1, 3)), col("approach", (-1, 3)), col("closing", (-1, 3)),
                                       col("opening", (-1,)), col("spread", (-1,)), hand)
    except (KeyError, ValueError) as e:
        raise ValueError(f"{where}: the {hand} configurations are malformed ({e})") from e
    return HandLabels(configs, np.array([c["pixel"] for c in labels], np.int64).reshape(-1, 2),
                      grades=np.array([c["grade"] for c in labels], np.int64),
                      successes=np.array([c["successes"] for c in labels], np.int64),
                      tries=np.array([c["tries"] for c in labels], np.int64), reasons=[c["reason"] for c in labels])


def load_labels(kind: str | None = "single", out: Path | None = None) -> list[SceneLabels]:
    """Every labelled scene under ``out`` (default :data:`OUT`), sorted by name, optionally of one ``kind``.
    Raises ``ValueError`` naming a corrupt file."""
    result = []
    for f in sorted(Path(OUT if out is None else out).glob("*.json.gz")):
        d = decode(f)
        if kind is not None and d["kind"] != kind:
            continue
        where = paths.relative(f)
        hands = {hand: hand_labels(hand, h, where) for hand, h in sorted(d["hands"].items())}
        result.append(SceneLabels(d["name"], d["kind"], int(d["index"]), d["split"], np.array(d["down"], float),
                                  float(d["table_offset"]), hands))
    return result


def scene_labels(scene: str, hand: str, out: Path | None = None) -> HandLabels | None:
    """``hand``'s labels of ``scene`` under ``out`` (default :data:`OUT`), or ``None`` when the scene has no file
    or no labels for that hand. Raises ``ValueError`` naming a corrupt file."""
    found = FILES.hand_entry(OUT if out is None else out, scene, hand)
    return None if found is None else hand_labels(hand, found[0], paths.relative(found[1]))


# ------------------------------------------------------------------------------------------------------------ CLI
add_arguments = FILES.add_arguments


def run(args: argparse.Namespace) -> int:
    return FILES.run(args, OUT)
