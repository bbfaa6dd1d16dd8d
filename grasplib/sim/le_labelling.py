"""``python -m grasplib le-labels``: physics labels of Le 2010's contact candidates, for the hand each is for.

Le, Kamm, Kara, Ng 2010 rank contact candidates — pairs for a parallel-jaw hand, triples for a three-finger hand —
graded Bad / Good / Very Good (0 / 1 / 2). Here each candidate is graded the way the simulated dataset grades its
rectangles (:mod:`grasplib.sim.labelling`), with the hand it is for, on the dataset's own scenes (``data/sim``):

1. The scene is re-rendered from its record (deterministic: same frame, same sensor noise) and Le's pairs and
   triples are generated on that frame (:mod:`grasplib.le2010_candidates`, its default configuration).
2. A fixed subset of each is kept (:class:`LabelPlan`: 40 pairs and 40 triples a scene by default), stratified
   so that it spans the object: the candidates' centres (a pair's midpoint, a triple's centroid) are ordered
   along their principal axis, cut into as many equal-count strata as candidates wanted, and one is drawn from
   each stratum with the scene's generator (:func:`stratified`).
3. A **pair** goes through its equivalent image rectangle to the dataset labeller itself
   (:class:`grasplib.sim.labelling.Labeller`: pose from the ideal depth, free-floating box gripper, its
   perturbations, early stop, confirmation of a provisional Good). A **triple**'s contacts are deprojected with
   the frame's ideal depth (the depth the labeller lifts rectangles with; the smallest reading within the
   candidates' ``contact_window_px``, as Le's contacts take theirs) and ``K``, moved into the world, turned into
   a hand pose by :func:`grasplib.sim.three_finger_plan.contacts_to_pose` (approach hint: the camera's view
   direction), moved past the contacts (:func:`~grasplib.sim.three_finger_plan.hand_grasp`: ``grasp_depth`` as
   the labeller moves its gripper, or halfway down to the table when that is deeper and the palm stays short of
   the contacts; the straight fingers' tips kept above the table), and executed by
   :func:`grasplib.sim.three_finger.execute_grasp` on the object under the contacts, in a world rebuilt from
   the same scene (:func:`grasplib.sim.scene.build`; one world per hand, so neither hand is in the other's
   trials). Its trials take the record's trial settings (lift, shake, hold, held height,
   perturbations) except the hand's own closing time, and the same protocol
   (:func:`~grasplib.sim.labelling.graded_tries`): up to ``max_tries`` tries with the labeller's early stop
   (:func:`~grasplib.sim.labelling.decided`), graded by :func:`~grasplib.sim.labelling.grade`, a provisional Good
   confirmed by ``confirm_tries`` more tries.
   Candidates the hand cannot take (no depth at a contact, no object under the contacts, ``contacts_to_pose``
   refuses them) are graded 0 with their reason and no tries.

One gzipped JSON file per scene, ``data/le2010/labels/<scene>.json.gz``, written atomically (the three-finger
hand's labels with the hand's spec, :func:`~grasplib.sim.scene_label_files.hand_spec`): a scene whose file
holds every asked hand is skipped (an interrupted run resumes), one that lacks a hand gets it added (the files and
their run: :mod:`grasplib.sim.scene_label_files`, shared with Saxena 2008's labels). Everything is deterministic
for a plan: candidate ``i`` of a hand has its own generator, independent of order and worker.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from .. import le2010_candidates as le
from .. import paths
from ..features import le as le_features
from ..le2010_candidates import stratified
from .scene_label_files import SceneLabelFiles, hand_spec

OUT = paths.DATA / "le2010" / "labels"
FORMAT = 1
HANDS = tuple(le.FINGERS)  # "parallel", "three-finger": the order seeds their subsets
_TRIPLE_STREAM = 1 << 30  # triples' perturbation streams start here, apart from the pairs'


@dataclass(frozen=True)
class LabelPlan:
    """What a run labels: ``pairs`` and ``triples`` per scene (the stratified subset), ``seed`` mixed with each
    scene's noise seed; ``max_tries`` caps the record's tries for a quick run (then Good needs at most that many
    successes and no confirmation follows), ``None`` keeps the dataset's protocol."""

    seed: int = 0
    pairs: int = 40
    triples: int = 40
    max_tries: int | None = None


@dataclass(frozen=True)
class HandLabels:
    """One hand's labels of a scene: ``contacts`` ``(N, F, 2)`` pixels ``(x, y)`` (F = 2 pairs, 3 triples
    ``(a, b, lone)``), ``grades`` ``(N,)`` 0/1/2, ``successes`` and ``tries`` ``(N,)``, ``reasons`` (N,)."""

    contacts: np.ndarray
    grades: np.ndarray
    successes: np.ndarray
    tries: np.ndarray
    reasons: list[str]


