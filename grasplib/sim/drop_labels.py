"""Physics labels for the novel-object trials' fresh drops (issue #5), so that every trial scene is labelled.

The novel-object trials (:func:`grasplib.sim.trials.novel_object_specs`) take each category's labelled dataset
scenes first and fill up with fresh drops (:class:`~grasplib.sim.trials.CatalogueScene`), which the dataset build
never labelled. This module labels each drop exactly as the dataset labels its scenes — the same candidate rounds
and quota (:func:`grasplib.sim.dataset.label_candidates`), the same free box gripper, grading and confirmation of
Good grades (:mod:`grasplib.sim.labelling`), with the labelling's physics settings — but on the trial's own scene:
the objects where they settled beside the robot, seen by the trial's fixed camera, so that the labels are in the
pixels of the frame the detectors see. The robot is taken out of the world first (the box gripper is the labeller).

One gzipped JSON record per drop under ``data/trials/drop_labels/`` (committed; ``python -m grasplib experiments``
makes the missing ones before the reports, each written atomically when done, so an interrupted pass resumes).
A trial attaches a drop's labels (:func:`attach`) only after checking that its scene is the one labelled — the
objects' settled poses and the camera — and refuses stale labels with the file to remake.
"""

from __future__ import annotations

import gzip
import json
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import paths
from .. import rectangles as rect
from . import dataset as ds
from . import labelling as lab
from .render import Camera
from .world import WorldConfig

if TYPE_CHECKING:  # trials imports this module
    from .trials import CatalogueScene, Scene, Setup

OUT = paths.DATA / "trials" / "drop_labels"
FORMAT = 1
POSE_TOLERANCE = 1e-4  # m: a settled pose that moved more is another scene, and its labels are stale
REMAKE = "delete it and run `python -m grasplib experiments` to remake it"


def name(spec: CatalogueScene) -> str:
    """The record name of a drop: its seed and object ids."""
    return f"drop_{spec.seed}_{'+'.join(spec.object_ids)}"


def path(spec: CatalogueScene) -> Path:
    return OUT / f"{name(spec)}.json.gz"


def drops(specs: list) -> list[CatalogueScene]:
    """The fresh drops (:class:`~grasplib.sim.trials.CatalogueScene`) among trial ``specs``."""
    from .trials import CatalogueScene

    return [q for q in specs if isinstance(q, CatalogueScene)]


def unlabelled(specs: list) -> list[CatalogueScene]:
    """The drops among ``specs`` that have no label record yet."""
    return [q for q in drops(specs) if not path(q).is_file()]


def _scene_state(scene: Scene) -> dict:
    """What identifies a built trial scene: each object's settled pose and the true camera pose."""
    c = scene.world.client
    poses = []
    for o in scene.objects:
        pos, quat = c.getBasePositionAndOrientation(o.body)
        poses.append({"name": o.name, "pos": [round(float(v), 6) for v in pos],
                      "quat": [round(float(v), 6) for v in quat]})
    return {"objects": poses, "T_world_cam": np.round(scene.camera.T_world_cam, 6).tolist()}


def label(spec: CatalogueScene, setup: Setup | None = None, plan: ds.BuildPlan | None = None) -> dict:
    """Build ``spec``'s trial scene, take the robot out, and label the trial camera's frame by physics with the
    dataset's candidate ``plan`` (default :class:`grasplib.sim.dataset.BuildPlan`); returns the JSON-able record
    (deterministic in ``spec``, ``setup`` and ``plan``)."""
    from .trials import Scene, Setup

    setup = Setup() if setup is None else setup
    scene = Scene.build(spec, setup)
    try:
        state = _scene_state(scene)
        c = scene.world.client
        c.removeBody(scene.robot.body)
        c.setPhysicsEngineParameter(numSolverIterations=WorldConfig().solver_iterations)  # the labelling's physics
        cfg = scene.camera.config
        camera = Camera(cfg.K, scene.camera.T_world_cam, cfg.near, cfg.far)
        frame = scene.frame
        labeller = lab.Labeller(scene.world, scene.bodies, camera, frame.meta["ideal_depth"])
        plan = ds.BuildPlan() if plan is None else plan
        candidates, rounds = ds.label_candidates(labeller, frame, spec.seed, plan)
        candidates = [labeller.confirm(q, spec.seed, i) for i, q in enumerate(candidates)]
        visible = [int((frame.object_ids == i + 1).sum()) for i in range(len(scene.objects))]
    finally:
        scene.close()
    pos, neg, ok = ds.quota(candidates, plan, lab.TrialConfig().max_tries)
    return {"format": FORMAT, "name": name(spec), "seed": spec.seed, "object_ids": list(spec.object_ids),
            "objects": [{"name": o["name"], "pixels": v} for o, v in zip(state["objects"], visible, strict=True)],
            "scene": state, "candidates": candidates, "rounds": rounds, "trials": labeller.trials_run,
            "positives": pos, "negatives": neg, "meets_quota": ok, "config": lab.config_dict()}


