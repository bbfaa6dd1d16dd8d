"""How a robot trial moves the arm: stepping the simulation (watching for divergence), joint-space moves guarded
by contacts, the straight Cartesian approach from the pregrasp, IK along a path, and the lifted-object check; the
stages every hand shares, :func:`reach_grasp` (pregrasp → guarded approach → reach check) and
:func:`lift_and_hold`.

A :class:`TrialRun` holds one trial's moving state; the arm is driven by its position motors while the simulation
is stepped, and nothing sleeps.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import ik as ikmod
from .robot import Panda
from .trial_config import RobotTrialConfig
from .world import World


class Blowup(Exception):
    """The simulation diverged (raised inside the harness, turned into a ``physics_blowup`` outcome)."""


@dataclass
class TrialRun:
    """The state of one trial while it runs: world, robot, kinematics, the scene's bodies, and the observer."""

    world: World
    robot: Panda
    kin: ikmod.Kinematics
    config: RobotTrialConfig
    bodies: list[int]
    observer: Callable[[str, float], None] | None = None
    steps: int = 0
    stage: str = "setup"
    after_step: Callable[[], None] | None = None  # e.g. the three-finger hand's grip, after every physics step

    @contextlib.contextmanager
    def recorded(self, out: dict):
        """Around a trial's robot part: a :class:`Blowup` becomes the ``physics_blowup`` outcome in ``out``, and
        however the part ends ``out["sim_time"]`` gets the simulated time and the observer hears ``"end"``."""
        try:
            yield
        except Blowup as e:
            out.update(failure="physics_blowup", detail=str(e))
        finally:
            out["sim_time"] = self.steps * self.world.dt
            if self.observer is not None:
                self.observer("end", self.steps * self.world.dt)

    @property
    def client(self):
        return self.world.client

    def step(self) -> None:
        self.client.stepSimulation()
        if self.after_step is not None:
            self.after_step()
        self.steps += 1
        if self.steps % self.config.check_every == 0:
            self._check_blowup()
            if self.observer is not None:
                self.observer(self.stage, self.steps * self.world.dt)

    def _check_blowup(self) -> None:
        for b in self.bodies:
            lin, ang = self.client.getBaseVelocity(b)
            pos, _ = self.client.getBasePositionAndOrientation(b)
            v = np.concatenate([lin, ang, pos])
            if not np.all(np.isfinite(v)) or np.linalg.norm(lin) > self.config.blowup_speed or \
                    np.linalg.norm(pos) > 10.0:
                raise Blowup(f"body {b} diverged: speed {np.linalg.norm(lin):.1f} m/s at {np.round(pos, 2)}")

    def object_contact(self, bodies: list[int]) -> tuple[int, float]:
        """The body among ``bodies`` touched by the robot with the largest normal force (N), or ``(-1, 0)``."""
        best, force = -1, 0.0
        for b in bodies:
            for c in self.client.getContactPoints(bodyA=self.robot.body, bodyB=b):
                if c[9] > force:
                    best, force = b, float(c[9])
        return best, force

    def move(self, q_goal: np.ndarray, watch: list[int] | None = None, speed: float | None = None) -> str:
        """Drive the arm to ``q_goal`` (7,) rad along a joint-space line at ``speed`` × the velocity limits,
        stepping the simulation. Returns ``""``, ``"collision: …"`` (a robot contact above the force threshold
        with a body of ``watch``) or ``"timeout: …"``."""
        q0 = self.robot.joint_positions()
        speed = self.robot.config.speed_scale if speed is None else speed
        dt = self.world.dt
        duration = float(np.max(np.abs(q_goal - q0) / (self.robot.max_velocity * speed)))
        n = max(1, int(np.ceil(duration / dt)))
        for k in range(1, n + 1):
            self.robot.command_arm(q0 + (q_goal - q0) * k / n)
            self.step()
            if watch:
                b, f = self.object_contact(watch)
                if f > self.config.contact_force:
                    return f"collision: robot touched body {b} with {f:.1f} N"
        for _ in range(int(self.config.move_timeout / dt)):
            if np.max(np.abs(self.robot.joint_positions() - q_goal)) < 2e-3:
                return ""
            self.step()
            if watch:
                b, f = self.object_contact(watch)
                if f > self.config.contact_force:
                    return f"collision: robot touched body {b} with {f:.1f} N"
        err = float(np.max(np.abs(self.robot.joint_positions() - q_goal)))
        return f"timeout: joint error {err:.3f} rad after {self.config.move_timeout} s"

    def hold_steps(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.world.dt))):
            self.step()


def approach_poses(T_grasp: np.ndarray, config: RobotTrialConfig, n_approach: int) -> list[np.ndarray]:
    """TCP poses from the pregrasp (``config.pregrasp`` back along the approach) to the grasp, ``n_approach`` + 1
    of them evenly spaced on the straight line."""
    a = T_grasp[:3, 2]
    out = []
    for k in range(n_approach + 1):
        T = T_grasp.copy()
        T[:3, 3] = T_grasp[:3, 3] - a * config.pregrasp * (1 - k / n_approach)
        out.append(T)
    return out


def solve_path(run: TrialRun, poses: list[np.ndarray], q0: np.ndarray) -> tuple[list[np.ndarray], str, str, int]:
    """IK for a sequence of poses, each warm-started from the last. Returns ``(qs, failure, detail, iterations)``."""
    return _ik_path(run.kin, run.config, poses, q0)