@dataclass(frozen=True)
class SceneLabels:
    """A scene's labels for a detector's training, without its images: the dataset record's ``name``, ``kind``,
    ``index`` and ``split``, and ``hands`` (:data:`HANDS` → :class:`HandLabels`). Re-render the frame with
    :func:`grasplib.sim.dataset.record_frame` on the record of the same name."""

    name: str
    kind: str
    index: int
    split: str
    hands: dict


def trial_config(record: dict, plan: LabelPlan):
    """The record's :class:`~grasplib.sim.labelling.GripperTrialConfig`, its tries capped by the plan."""
    from . import labelling as lab

    trial = lab.GripperTrialConfig(**record["config"]["trial"])
    if plan.max_tries is not None:
        trial = replace(trial, max_tries=plan.max_tries, good_successes=min(trial.good_successes, plan.max_tries),
                        confirm_tries=0)
    return trial


def hand_trial_config(trial):
    """The three-finger trial with the parallel trial's settings where both have them, but its closing time."""
    from . import three_finger as tf

    shared = {f.name for f in fields(tf.HandTrialConfig)} - {"close_time"}
    return tf.HandTrialConfig(**{k: v for k, v in asdict(trial).items() if k in shared})


# ------------------------------------------------------------------------------------------------------ labelling
def _entry(contacts: np.ndarray, le_index: int, successes: int, tries: int, grade: int, reason: str) -> dict:
    return {"contacts": np.rint(contacts).astype(int).tolist(), "le_index": int(le_index), "grade": int(grade),
            "successes": int(successes), "tries": int(tries), "reason": reason}


def label_pairs(frame, world, bodies, cands, chosen, seed: int, trial) -> tuple[list[dict], int]:
    """Grade the chosen pairs through their rectangles with the dataset's labeller; returns entries and trials."""
    from . import labelling as lab

    labeller = lab.Labeller(world, bodies, frame.meta["camera"], frame.meta["ideal_depth"], trial)
    executed = le.executed_params(cands, frame.K.fx)
    out = []
    for i in chosen:
        c = labeller.label({"rect": executed[i].tolist()}, seed, int(i))
        c = labeller.confirm(c, seed, int(i))
        names = [lab.REASONS[r] for r in c["reasons"]]
        reason = "no_depth" if not c["outcomes"] else lab.commonest_failure(c["outcomes"], names)
        out.append(_entry(cands.contacts[i], i, sum(c["outcomes"]), len(c["outcomes"]), c["grade"], reason))
    return out, labeller.trials_run


def label_triples(frame, world, bodies, cands, chosen, seed: int, trial) -> tuple[list[dict], int]:
    """Grade the chosen triples with the three-finger hand (module docstring, step 3); returns entries and
    trials."""
    from . import labelling as lab
    from . import three_finger as tf
    from . import three_finger_plan as tp

    camera, cfg = frame.meta["camera"], le.DEFAULT
    near = le_features.nearest_depth_map(np.asarray(frame.meta["ideal_depth"], float), cfg.contact_window_px)
    T = camera.T_world_cam
    hint = T[:3, :3] @ np.array([0.0, 0.0, 1.0])  # the camera looks along its +z
    config = hand_trial_config(trial)
    hand = tf.Hand(world.client)
    state = world.client.saveState()
    out, trials = [], 0
    for i in chosen:
        xy = cands.contacts[i]
        P = le_features.contact_points(near, frame.K, xy)
        obj = tp.triple_object(frame.object_ids, xy, cfg.contact_window_px)
        if not np.all(np.isfinite(P)):
            out.append(_entry(xy, i, 0, 0, 0, "no_depth"))
            continue
        if obj == 0:
            out.append(_entry(xy, i, 0, 0, 0, "no_object"))
            continue
        try:
            g = tp.hand_grasp(P @ T[:3, :3].T + T[:3, 3], hint, trial.grasp_depth, trial.table_clearance,
                              world.config.table_top)
        except ValueError as e:
            out.append(_entry(xy, i, 0, 0, 0, f"unreachable: {e}"))
            continue
        rng = np.random.default_rng([seed, _TRIPLE_STREAM + int(i)])

        def attempt(body=bodies[obj - 1], g=g, rng=rng) -> tuple[bool, str]:
            world.client.restoreState(state)
            return tf.execute_grasp(world, body, g.pose, g.spread, config, hand=hand, rng=rng)

        outcomes, reasons, grade = lab.graded_tries(attempt, trial)
        trials += len(outcomes)
        out.append(_entry(xy, i, sum(outcomes), len(outcomes), grade, lab.commonest_failure(outcomes, reasons)))
    world.client.restoreState(state)
    return out, trials


