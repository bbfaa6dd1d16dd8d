"""The Franka Panda at the table and its eye-to-hand RGB-D camera (what the robot trials run).

The arm is ``franka_panda/panda.urdf`` from ``pybullet_data``, 7-DOF and kinematically redundant like Zhang 2019's
Baxter arm (§3.4, §4), its base mounted on the table edge. The end-effector (tool centre point, TCP) is the URDF's
``panda_grasptarget`` link, 0.105 m beyond the hand flange, between the finger pads; in the TCP frame ``+z`` is the
approach direction and ``+y`` the closing direction of the fingers. The parallel gripper opens to at most
:attr:`RobotConfig.max_opening` = 0.08 m (two prismatic fingers of 0.04 m each).

``RobotConfig(hand="three-finger")`` puts the three-finger hand of :mod:`grasplib.sim.three_finger` on the flange
instead (:func:`three_finger_urdf`, the mounting geometry stated there once): the TCP is then the hand frame, the
palm's front face centre with ``+z`` the approach, and :attr:`Panda.fingers` drives the fingers.

The camera is fixed in the world, looking down at the table (eye-to-hand, like Zhang's Kinect in front of Baxter).
Its pose ``T_world_cam`` (OpenCV camera frame: ``+x`` right, ``+y`` down, ``+z`` forward) is known exactly to the
simulator; the *believed* pose the robot uses to turn camera points into robot points can be perturbed by a
calibration error (Jiang 2011 §VII-B reports a 3 mm calibration error of their arm).

Frames: world ``+z`` up, metres (see :mod:`grasplib.sim.world`). Everything takes an explicit PyBullet client.
"""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
import pybullet_data

from ..camera import KINECT_V1, Intrinsics
from ..clearance import GripperProfile
from ._pybullet import BulletClient, p, pose_matrix
from .render import Camera, Lighting, render
from .three_finger import Fingers, ThreeFingerHand, urdf_elements

PANDA_URDF = "franka_panda/panda.urdf"
ARM_JOINTS = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS = (9, 10)
TCP_LINK = 11  # panda_grasptarget
HAND_LINK = 8  # panda_hand
FINGER_LINKS = (9, 10)
HANDS = ("parallel", "three-finger")
# The three-finger hand on the flange: the palm's back face on panda_link8's origin, turned about the flange axis
# as panda_hand_joint turns the Panda's own hand, so the TCP (the palm's front face) is palm_thickness beyond it.
THREE_FINGER_MOUNT_YAW = -np.pi / 4
_PANDA_HAND_LINKS = ("panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_grasptarget")


@dataclass(frozen=True)
class RobotConfig:
    """Where the arm stands and how it is driven.

    ``base_position`` metres in the world (on the table edge, table top ``z = 0``); ``rest`` (7,) rad the rest
    posture, also the null-space goal of the Jacobian IK (Zhang 2019 Eq. 10); ``arm_force`` (7,) N·m the position
    motors' maximum torques (the URDF's effort limits); ``max_opening`` m the gripper's maximum opening (both
    fingers at their 0.04 m limit); ``finger_force`` N per finger when closing; ``finger_friction`` the pads'
    lateral friction coefficient; ``speed_scale`` the fraction of the URDF's joint velocity limits used when moving.
    ``hand`` the hand on the flange: ``"parallel"`` (the URDF's gripper; ``max_opening``, ``finger_*``) or
    ``"three-finger"`` (:func:`three_finger_urdf`).
    """

    base_position: tuple[float, float, float] = (-0.60, 0.0, 0.0)
    base_yaw: float = 0.0
    rest: tuple[float, ...] = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
    arm_force: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
    max_opening: float = 0.08
    finger_force: float = 40.0
    finger_friction: float = 1.0
    speed_scale: float = 0.5
    hand: str = "parallel"

    def __post_init__(self):
        if self.hand not in HANDS:
            raise ValueError(f"hand must be one of {HANDS}, got {self.hand!r}")


