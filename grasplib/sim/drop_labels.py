"""The physics-label records of the novel-object trials' fresh drops: where they live, reading them, and putting
their labels on a trial scene's frame, so that every trial scene is labelled.

The novel-object trials (:func:`grasplib.sim.trial_sets.novel_object_specs`) take each category's labelled dataset
scenes first and fill up with fresh drops (:class:`~grasplib.sim.trial_specs.CatalogueScene`), which the dataset
build never labelled. :mod:`grasplib.sim.drop_labelling` labels each drop by the dataset's physics on the trial's
own scene and writes one gzipped JSON record per drop under ``data/trials/drop_labels/`` (committed). A trial
attaches a drop's labels (:func:`attach`) only after checking that its scene is the one labelled — the objects'
settled poses and the camera — and refuses stale labels with the file to remake.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np

from .. import paths
from . import dataset as ds
from .trial_specs import CatalogueScene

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
    """The fresh drops (:class:`~grasplib.sim.trial_specs.CatalogueScene`) among trial ``specs``."""
    return [q for q in specs if isinstance(q, CatalogueScene)]


def unlabelled(specs: list) -> list[CatalogueScene]:
    """The drops among ``specs`` that have no label record yet."""
    return [q for q in drops(specs) if not path(q).is_file()]


def scene_state(scene) -> dict:
    """What identifies a built trial scene (a :class:`grasplib.sim.trial_scene.Scene`): each object's settled pose
    and the true camera pose."""
    c = scene.world.client
    poses = []
    for o in scene.objects:
        pos, quat = c.getBasePositionAndOrientation(o.body)
        poses.append({"name": o.name, "pos": [round(float(v), 6) for v in pos],
                      "quat": [round(float(v), 6) for v in quat]})
    return {"objects": poses, "T_world_cam": np.round(scene.camera.T_world_cam, 6).tolist()}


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


def attach(scene, spec: CatalogueScene) -> bool:
    """Put drop ``spec``'s physics labels (positives of grade ≥ 1 and their grades) on ``scene.frame`` (a built
    :class:`grasplib.sim.trial_scene.Scene` of ``spec``), after
    checking that the scene is the one labelled; returns whether labels were attached (``False``: none made).
    Raises ``ValueError`` naming the file if they are stale (the scene or camera changed since)."""
    record = load(spec)
    if record is None:
        return False
    now, then = scene_state(scene), record["scene"]
    if len(now["objects"]) != len(then["objects"]):
        raise ValueError(f"{paths.relative(path(spec))}: stale drop labels (made for {len(then['objects'])} objects, "
                         f"the scene has {len(now['objects'])}); {REMAKE}")
    moved = [a["name"] for a, b in zip(now["objects"], then["objects"], strict=True)
             if np.max(np.abs(np.subtract(a["pos"], b["pos"]))) > POSE_TOLERANCE]
    camera = np.max(np.abs(np.subtract(now["T_world_cam"], then["T_world_cam"]))) > POSE_TOLERANCE
    if moved or camera:
        what = f"object(s) {', '.join(moved)} settled elsewhere" if moved else "the camera moved"
        raise ValueError(f"{paths.relative(path(spec))}: stale drop labels ({what} since they were made); {REMAKE}")
    labels = ds.record_labels(record)
    scene.frame.positives, scene.frame.grades = labels.positives, labels.grades
    scene.frame.meta.update(labelled=True, drop_labels=record["name"])
    return True
