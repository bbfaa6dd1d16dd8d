"""Table clearing (Zhang 2019 Table 1's multi-object rows; Le 2010's desk cleaning): grasp and remove objects
one after another from a table of primitives until it is clear or the attempts in a row fail.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import metrics
from ..detectors import create
from . import ik as ikmod
from .execution import detector_hand, trial_on
from .primitives import PRIMITIVES, Primitive, TableSpec, place
from .trial_config import Setup, TrialOutcome
from .trial_scene import Scene
from .trial_specs import CatalogueScene, trial_seed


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


def clear_table(spec: TableSpec | CatalogueScene, method: str, setup: Setup | None = None,
                max_consecutive_failures: int = 3, detector=None) -> ClearingOutcome:
    """Clear a table scene: each attempt images the scene, grasps with ``method``'s top rectangle, and a held
    object is removed; after each attempt the arm returns to rest. Attempts are capped at ``2 × objects + 3``;
    attempt ``k``'s frame is seeded :func:`~grasplib.sim.trial_specs.trial_seed` ``(spec.seed, k)``."""
    setup = (Setup() if setup is None else setup).with_hand(detector_hand(method, detector))
    scene = Scene.build(spec, setup)
    kin = ikmod.Kinematics(setup.robot)
    n0 = len(scene.objects)
    attempts: list[TrialOutcome] = []
    fails = 0
    det = create(method) if detector is None else detector
    try:
        while scene.objects and fails < max_consecutive_failures and len(attempts) < 2 * n0 + 3:
            scene.frame.meta["seed"] = trial_seed(spec.seed, len(attempts))
            o, body = trial_on(scene, method, setup, det, kin, None)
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
    return ClearingOutcome(seed=spec.seed, method=method, n_objects=n0, cleared=n0 - left, attempts=tuple(attempts))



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