def _ik_path(kin: ikmod.Kinematics, config: RobotTrialConfig, poses: list[np.ndarray], q0: np.ndarray
             ) -> tuple[list[np.ndarray], str, str, int]:
    qs, q, total = [], q0, 0
    for T in poses:
        r = ikmod.solve(kin, T, q, config.ik_method)
        total += r.iterations
        if not r.success:
            return qs, ("unreachable" if r.failure_kind == "unreachable" else "ik_failure"), r.reason, total
        q = r.q
        qs.append(q)
    return qs, "", "", total


def reachable(kin: ikmod.Kinematics, T_grasp: np.ndarray, starts: list[np.ndarray], config: RobotTrialConfig
              ) -> bool:
    """Whether the arm reaches the grasp ``T_grasp`` and the straight approach to it: an IK solution of the grasp
    from one of ``starts``, and from it, pose by pose back to the pregrasp, of the approach (as a trial moves)."""
    n_app = max(1, int(round(config.pregrasp / config.approach_step)))
    back_out = approach_poses(T_grasp, config, n_app)[::-1]  # from the grasp back to the pregrasp
    return any(not _ik_path(kin, config, back_out, q0)[1] for q0 in starts)


def lifted(client, bodies: list[int], z0: dict, config: RobotTrialConfig) -> list[int]:
    """Bodies risen at least ``held_fraction × lift`` above their height ``z0[body]`` (m) before the lift."""
    return [b for b in bodies
            if client.getBasePositionAndOrientation(b)[0][2] - z0[b] >= config.held_fraction * config.lift]


def reach_grasp(run: TrialRun, qs: list[np.ndarray], T_grasp: np.ndarray) -> tuple[bool, str, str]:
    """Move to the pregrasp ``qs[0]`` (watching the scene's bodies), then along the straight approach ``qs[1:]``
    to the grasp pose ``T_grasp`` (TCP, world), and judge the reach (Jiang's reaching success, module docstring of
    :mod:`grasplib.sim.trials`). Returns ``(reached, failure, detail)``."""
    config, robot = run.config, run.robot
    run.stage = "pregrasp"
    res = run.move(qs[0], watch=run.bodies)
    # the straight approach is a guarded move: where something the robot does not watch stops it (the table
    # under a tilted pad's edge), or it touches an object (stop_on_contact), the approach ends there and the
    # reach check below decides whether that is close enough to the grasp
    touched = ""
    if not res:
        run.stage = "approach"
        for q in qs[1:]:
            res = run.move(q, watch=run.bodies, speed=0.25)
            touched = res if config.stop_on_contact and res.startswith("collision") else ""
            if touched or res.startswith("timeout"):
                res = ""
                break
            if res:
                break
    if res:
        return False, "collision_on_approach" if res.startswith("collision") else "timeout", f"{run.stage}: {res}"
    T_now = robot.tcp_pose()
    pe = float(np.linalg.norm(T_now[:3, 3] - T_grasp[:3, 3]))
    oe = float(np.linalg.norm(ikmod.rotation_error(T_grasp[:3, :3], T_now[:3, :3])))
    if pe > config.reach_position_tol or oe > config.reach_orientation_tol:
        missed = f"grasp pose missed by {pe * 1000:.1f} mm, {np.degrees(oe):.1f} deg"
        return (False, "collision_on_approach" if touched else "timeout",
                f"approach: {touched}, {missed}" if touched else missed)
    return True, "", ""


def lift_and_hold(run: TrialRun, T_grasp: np.ndarray, out: dict, nothing_rose: Callable[[], tuple[str, str]]) -> None:
    """After closing at ``T_grasp``: lift ``config.lift`` straight up, then hold ``config.hold`` seconds checking
    that the object stays up. Updates ``out`` (``target``, ``ik_iterations``, ``grasped``, ``held``, ``failure``,
    ``detail``); ``nothing_rose()`` gives the failure and detail when nothing rose with the hand."""
    config, client = run.config, run.client
    run.stage = "lift"
    target = out["target"]
    z0 = {b: client.getBasePositionAndOrientation(b)[0][2] for b in run.bodies}
    lift_poses = []
    n_lift = max(1, int(round(config.lift / config.approach_step)))
    for k in range(1, n_lift + 1):
        T = T_grasp.copy()
        T[2, 3] += config.lift * k / n_lift
        lift_poses.append(T)
    qs_lift, fail, detail, its = solve_path(run, lift_poses, run.robot.joint_positions())
    out["ik_iterations"] += its
    if fail:
        out.update(failure=fail, detail=f"lift path: {detail}")
        return
    for q in qs_lift:
        res = run.move(q, speed=0.25)
        if res:
            break
    run.stage = "hold"
    now_lifted = lifted(client, run.bodies, z0, config)
    if now_lifted and target not in now_lifted:
        target = now_lifted[0]  # the grasp took a neighbour: judge what is in the hand
    out["target"] = target
    if not now_lifted:
        failure, detail = nothing_rose()
        out.update(failure=failure, detail=detail)
        return
    out["grasped"] = True
    for _ in range(int(round(config.hold / run.world.dt / config.check_every))):
        for _ in range(config.check_every):
            run.step()
        if target not in lifted(client, [target], z0, config):
            out.update(failure="slipped", detail=f"dropped after {run.steps * run.world.dt:.1f} s")
            return
    out["held"] = True
