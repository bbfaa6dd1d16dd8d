"""The scene lists of the robot-trial experiments: the single-object trials on the primitives, and the
novel-object trials on the simulated catalogue's test objects (the dataset's labelled scenes first, then fresh
drops). Every scene's seed comes from the experiment's by :func:`~grasplib.sim.trial_specs.trial_seed`.
"""

from __future__ import annotations

import numpy as np

from .primitives import Primitive, TableSpec
from .trial_specs import CatalogueScene, DatasetScene, RackScene, trial_seed


def single_object_specs(objects: tuple[Primitive, ...], trials: int, seed: int) -> list[TableSpec]:
    """``trials`` scenes per object, each with its own seed derived from ``seed`` (:func:`trial_seed`; object-major
    order)."""
    return [TableSpec((q,), seed=trial_seed(seed, k, i)) for i, q in enumerate(objects) for k in range(trials)]



# Le 2010 Table III's eight kinds of novel object, each taken as one object the detectors never trained on, fixed
# before any trial was run: the catalogue's novel (test) objects nearest each kind, and a ball primitive (the
# catalogue has none). Kind → catalogue object id, or a primitive's name.
LE2010_OBJECTS = {
    "ball": "ball",
    "cup": "obj091",  # container_05, an open cylinder-like container
    "mug": "obj020",  # mug_03
    "holder": "obj094",  # pencil_bag_01, an upright holder
    "link": "obj050",  # dumbbell_00, two ends joined by a bar
    "foam block": "obj000",  # box_00
    "toy gun": "obj047",  # screwdriver_04, elongated with a handle
    "helmet": "obj027",  # bowl_03, a shell
}


def le2010_object_specs(trials: int, seed: int) -> list[TableSpec | CatalogueScene]:
    """``trials`` single-object scenes of each of :data:`LE2010_OBJECTS` (kind-major, in its order), each with its
    own seed (:func:`trial_seed` with the kind's index as the group): fresh drops of the catalogue objects, and the
    ball placed as the harness places primitives."""
    from .primitives import BALL

    out: list[TableSpec | CatalogueScene] = []
    for i, obj in enumerate(LE2010_OBJECTS.values()):
        for k in range(trials):
            s = trial_seed(seed, k, i)
            out.append(TableSpec((BALL,), seed=s) if obj == BALL.name else CatalogueScene((obj,), seed=s))
    return out


def novel_object_specs(trials: int, seed: int, split: str = "test",
                       use_dataset: bool = True) -> list[DatasetScene | CatalogueScene]:
    """``trials`` single-object scenes per category of the catalogue's ``split`` (the novel objects);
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
        for cat, name, positives in dataset_single_scenes(split):
            if positives > 0:
                labelled.setdefault(cat, []).append(name)
    out: list[DatasetScene | CatalogueScene] = []
    for i, (cat, ids) in enumerate(sorted(by_cat.items())):
        names_ = labelled.get(cat, [])[:trials]
        out += [DatasetScene(n, seed=trial_seed(seed, k, i)) for k, n in enumerate(names_)]
        out += [CatalogueScene((ids[k % len(ids)],), seed=trial_seed(seed, k, i)) for k in range(len(names_), trials)]
    return out


SIZE_CLASSES = ("small", "medium", "large")


def size_class(extent: float) -> str:
    """Saxena 2008 Table 1's size class of an object whose largest extent is ``extent`` (m): its footnote's rule
    scaled to this project's hand and objects. **small** when the open Panda hand can enclose it (``extent`` at most
    its opening, :attr:`grasplib.sim.robot.RobotConfig.max_opening`), **medium** up to twice that, **large**
    beyond. (The paper: medium about 1.5–3 times the hand's size, large otherwise, some objects 4 ft long; the
    catalogue's objects are 2–19 cm, and a class between 1 and 1.5 times the hand, which the paper leaves out, is
    counted medium.) The same classes serve both hands."""
    from .robot import RobotConfig

    opening = RobotConfig().max_opening
    return "small" if extent <= opening else "medium" if extent <= 2 * opening else "large"


def clutter_specs(n_objects: int, trials: int, seed: int, split: str = "test",
                  max_draws: int = 20) -> list[CatalogueScene]:
    """``trials`` cluttered scenes (Saxena 2008 Table 2: more than five objects, touching where they fall), one
    grasp each: ``n_objects`` distinct catalogue objects of ``split`` (the novel objects) dropped in a pile as the
    dataset's clutter scenes are (:func:`grasplib.sim.scene.sample_scene`), scene ``k`` seeded
    :func:`trial_seed` ``(seed, k)``. Its objects are drawn with ``default_rng([scene seed, draw])``, the draw
    repeated (up to ``max_draws`` times) while a drop leaves an object off the table."""
    from . import objects as objs
    from . import scene as dscene

    catalogue = objs.load_catalogue()
    ids = sorted(o.id for o in catalogue if o.split == split)
    if not 1 <= n_objects <= len(ids):
        raise ValueError(f"a clutter scene takes 1 to {len(ids)} {split} objects, got {n_objects}")
    out = []
    for k in range(trials):
        s = trial_seed(seed, k)
        for draw in range(max_draws):
            pick = tuple(ids[i] for i in np.random.default_rng([s, draw]).choice(len(ids), n_objects,
                                                                                  replace=False))
            try:
                dscene.sample_scene(f"trial-{s}", "clutter", s, list(pick), catalogue)
            except RuntimeError:
                continue
            out.append(CatalogueScene(pick, seed=s))
            break
        else:
            raise ValueError(f"clutter scene {k} (seed {s}): every one of {max_draws} draws left an object off "
                             "the table")
    return out


def rack_specs(trials: int, seed: int, setup=None, max_draws: int = 20) -> list[RackScene]:
    """``trials`` dish racks (Saxena 2008 Table 3), one grasp each: rack ``k``'s trial seeded :func:`trial_seed`
    ``(seed, k)``, its layout drawn (:func:`grasplib.sim.rack.rack_layout`) from ``trial_seed · max_draws + draw``,
    the draw repeated (up to ``max_draws`` times) while physics does not hold the layout (a dish falls over) in the
    trial's own scene (``setup``, default :class:`~grasplib.sim.trial_config.Setup`: the same world, so the same
    settling)."""
    from .trial_scene import Scene

    out = []
    for k in range(trials):
        s = trial_seed(seed, k)
        for draw in range(max_draws):
            spec = RackScene(s * max_draws + draw, seed=s)
            try:
                Scene.build(spec, setup).close()
            except RuntimeError:
                continue
            out.append(spec)
            break
        else:
            raise ValueError(f"rack {k} (seed {s}): physics held none of {max_draws} layouts")
    return out


def dataset_single_scenes(split: str) -> list[tuple[str, str, int]]:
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
    for cat, _, positives in dataset_single_scenes(split):
        n = out.setdefault(cat, [0, 0])
        n[0] += 1
        n[1] += positives > 0
    return {cat: (n[0], n[1]) for cat, n in sorted(out.items())}
