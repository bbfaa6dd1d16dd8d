"""The simulated world every scene, gripper trial and robot trial runs in: a PyBullet client, table, gravity.

Frame convention: world ``+z`` up, metres; the table's top surface is the plane
``z = WorldConfig.table_top`` (``0`` by default) and its centre is at the world origin, so scene objects rest
near ``z = 0`` and a robot base can be mounted on the table edge. Every function takes the client explicitly
(a :class:`pybullet_utils.bullet_client.BulletClient` in ``p.DIRECT`` mode); nothing touches the global
pybullet state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet_data

from ._pybullet import BulletClient, p, quiet_native_stdout


@dataclass(frozen=True)
class WorldConfig:
    """Physics and table parameters.

    ``time_step`` seconds per physics step (240 Hz, PyBullet's default); ``solver_iterations`` the constraint
    solver's iterations per step; ``gravity`` m/s² along ``-z``; ``table_size`` ``(x, y, thickness)`` metres;
    ``table_top`` the height of the table surface (m); ``table_friction`` lateral friction coefficient;
    ``floor`` whether to add PyBullet's ground plane below the table (at ``table_top - table_height``).
    """

    time_step: float = 1.0 / 240.0
    solver_iterations: int = 50
    gravity: float = 9.81
    table_size: tuple[float, float, float] = (1.2, 1.0, 0.05)
    table_top: float = 0.0
    table_height: float = 0.75
    table_friction: float = 0.8
    table_rgba: tuple[float, float, float, float] = (0.80, 0.78, 0.74, 1.0)
    floor: bool = True


@dataclass(frozen=True)
class SettleConfig:
    """When a scene counts as settled: every body slower than ``linear_tol`` (m/s) and ``angular_tol``
    (rad/s) for ``quiet_steps`` consecutive steps, checked every ``check_every`` steps, giving up after
    ``max_steps``."""

    linear_tol: float = 0.005
    angular_tol: float = 0.05
    quiet_steps: int = 24
    check_every: int = 4
    max_steps: int = 1200


def make_client() -> BulletClient:
    """A fresh headless PyBullet client (``p.DIRECT``) with ``pybullet_data`` on its search path."""
    with quiet_native_stdout():
        client = BulletClient(connection_mode=p.DIRECT)
    client.setAdditionalSearchPath(pybullet_data.getDataPath())
    return client


@dataclass
class World:
    """A client with gravity, time step and the table loaded. ``table`` and ``floor`` are body ids
    (``floor`` is ``-1`` when there is none)."""

    client: BulletClient
    config: WorldConfig
    table: int
    floor: int

    @property
    def dt(self) -> float:
        return self.config.time_step

    def step(self, n: int = 1) -> None:
        """Advance the simulation ``n`` physics steps."""
        for _ in range(int(n)):
            self.client.stepSimulation()

    def settle(self, bodies: list[int], config: SettleConfig = SettleConfig()) -> tuple[bool, int]:
        """Step until every body in ``bodies`` is at rest (see :class:`SettleConfig`).

        Returns ``(settled, steps)``: whether the scene came to rest and how many steps were taken.
        """
        quiet = 0
        steps = 0
        while steps < config.max_steps:
            self.step(config.check_every)
            steps += config.check_every
            if all(_is_still(self.client, b, config) for b in bodies):
                quiet += config.check_every
                if quiet >= config.quiet_steps:
                    return True, steps
            else:
                quiet = 0
        return False, steps

    def close(self) -> None:
        """Disconnect the client (the world is unusable afterwards)."""
        self.client.disconnect()


def _is_still(client: BulletClient, body: int, config: SettleConfig) -> bool:
    lin, ang = client.getBaseVelocity(body)
    return float(np.linalg.norm(lin)) < config.linear_tol and float(np.linalg.norm(ang)) < config.angular_tol


def create_world(config: WorldConfig = WorldConfig(), client: BulletClient | None = None) -> World:
    """Set up gravity, the time step, the table (a static box, top at ``config.table_top``) and the floor.

    ``client`` defaults to a new :func:`make_client`; an existing client is reset first
    (``resetSimulation``), so the same client can host many worlds one after another.
    """
    if client is None:
        client = make_client()
    else:
        client.resetSimulation()
    client.setGravity(0.0, 0.0, -config.gravity)
    client.setPhysicsEngineParameter(fixedTimeStep=config.time_step,
                                     numSolverIterations=config.solver_iterations,
                                     deterministicOverlappingPairs=1)
    sx, sy, sz = config.table_size
    col = client.createCollisionShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2])
    vis = client.createVisualShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2],
                                   rgbaColor=list(config.table_rgba))
    table = client.createMultiBody(0.0, col, vis, basePosition=[0.0, 0.0, config.table_top - sz / 2])
    client.changeDynamics(table, -1, lateralFriction=config.table_friction)
    floor = -1
    if config.floor:
        floor = client.loadURDF("plane.urdf", basePosition=[0.0, 0.0, config.table_top - config.table_height])
    return World(client=client, config=config, table=table, floor=floor)
