"""Inverse kinematics of the Panda: Zhang 2019 §3.4's numerical Jacobian IK, and PyBullet's built-in IK.

Zhang et al. replace Baxter's built-in IK, which "can crash when the object is hard to be reached", by a numerical
Cartesian solution on the Jacobian (§3.4):

* Eq. 9   ``ẋ = J θ̇`` — ``J`` the ``6×7`` geometric Jacobian of the TCP (linear rows, then angular, world frame);
* Eq. 10  ``θ̇ = J† ẋ + (I − J† J) z`` — the redundant arm's solution plus a null-space term; here
  ``z = k_null (θ_rest − θ)`` pulls the arm towards its rest posture without moving the TCP;
* Eq. 11  ``J† = Jᵀ (J Jᵀ)⁻¹`` — the right pseudo-inverse (a tiny damping ``λ² I`` is added inside the inverse,
  :attr:`IKConfig.damping`, so that a singular ``J Jᵀ`` cannot blow up; ``λ = 0`` gives Eq. 11 exactly);
* Eq. 12  ``ẋ = min{(x_d − x_c) / rate, v_max}`` — the commanded Cartesian velocity, the pose error over the
  control period ``rate`` capped at ``v_max`` (a linear and an angular limit).

Joint velocities are then scaled down uniformly to respect the URDF's velocity limits, integrated over one period
and clipped to the joint limits. Both solvers work on a private kinematic copy of the arm (its own ``p.DIRECT``
client, no other bodies), so solving never disturbs the simulation, and both return an :class:`IKResult` — never an
exception — with the success flag, residual errors, iterations and the reason of a failure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet_data

from ..clearance import GripperProfile
from ._pybullet import BulletClient, p, quiet_native_stdout
from .robot import (
    ARM_JOINTS,
    RobotConfig,
    gripper_profile,
    load_body,
    matrix_to_quaternion,
    pose_matrix,
)

_PROFILES: dict[int, GripperProfile] = {}  # Kinematics.gripper_profile's cache: opening (mm) → profile


@dataclass(frozen=True)
class IKConfig:
    """Knobs of both solvers.

    ``rate`` s — the control period of Eq. 12 (one iteration integrates ``θ̇`` over it); ``v_max_linear`` m/s and
    ``v_max_angular`` rad/s — Eq. 12's ``v_max``; ``null_gain`` 1/s — ``k_null`` of the null-space term;
    ``damping`` — ``λ`` of the damped pseudo-inverse; ``position_tol`` m and ``orientation_tol`` rad — success
    thresholds on the residual; ``max_iterations`` — iteration budget; ``stall_iterations`` — stop early when the
    residual has not improved by 1% over that many iterations. ``builtin_calls`` / ``builtin_iterations`` — the
    built-in solver is called up to ``builtin_calls`` times (each warm-started from the last answer) with PyBullet's
    own ``maxNumIterations``; ``builtin_null_space`` uses PyBullet's null-space variant (joint limits, ranges and
    the rest posture passed in) — without it PyBullet solves the plain damped least squares.
    """

    rate: float = 0.05
    v_max_linear: float = 1.0
    v_max_angular: float = 2.0
    null_gain: float = 2.0
    damping: float = 1e-3
    position_tol: float = 1e-3
    orientation_tol: float = np.radians(1.0)
    max_iterations: int = 300
    stall_iterations: int = 40
    builtin_calls: int = 5
    builtin_iterations: int = 100
    builtin_null_space: bool = True


@dataclass(frozen=True)
class IKResult:
    """The outcome of one IK solve.

    ``success`` whether both residuals are within tolerance (and, for the built-in solver, the joint limits hold);
    ``q`` (7,) rad the final joint angles (the best found, also on failure); ``position_error`` m and
    ``orientation_error`` rad the residuals at ``q``; ``iterations`` the iterations used (built-in: calls × its
    ``maxNumIterations``, PyBullet does not report its own count); ``reason`` empty on success, otherwise why it
    failed (``"unreachable: …"``, ``"no convergence: …"``, ``"joint limits: …"``); ``method`` ``"jacobian"`` or
    ``"builtin"``.
    """

    success: bool
    q: np.ndarray
    position_error: float
    orientation_error: float
    iterations: int
    reason: str
    method: str

    @property
    def failure_kind(self) -> str:
        """The first word of ``reason`` (``unreachable``, ``no convergence``, ``joint limits``) or ``""``."""
        return self.reason.split(":")[0] if self.reason else ""


def rotation_error(R_target: np.ndarray, R_current: np.ndarray) -> np.ndarray:
    """Axis-angle vector ``(3,)`` rad, world frame, of ``R_target R_currentᵀ`` (the rotation still to do)."""
    R = np.asarray(R_target) @ np.asarray(R_current).T
    cos = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    angle = np.arccos(cos)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-9:
        return 0.5 * v
    if np.pi - angle < 1e-6:  # half turn: axis from the symmetric part
        axis = np.sqrt(np.clip((np.diag(R) + 1) / 2, 0, None))
        i = int(np.argmax(axis))
        axis = (R[:, i] + np.eye(3)[i]) / np.linalg.norm(R[:, i] + np.eye(3)[i])
        return axis * angle
    return v * angle / (2 * np.sin(angle))


class Kinematics:
    """A private kinematic copy of the Panda with its hand (``config.hand``; own ``p.DIRECT`` client, gravity off,
    no other bodies) for forward kinematics, Jacobians and IK of its TCP. ``reach`` (m) bounds how far the TCP can
    be from the shoulder (joint 2's axis): the sum of the URDF's joint offsets from joint 2 to the TCP. The hand's
    joints stay open (``hand_rest``; the TCP does not depend on them). Close it with :meth:`close`."""

    def __init__(self, config: RobotConfig | None = None):
        config = RobotConfig() if config is None else config
        self.config = config
        with quiet_native_stdout():
            self.client = BulletClient(connection_mode=p.DIRECT)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.body, self.tcp_link = load_body(self.client, config)
        infos = [self.client.getJointInfo(self.body, j) for j in range(self.client.getNumJoints(self.body))]
        self.lower = np.array([infos[j][8] for j in ARM_JOINTS])
        self.upper = np.array([infos[j][9] for j in ARM_JOINTS])
        self.max_velocity = np.array([infos[j][11] for j in ARM_JOINTS])
        self.rest = np.asarray(config.rest, float)
        self.movable = [j for j, i in enumerate(infos) if i[2] != p.JOINT_FIXED]  # arm + the hand's joints
        # the hand's joints, their limits and the open hand's angles, after the arm's in the Jacobian's columns
        self.hand_joints = self.movable[len(ARM_JOINTS):]
        if config.hand == "parallel":
            self.hand_lower, self.hand_upper, self.hand_rest = [0.0, 0.0], [0.04, 0.04], [0.04, 0.04]
        else:
            self.hand_lower = [infos[j][8] for j in self.hand_joints]
            self.hand_upper = [infos[j][9] for j in self.hand_joints]
            self.hand_rest = list(self.hand_lower)  # open: spread 0, proximal splayed, distal straight
        self.shoulder = np.asarray(config.base_position, float) + np.array([0.0, 0.0, 0.333])
        self.reach = float(sum(np.linalg.norm(infos[j][14]) for j in range(2, self.tcp_link + 1)))

    def close(self) -> None:
        self.client.disconnect()

    def gripper_profile(self, opening: float) -> GripperProfile:
        """The hand's leading surface at ``opening`` m, to the millimetre (:func:`grasplib.sim.robot.gripper_profile`
        on this copy). Measured once per process and opening: it depends only on the URDF, not on the arm."""
        if self.config.hand != "parallel":
            raise ValueError("the three-finger hand's profile is grasplib.sim.three_finger_plan.hand_profile")
        key = int(round(opening * 1000))
        if key not in _PROFILES:
            saved = [s[0] for s in self.client.getJointStates(self.body, self.movable)]
            _PROFILES[key] = gripper_profile(self.client, self.body, key / 1000)
            for j, qj in zip(self.movable, saved, strict=True):
                self.client.resetJointState(self.body, j, qj, 0.0)
        return _PROFILES[key]

    def _set(self, q: np.ndarray) -> None:
        for j, qj in zip(ARM_JOINTS, q, strict=True):
            self.client.resetJointState(self.body, j, float(qj))

    def fk(self, q: np.ndarray) -> np.ndarray:
        """TCP world pose ``4×4`` at joint angles ``q`` (7,) rad."""
        self._set(q)
        ls = self.client.getLinkState(self.body, self.tcp_link, computeForwardKinematics=True)
        return pose_matrix(ls[4], ls[5])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian ``6×7`` of the TCP at ``q`` (Eq. 9): rows ``(v_x, v_y, v_z, ω_x, ω_y, ω_z)``, world
        frame, from ``p.calculateJacobian`` (the hand's joints held open, their columns dropped)."""
        self._set(q)
        full = [float(x) for x in q] + self.hand_rest
        zero = [0.0] * len(full)
        lin, ang = self.client.calculateJacobian(self.body, self.tcp_link, [0.0, 0.0, 0.0], full, zero, zero)
        J = np.vstack([np.asarray(lin), np.asarray(ang)])
        return J[:, : len(ARM_JOINTS)]

    def residual(self, q: np.ndarray, T_target: np.ndarray) -> tuple[float, float]:
        """Position (m) and orientation (rad) error of the TCP at ``q`` against ``T_target``."""
        T = self.fk(q)
        return (float(np.linalg.norm(T_target[:3, 3] - T[:3, 3])),
                float(np.linalg.norm(rotation_error(T_target[:3, :3], T[:3, :3]))))

    def out_of_reach(self, T_target: np.ndarray) -> str:
        """A reason string if the target is certainly unreachable (beyond the reach sphere), else ``""``."""
        d = float(np.linalg.norm(np.asarray(T_target)[:3, 3] - self.shoulder))
        if d > self.reach:
            return f"unreachable: target {d:.3f} m from the shoulder, beyond the arm's reach of {self.reach:.3f} m"
        return ""