def label_scene(record: dict, plan: LabelPlan = LabelPlan(), hands=HANDS) -> dict:
    """Le's candidates of one dataset scene record, graded by physics with each of ``hands``; returns the JSON-able
    labels (deterministic in the record and the plan)."""
    from . import labelling as lab
    from . import objects as objs
    from . import scene as sc

    catalogue = objs.load_catalogue()
    spec = sc.SceneSpec.from_dict(record["scene"])
    frame, world, bodies = sc.render_frame(spec, catalogue)
    seed, trial = lab.labelling_seed(plan.seed, record), trial_config(record, plan)
    contacts = le.contact_points(frame)
    out = {"format": FORMAT, "name": record["name"], "kind": record["kind"], "index": record["index"],
           "split": record["split"], "plan": asdict(plan), "trial": asdict(trial),
           "hand_trial": asdict(hand_trial_config(trial)), "candidate_config": asdict(le.DEFAULT),
           "contacts": contacts.meta, "hands": {}}
    try:
        for hand in hands:
            if hand == "parallel":
                cands, n = le.pairs(frame, contacts=contacts), plan.pairs
            else:
                cands, n = le.triples(frame, contacts=contacts), plan.triples
            chosen = stratified(le.centres(cands), n, np.random.default_rng([seed, HANDS.index(hand)]))
            if hand == "parallel":
                labels, trials = label_pairs(frame, world, bodies, cands, chosen, seed, trial)
            else:
                world.close()  # the three-finger hand gets a world of its own, rebuilt from the scene
                world, bodies = sc.build(spec, catalogue, background=False)
                labels, trials = label_triples(frame, world, bodies, cands, chosen, seed, trial)
            out["hands"][hand] = {"valid": int(cands.meta["valid"]), "generated": len(cands), "trials": trials,
                                  "labels": labels}
            if hand_spec(hand) is not None:
                out["hands"][hand]["hand"] = hand_spec(hand)
    finally:
        world.close()
    return out


# ------------------------------------------------------------------------------------------------------- files
FILES = SceneLabelFiles(label_scene, LabelPlan, FORMAT, HANDS, called="Le 2010", command="le-labels",
                        plan_flags=(("pairs", "pairs per scene (stratified subset)"),
                                    ("triples", "triples per scene (stratified subset)")),
                        out_help="data/le2010/labels")
decode = FILES.decode  # a labels file; ``ValueError`` naming it when it is unreadable or not one of ours


def run_labels(records: list[dict], plan: LabelPlan = LabelPlan(), hands=HANDS, out: Path | None = None,
               jobs: int = 1, progress: bool = False) -> dict:
    """Label ``records`` (dataset scene records) into ``out`` (default :data:`OUT`), skipping the scenes whose
    file holds every one of ``hands``; ``jobs`` local processes. Returns counts
    (:meth:`~grasplib.sim.scene_label_files.SceneLabelFiles.run_labels`)."""
    return FILES.run_labels(records, plan, tuple(hands), OUT if out is None else out, jobs, progress)


def load_labels(kind: str | None = "single", out: Path | None = None) -> list[SceneLabels]:
    """Every labelled scene under ``out`` (default :data:`OUT`), sorted by name, optionally of one ``kind``.
    Raises ``ValueError`` naming a corrupt file."""
    result = []
    for f in sorted(Path(OUT if out is None else out).glob("*.json.gz")):
        d = decode(f)
        if kind is not None and d["kind"] != kind:
            continue
        hands = {hand: hand_labels(hand, h) for hand, h in d["hands"].items()}
        result.append(SceneLabels(d["name"], d["kind"], int(d["index"]), d["split"], hands))
    return result


def hand_labels(hand: str, entry: dict) -> HandLabels:
    """One hand's part of a labels file (``entry``: its ``labels`` list) as arrays; a scene without candidates
    gives empty ones."""
    labels = entry["labels"]
    return HandLabels(
        contacts=np.array([c["contacts"] for c in labels], np.int64).reshape(-1, le.FINGERS[hand], 2),
        grades=np.array([c["grade"] for c in labels], np.int64),
        successes=np.array([c["successes"] for c in labels], np.int64),
        tries=np.array([c["tries"] for c in labels], np.int64), reasons=[c["reason"] for c in labels])


def scene_labels(scene: str, hand: str, out: Path | None = None) -> HandLabels | None:
    """``hand``'s labels of ``scene`` under ``out`` (default :data:`OUT`), or ``None`` when the scene has no file
    or no labels for that hand. Raises ``ValueError`` naming a corrupt file."""
    found = FILES.hand_entry(OUT if out is None else out, scene, hand)
    return None if found is None else hand_labels(hand, found[0])


# ------------------------------------------------------------------------------------------------------------ CLI
add_arguments = FILES.add_arguments


def run(args: argparse.Namespace) -> int:
    return FILES.run(args, OUT)
