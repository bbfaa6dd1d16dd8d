"""The scenes a robot trial can run on besides the harness's own table of primitives
(:class:`grasplib.sim.primitives.TableSpec`), and the one rule that derives a trial's seed from an experiment's.

* :class:`CatalogueScene` — catalogue objects dropped and settled fresh, imaged by the trial's fixed camera;
* :class:`DatasetScene` — a physics-labelled scene of the simulated dataset, imaged by its own camera;
* :class:`RackScene` — a dish rack with dishes in it (:mod:`grasplib.sim.rack`), imaged by the trial's camera.

A spec is only a description (names and a seed); :class:`grasplib.sim.trial_scene.Scene` builds it.
"""

from __future__ import annotations

from dataclasses import dataclass

#: trials per object (or category) and objects per experiment seed that :func:`trial_seed` keeps apart
TRIALS_PER_GROUP = 1000
GROUPS_PER_SEED = 100


@dataclass(frozen=True)
class CatalogueScene:
    """A scene of catalogue objects (:mod:`grasplib.sim.objects`): ``object_ids`` dropped and settled by
    :func:`grasplib.sim.scene.sample_scene` from ``seed``, imaged by the trial's fixed camera. Its physics labels
    are attached from its :mod:`grasplib.sim.drop_labels` record when one has been made (``python -m grasplib
    experiments`` makes them); without one the scene is unlabelled and ``prediction_correct`` is ``None``."""

    object_ids: tuple[str, ...]
    seed: int = 0


@dataclass(frozen=True)
class DatasetScene:
    """A labelled scene of the physics-labelled dataset (:mod:`grasplib.sim.dataset`): its settled objects, its
    camera (used as the trial's eye-to-hand camera, so that the labels stay valid in its pixels), its sensor-model
    frame and its physics labels (positives of grade ≥ 1, Le 2010 grades). ``name`` is the record's name
    (``single_0002`` …); ``seed`` seeds the trial's own draws (calibration error, detector)."""

    name: str
    seed: int = 0


@dataclass(frozen=True)
class RackScene:
    """Saxena 2008 Table 3's dish rack (:mod:`grasplib.sim.rack`): the rack, and the dishes
    :func:`~grasplib.sim.rack.rack_layout` draws from ``layout_seed``, settled, imaged by the trial's fixed camera;
    ``seed`` seeds the trial's own draws. Unlabelled (``prediction_correct`` is ``None``)."""

    layout_seed: int
    seed: int = 0


def trial_seed(seed: int, trial: int, group: int | None = None) -> int:
    """The seed of trial ``trial`` of an experiment seeded ``seed``: of object (or category) ``group`` in the
    single-object experiments, ``seed · 100 000 + group · 1000 + trial``; without a group (a table-clearing
    experiment's scenes, and a clearing scene's successive attempts), ``seed · 1000 + trial``. Every trial of an
    experiment gets its own scene this way, and the first ``n`` trials of a run with more trials are the trials of
    a run with ``n`` (:func:`trial_index`)."""
    if not 0 <= trial < TRIALS_PER_GROUP:
        raise ValueError(f"a trial index runs from 0 to {TRIALS_PER_GROUP - 1}, got {trial}")
    if group is None:
        return seed * TRIALS_PER_GROUP + trial
    if not 0 <= group < GROUPS_PER_SEED:
        raise ValueError(f"a group index runs from 0 to {GROUPS_PER_SEED - 1}, got {group}")
    return (seed * GROUPS_PER_SEED + group) * TRIALS_PER_GROUP + trial


def trial_index(seed: int) -> int:
    """The trial index ``trial`` of a seed made by :func:`trial_seed`."""
    return seed % TRIALS_PER_GROUP