def jacobian_ik(kin: Kinematics, T_target: np.ndarray, q0: np.ndarray | None = None,
                config: IKConfig = IKConfig()) -> IKResult:
    """Zhang 2019 §3.4 (Eqs. 9–12): iterate the damped pseudo-inverse with a null-space pull to rest.

    ``T_target`` ``4×4`` TCP world pose; ``q0`` (7,) rad start (default: rest). See the module docstring.
    """
    T_target = np.asarray(T_target, float)
    q = np.clip(np.asarray(kin.rest if q0 is None else q0, float), kin.lower, kin.upper)
    far = kin.out_of_reach(T_target)
    best_q, best_cost, since_best = q.copy(), np.inf, 0
    vmax = np.array([config.v_max_linear] * 3 + [config.v_max_angular] * 3)
    it = 0
    for it in range(1, config.max_iterations + 1):  # noqa: B007 — ``it`` is reported
        T = kin.fk(q)
        e = np.concatenate([T_target[:3, 3] - T[:3, 3], rotation_error(T_target[:3, :3], T[:3, :3])])
        pe, oe = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if pe <= config.position_tol and oe <= config.orientation_tol:
            return IKResult(True, q, pe, oe, it - 1, "", "jacobian")
        cost = pe + 0.1 * oe
        if cost < 0.99 * best_cost:
            best_q, best_cost, since_best = q.copy(), cost, 0
        else:
            since_best += 1
            if since_best >= config.stall_iterations:
                break
        # Eq. 12: commanded Cartesian velocity, linear and angular parts capped separately
        xdot = e / config.rate
        for sl, cap in ((slice(0, 3), vmax[0]), (slice(3, 6), vmax[3])):
            n = np.linalg.norm(xdot[sl])
            if n > cap:
                xdot[sl] *= cap / n
        J = kin.jacobian(q)
        # Eq. 11 (damped): J† = Jᵀ (J Jᵀ + λ² I)⁻¹
        J_pinv = J.T @ np.linalg.inv(J @ J.T + config.damping**2 * np.eye(6))
        # Eq. 10 with z pulling towards the rest posture
        z = config.null_gain * (kin.rest - q)
        qdot = J_pinv @ xdot + (np.eye(len(q)) - J_pinv @ J) @ z
        scale = np.max(np.abs(qdot) / kin.max_velocity)
        if scale > 1:
            qdot /= scale
        q = np.clip(q + qdot * config.rate, kin.lower, kin.upper)
    pe, oe = kin.residual(best_q, T_target)
    if pe <= config.position_tol and oe <= config.orientation_tol:
        return IKResult(True, best_q, pe, oe, it, "", "jacobian")
    at_limit = np.flatnonzero((best_q <= kin.lower + 1e-6) | (best_q >= kin.upper - 1e-6))
    reason = far or (f"no convergence: residual {pe * 1000:.1f} mm, {np.degrees(oe):.1f} deg after {it} "
                     f"iterations" + (f" (joints {[int(j) + 1 for j in at_limit]} at a limit)" if len(at_limit)
                                      else ""))
    return IKResult(False, best_q, pe, oe, it, reason, "jacobian")