def load(spec: CatalogueScene) -> dict | None:
    """The label record of drop ``spec``, or ``None`` if it has not been made."""
    f = path(spec)
    if not f.is_file():
        return None
    try:
        record = json.loads(gzip.decompress(f.read_bytes()))
    except (OSError, ValueError) as e:
        raise ValueError(f"{paths.relative(f)}: not a readable drop-label file ({e}); {REMAKE}") from None
    if not isinstance(record, dict) or record.get("format") != FORMAT or record.get("name") != name(spec):
        raise ValueError(f"{paths.relative(f)}: not a format-{FORMAT} label record of {name(spec)}; {REMAKE}")
    missing = [k for k in ("scene", "candidates", "config") if k not in record]
    if missing:
        raise ValueError(f"{paths.relative(f)}: label record without {', '.join(missing)}; {REMAKE}")
    return record


def attach(scene: Scene, spec: CatalogueScene) -> bool:
    """Put drop ``spec``'s physics labels (positives of grade ≥ 1 and their grades) on ``scene.frame``, after
    checking that the scene is the one labelled; returns whether labels were attached (``False``: none made).
    Raises ``ValueError`` naming the file if they are stale (the scene or camera changed since)."""
    record = load(spec)
    if record is None:
        return False
    now, then = _scene_state(scene), record["scene"]
    if len(now["objects"]) != len(then["objects"]):
        raise ValueError(f"{paths.relative(path(spec))}: stale drop labels (made for {len(then['objects'])} objects, "
                         f"the scene has {len(now['objects'])}); {REMAKE}")
    moved = [a["name"] for a, b in zip(now["objects"], then["objects"], strict=True)
             if np.max(np.abs(np.subtract(a["pos"], b["pos"]))) > POSE_TOLERANCE]
    camera = np.max(np.abs(np.subtract(now["T_world_cam"], then["T_world_cam"]))) > POSE_TOLERANCE
    if moved or camera:
        what = f"object(s) {', '.join(moved)} settled elsewhere" if moved else "the camera moved"
        raise ValueError(f"{paths.relative(path(spec))}: stale drop labels ({what} since they were made); {REMAKE}")
    pos, _ = ds.positives_negatives(record)
    scene.frame.positives = rect.centre_to_corners(np.array([q["rect"] for q in pos], float).reshape(-1, 5))
    scene.frame.grades = np.array([q["grade"] for q in pos], dtype=np.int64)
    scene.frame.meta.update(labelled=True, drop_labels=record["name"])
    return True


def _task(spec: CatalogueScene) -> tuple[CatalogueScene, bytes]:
    return spec, ds.encode(label(spec))


def make_missing(specs: list, workers: int = 1) -> dict:
    """Label every drop of ``specs`` (the :class:`~grasplib.sim.trials.CatalogueScene` ones) that has no record
    yet, ``workers`` processes at a time, writing each record atomically as it finishes (an interrupted pass
    resumes). Returns ``{"drops", "made", "already_made"}``."""
    todo = unlabelled(specs)
    n = len(drops(specs))
    OUT.mkdir(parents=True, exist_ok=True)
    for stale in sorted(OUT.glob(".*.tmp")):  # a killed pass's unfinished write
        stale.unlink()
    if todo:
        print(f"labelling {len(todo)} of {n} trial drops by physics, {max(1, workers)} at a time",
              file=sys.stderr, flush=True)
    done = 0
    with ProcessPoolExecutor(max_workers=max(1, workers)) as ex:
        for fut in as_completed([ex.submit(_task, q) for q in todo]):
            spec, data = fut.result()
            ds._atomic_write(path(spec), data)
            done += 1
            print(f"  {name(spec)} ({done}/{len(todo)})", file=sys.stderr, flush=True)
    return {"drops": n, "made": done, "already_made": n - len(todo)}