@dataclass
class Panda:
    """A loaded Panda: its body id in ``client`` and the kinematic data read from the URDF.

    ``lower`` / ``upper`` (7,) rad joint limits; ``max_velocity`` (7,) rad/s velocity limits (URDF); ``tcp_link``
    the TCP's link index; ``fingers`` the three-finger hand's fingers (``None`` with the parallel gripper, whose
    fingers :meth:`command_gripper` drives).
    """

    client: BulletClient
    body: int
    config: RobotConfig
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)
    max_velocity: np.ndarray = field(repr=False)
    tcp_link: int = TCP_LINK
    fingers: Fingers | None = field(default=None, repr=False)

    # -- state ---------------------------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        """Arm joint angles ``(7,)`` rad."""
        return np.array([s[0] for s in self.client.getJointStates(self.body, ARM_JOINTS)])

    def finger_opening(self) -> float:
        """Current distance between the fingers (m): the sum of the two prismatic joints."""
        self._parallel()
        return float(sum(s[0] for s in self.client.getJointStates(self.body, FINGER_JOINTS)))

    def tcp_pose(self) -> np.ndarray:
        """World pose ``4×4`` of the TCP (URDF frame of ``panda_grasptarget``, or the three-finger hand's palm)."""
        ls = self.client.getLinkState(self.body, self.tcp_link, computeForwardKinematics=True)
        return pose_matrix(ls[4], ls[5])

    def reset(self, q: np.ndarray | None = None, opening: float | None = None) -> None:
        """Teleport the arm to ``q`` (default: rest) and the fingers to ``opening`` m (default: fully open; the
        three-finger hand: open at spread 0), zero velocities, and hold them there with the position motors."""
        q = np.asarray(self.config.rest if q is None else q, float)
        for j, qj in zip(ARM_JOINTS, q, strict=True):
            self.client.resetJointState(self.body, j, float(qj), 0.0)
        if self.fingers is not None:
            self.fingers.reset_open(0.0)
            self.command_arm(q)
            return
        opening = self.config.max_opening if opening is None else float(opening)
        for j in FINGER_JOINTS:
            self.client.resetJointState(self.body, j, opening / 2, 0.0)
        self.command_arm(q)
        self.command_gripper(opening)

    # -- motors --------------------------------------------------------------------------------------------
    def command_arm(self, q: np.ndarray) -> None:
        """Position-motor targets ``(7,)`` rad for the arm (``setJointMotorControlArray``)."""
        self.client.setJointMotorControlArray(self.body, list(ARM_JOINTS), p.POSITION_CONTROL,
                                              targetPositions=[float(x) for x in q],
                                              forces=list(self.config.arm_force))

    def command_gripper(self, opening: float, force: float | None = None) -> None:
        """Position-motor targets for the fingers: each at ``opening / 2`` m, pushing with at most ``force`` N."""
        self._parallel()
        force = self.config.finger_force if force is None else force
        half = float(np.clip(opening, 0.0, self.config.max_opening)) / 2
        self.client.setJointMotorControlArray(self.body, list(FINGER_JOINTS), p.POSITION_CONTROL,
                                              targetPositions=[half, half], forces=[force, force])

    def _parallel(self) -> None:
        if self.fingers is not None:
            raise ValueError("the three-finger hand has no opening: drive it through Panda.fingers")