def builtin_ik(kin: Kinematics, T_target: np.ndarray, q0: np.ndarray | None = None,
               config: IKConfig = IKConfig()) -> IKResult:
    """PyBullet's ``calculateInverseKinematics`` (damped least squares with its null-space variant: joint limits,
    ranges and the same rest posture), warm-started from ``q0``, called up to ``config.builtin_calls`` times.

    PyBullet does not enforce the limits strictly, so an answer outside them fails with ``"joint limits: …"``.
    """
    T_target = np.asarray(T_target, float)
    q = np.clip(np.asarray(kin.rest if q0 is None else q0, float), kin.lower, kin.upper)
    pos = [float(x) for x in T_target[:3, 3]]
    orn = list(matrix_to_quaternion(T_target[:3, :3]))
    lower = list(kin.lower) + kin.hand_lower
    upper = list(kin.upper) + kin.hand_upper
    ranges = [u - lo for u, lo in zip(upper, lower, strict=True)]
    rest = list(kin.rest) + kin.hand_rest
    pe = oe = np.inf
    calls = 0
    for calls in range(1, config.builtin_calls + 1):  # noqa: B007 — ``calls`` is reported
        kin._set(q)
        for j, qj in zip(kin.hand_joints, kin.hand_rest, strict=True):
            kin.client.resetJointState(kin.body, j, qj)
        if config.builtin_null_space:
            sol = kin.client.calculateInverseKinematics(
                kin.body, kin.tcp_link, pos, orn, lowerLimits=lower, upperLimits=upper, jointRanges=ranges,
                restPoses=rest, maxNumIterations=config.builtin_iterations, residualThreshold=1e-5)
        else:
            sol = kin.client.calculateInverseKinematics(kin.body, kin.tcp_link, pos, orn,
                                                        maxNumIterations=config.builtin_iterations,
                                                        residualThreshold=1e-5)
        q = np.asarray(sol[: len(ARM_JOINTS)], float)
        pe, oe = kin.residual(q, T_target)
        if pe <= config.position_tol and oe <= config.orientation_tol:
            break
    iterations = calls * config.builtin_iterations
    outside = np.flatnonzero((q < kin.lower - 1e-4) | (q > kin.upper + 1e-4))
    if pe <= config.position_tol and oe <= config.orientation_tol:
        if len(outside):
            return IKResult(False, q, pe, oe, iterations,
                            f"joint limits: joints {[int(j) + 1 for j in outside]} outside their limits",
                            "builtin")
        return IKResult(True, q, pe, oe, iterations, "", "builtin")
    reason = kin.out_of_reach(T_target) or (
        f"no convergence: residual {pe * 1000:.1f} mm, {np.degrees(oe):.1f} deg after {calls} calls")
    return IKResult(False, q, pe, oe, iterations, reason, "builtin")


def solve(kin: Kinematics, T_target: np.ndarray, q0: np.ndarray | None = None, method: str = "jacobian",
          config: IKConfig = IKConfig()) -> IKResult:
    """Dispatch to :func:`jacobian_ik` (``method="jacobian"``) or :func:`builtin_ik` (``"builtin"``)."""
    if method == "jacobian":
        return jacobian_ik(kin, T_target, q0, config)
    if method == "builtin":
        return builtin_ik(kin, T_target, q0, config)
    raise ValueError(f"IK method must be 'jacobian' or 'builtin', got {method!r}")
