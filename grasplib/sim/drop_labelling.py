"""Physics labels for the novel-object trials' fresh drops, made as the dataset makes its own.

Each drop (:class:`~grasplib.sim.trial_specs.CatalogueScene`) is labelled exactly as the dataset labels its scenes
— the same candidate rounds and quota (:func:`grasplib.sim.dataset.label_candidates`), the same free box gripper,
grading and confirmation of Good grades (:mod:`grasplib.sim.labelling`), with the labelling's physics settings —
but on the trial's own scene: the objects where they settled beside the robot, seen by the trial's fixed camera,
so that the labels are in the pixels of the frame the detectors see. The robot is taken out of the world first
(the box gripper is the labeller). ``python -m grasplib experiments`` makes the missing records
(:mod:`grasplib.sim.drop_labels`) before the reports, each written atomically when done, so an interrupted pass
resumes.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

from ..files import atomic_write, remove_unfinished
from . import dataset as ds
from . import drop_labels
from . import labelling as lab
from .render import Camera
from .trial_config import Setup
from .trial_scene import Scene
from .trial_specs import CatalogueScene
from .world import WorldConfig


def label(spec: CatalogueScene, setup: Setup | None = None, plan: ds.BuildPlan | None = None) -> dict:
    """Build ``spec``'s trial scene, take the robot out, and label the trial camera's frame by physics with the
    dataset's candidate ``plan`` (default :class:`grasplib.sim.dataset.BuildPlan`); returns the JSON-able record
    (deterministic in ``spec``, ``setup`` and ``plan``)."""
    setup = Setup() if setup is None else setup
    scene = Scene.build(spec, setup)
    try:
        state = drop_labels.scene_state(scene)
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
    pos, neg, ok = ds.quota(candidates, plan, lab.GripperTrialConfig().max_tries)
    return {"format": drop_labels.FORMAT, "name": drop_labels.name(spec), "seed": spec.seed,
            "object_ids": list(spec.object_ids),
            "objects": [{"name": o["name"], "pixels": v} for o, v in zip(state["objects"], visible, strict=True)],
            "scene": state, "candidates": candidates, "rounds": rounds, "trials": labeller.trials_run,
            "positives": pos, "negatives": neg, "meets_quota": ok, "config": lab.config_dict()}


def _task(spec: CatalogueScene) -> tuple[CatalogueScene, bytes]:
    return spec, ds.encode(label(spec))


def make_missing(specs: list, workers: int = 1) -> dict:
    """Label every drop of ``specs`` (the :class:`~grasplib.sim.trial_specs.CatalogueScene` ones) that has no record
    yet, ``workers`` processes at a time, writing each record atomically as it finishes (an interrupted pass
    resumes). Returns ``{"drops", "made", "already_made"}``."""
    todo = drop_labels.unlabelled(specs)
    n = len(drop_labels.drops(specs))
    drop_labels.OUT.mkdir(parents=True, exist_ok=True)
    remove_unfinished(drop_labels.OUT)  # a killed pass's unfinished writes
    if todo:
        print(f"labelling {len(todo)} of {n} trial drops by physics, {max(1, workers)} at a time",
              file=sys.stderr, flush=True)
    done = 0
    with ProcessPoolExecutor(max_workers=max(1, workers)) as ex:
        for fut in as_completed([ex.submit(_task, q) for q in todo]):
            spec, data = fut.result()
            atomic_write(drop_labels.path(spec), data)
            done += 1
            print(f"  {drop_labels.name(spec)} ({done}/{len(todo)})", file=sys.stderr, flush=True)
    return {"drops": n, "made": done, "already_made": n - len(todo)}