def matrix_to_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """Rotation matrix ``3×3`` → PyBullet quaternion ``(x, y, z, w)`` (Shepperd's method, numerically stable)."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    return tuple(float(v) for v in q)


def three_finger_urdf(hand: ThreeFingerHand | None = None) -> str:
    """The Panda with the three-finger hand on its flange, as URDF text: ``panda.urdf``'s arm (its hand, fingers
    and grasp target left out, its meshes by absolute path so that the text loads from anywhere) and
    :func:`grasplib.sim.three_finger.urdf_elements`' hand, its ``palm`` fixed to ``panda_link8`` with the back
    face on the flange and turned :data:`THREE_FINGER_MOUNT_YAW` about the flange axis. The TCP is the ``palm``
    link's frame, the hand frame of :mod:`grasplib.sim.three_finger`. ``hand`` defaults to
    :class:`~grasplib.sim.three_finger.ThreeFingerHand`."""
    hand = ThreeFingerHand() if hand is None else hand
    folder = os.path.join(pybullet_data.getDataPath(), os.path.dirname(PANDA_URDF))
    root = ET.parse(os.path.join(pybullet_data.getDataPath(), PANDA_URDF)).getroot()
    for el in list(root):
        name = el.find("child").get("link") if el.tag == "joint" else el.get("name")
        if el.tag in ("link", "joint") and name in _PANDA_HAND_LINKS:
            root.remove(el)
    for mesh in root.iter("mesh"):
        mesh.set("filename", os.path.join(folder, mesh.get("filename").removeprefix("package://")))
    mount = (f'<joint name="three_finger_mount" type="fixed"><parent link="panda_link8"/><child link="palm"/>'
             f'<origin xyz="0 0 {hand.palm_thickness!r}" rpy="0 0 {THREE_FINGER_MOUNT_YAW!r}"/></joint>')
    arm = ET.tostring(root, encoding="unicode").rsplit("</robot>", 1)[0]
    return "\n".join([arm, mount, *urdf_elements(hand), "</robot>"]) + "\n"


def load_body(client: BulletClient, config: RobotConfig) -> tuple[int, int]:
    """Load the arm with ``config.hand`` (fixed base, self-collision off as in the URDF's intended use) at
    ``config.base_position``; returns its body id and TCP link index."""
    orn = client.getQuaternionFromEuler([0.0, 0.0, config.base_yaw])
    if config.hand == "parallel":
        return client.loadURDF(PANDA_URDF, list(config.base_position), orn, useFixedBase=True), TCP_LINK
    fd, path = tempfile.mkstemp(suffix=".urdf", prefix="panda_three_finger_")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(three_finger_urdf())
        body = client.loadURDF(path, list(config.base_position), orn, useFixedBase=True)
    finally:
        os.unlink(path)
    links = [client.getJointInfo(body, j)[12].decode() for j in range(client.getNumJoints(body))]
    return body, links.index("palm")


def load_panda(client: BulletClient, config: RobotConfig = RobotConfig()) -> Panda:
    """Load the Panda with its hand (:func:`load_body`) at ``config.base_position``, read its joint limits, set
    the finger pads' friction and put it at rest with the hand open."""
    body, tcp = load_body(client, config)
    infos = [client.getJointInfo(body, j) for j in ARM_JOINTS]
    lower = np.array([i[8] for i in infos])
    upper = np.array([i[9] for i in infos])
    vmax = np.array([i[11] for i in infos])
    fingers = None
    if config.hand == "parallel":
        for link in FINGER_LINKS:
            client.changeDynamics(body, link, lateralFriction=config.finger_friction, spinningFriction=0.001,
                                  frictionAnchor=1)
    else:
        fingers = Fingers(client, body, ThreeFingerHand(), palm=tcp)
    robot = Panda(client=client, body=body, config=config, lower=lower, upper=upper, max_velocity=vmax,
                  tcp_link=tcp, fingers=fingers)
    robot.reset()
    return robot


def gripper_profile(client: BulletClient, body: int, opening: float, cell: float = 0.002,
                    half_extent: tuple[float, float] = (0.05, 0.12)) -> GripperProfile:
    """The hand's leading surface at ``opening`` m (:class:`grasplib.clearance.GripperProfile`), measured on the
    URDF's collision geometry: the fingers are set to ``opening``, and one ray per ``cell``-sized column of the
    TCP frame (``|x| < half_extent[0]``, ``|y| < half_extent[1]``) is cast against the approach direction; its
    first hit is the farthest point along the approach the gripper occupies there. ``client`` must hold only
    the robot (a :class:`grasplib.sim.ik.Kinematics` copy), or the rays would hit the scene; the arm is put at
    rest, and only hits on the hand and the fingers count (the arm is behind the hand's shadow)."""
    cfg = RobotConfig()
    for j, qj in zip(ARM_JOINTS, cfg.rest, strict=True):
        client.resetJointState(body, j, qj, 0.0)
    for j in FINGER_JOINTS:
        client.resetJointState(body, j, float(np.clip(opening, 0.0, cfg.max_opening)) / 2, 0.0)
    ls = client.getLinkState(body, TCP_LINK, computeForwardKinematics=True)
    T = pose_matrix(ls[4], ls[5])
    nx, ny = int(round(2 * half_extent[0] / cell)), int(round(2 * half_extent[1] / cell))
    x0, y0 = -nx * cell / 2, -ny * cell / 2
    xs = x0 + (np.arange(nx) + 0.5) * cell
    ys = y0 + (np.arange(ny) + 0.5) * cell
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    front, back = 0.10, -0.25  # from ahead of the fingertips to behind the hand, in the TCP frame
    start = np.stack([X.ravel(), Y.ravel(), np.full(X.size, front)], 1)
    end = start.copy()
    end[:, 2] = back
    R, t = T[:3, :3], T[:3, 3]
    hits = client.rayTestBatch((start @ R.T + t).tolist(), (end @ R.T + t).tolist())
    lead = np.full(X.size, -np.inf)
    for k, h in enumerate(hits):
        if h[0] == body and h[1] in (HAND_LINK, *FINGER_LINKS):
            lead[k] = front + h[2] * (back - front)
    lead = lead.reshape(nx, ny)
    near_tip = lead >= lead.max() - 0.005
    pad_half_width = float(np.max(np.abs(X[near_tip])) + cell / 2)
    return GripperProfile(float(opening), cell, x0, y0, lead, pad_half_width)


def gripper_rotation(grasp_rotation: np.ndarray) -> np.ndarray:
    """TCP orientation ``3×3`` for a grasp frame of :class:`grasplib.camera.GripperPose` (columns: closing,
    plates, approach): the TCP's ``+y`` is the closing direction and ``+z`` the approach, so
    ``R_tcp = [-plates, closing, approach]`` (right-handed)."""
    c, b, a = np.asarray(grasp_rotation, float).T
    return np.column_stack([-b, c, a])


# -- the eye-to-hand camera ----------------------------------------------------------------------------------


def look_at(eye, target, down_hint=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Camera pose ``T_world_cam`` ``4×4`` (OpenCV camera frame) at ``eye`` looking at ``target``; the image's
    ``+y`` (down the rows) points as nearly as possible along ``down_hint`` (world)."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(np.asarray(down_hint, float), z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


@dataclass(frozen=True)
class CameraConfig:
    """The eye-to-hand RGB-D camera: ``eye`` / ``target`` metres (world), Kinect-v1-like intrinsics ``K``,
    clipping planes ``near`` / ``far`` metres."""

    eye: tuple[float, float, float] = (0.10, 0.0, 0.72)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    K: Intrinsics = KINECT_V1
    near: float = 0.1
    far: float = 2.0


@dataclass(frozen=True)
class EyeToHandCamera:
    """A fixed camera: its true pose ``T_world_cam`` and the pose the robot believes, ``T_world_cam_believed``
    (equal to the true one unless a calibration error was applied with :meth:`with_calibration_error`)."""

    config: CameraConfig
    T_world_cam: np.ndarray
    T_world_cam_believed: np.ndarray

    @classmethod
    def from_config(cls, config: CameraConfig = CameraConfig()) -> EyeToHandCamera:
        T = look_at(config.eye, config.target)
        return cls(config=config, T_world_cam=T, T_world_cam_believed=T.copy())

    @property
    def K(self) -> Intrinsics:
        return self.config.K

    def with_calibration_error(self, rng: np.random.Generator, translation: float = 0.003,
                               rotation: float = 0.0) -> EyeToHandCamera:
        """A copy whose believed pose is off by ``translation`` metres in a random direction and ``rotation``
        rad about a random axis (Jiang 2011 §VII-B: 3 mm); the true pose is unchanged."""
        d = rng.normal(size=3)
        d *= translation / np.linalg.norm(d)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        dR = np.eye(3) + np.sin(rotation) * Kx + (1 - np.cos(rotation)) * Kx @ Kx
        T = self.T_world_cam.copy()
        T[:3, :3] = dR @ T[:3, :3]
        T[:3, 3] += d
        return EyeToHandCamera(config=self.config, T_world_cam=self.T_world_cam, T_world_cam_believed=T)

    def to_world(self, points_cam: np.ndarray, believed: bool = True) -> np.ndarray:
        """Camera-frame points ``(..., 3)`` → world points with the believed (default) or the true pose."""
        T = self.T_world_cam_believed if believed else self.T_world_cam
        return np.asarray(points_cam, float) @ T[:3, :3].T + T[:3, 3]

    def rotation_to_world(self, R_cam: np.ndarray, believed: bool = True) -> np.ndarray:
        """A camera-frame rotation ``3×3`` expressed in the world."""
        T = self.T_world_cam_believed if believed else self.T_world_cam
        return T[:3, :3] @ np.asarray(R_cam, float)

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """World points ``(..., 3)`` → pixels ``(..., 2)`` ``(u=col, v=row)`` with the true pose."""
        T = np.linalg.inv(self.T_world_cam)
        pc = np.asarray(points_world, float) @ T[:3, :3].T + T[:3, 3]
        K = self.K
        return np.stack([K.fx * pc[..., 0] / pc[..., 2] + K.cx, K.fy * pc[..., 1] / pc[..., 2] + K.cy], -1)

    @property
    def render_camera(self) -> Camera:
        """The true pose as a :class:`grasplib.sim.render.Camera` (the dataset's renderer)."""
        return Camera(self.K, self.T_world_cam, self.config.near, self.config.far)

    def capture(self, client: BulletClient, lighting: Lighting | None = None,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Render with the dataset's TinyRenderer camera (:func:`grasplib.sim.render.render`, deterministic).

        Returns ``rgb`` uint8 ``H×W×3``, ideal ``depth`` float32 metres along the optical axis ``H×W`` (NaN where
        nothing was hit) and ``seg`` int32 ``H×W`` body ids (``-1`` background).
        """
        return render(client, self.render_camera, Lighting() if lighting is None else lighting)
