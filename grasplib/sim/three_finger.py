"""A three-finger hand for the simulation, for Le 2010's contact-point triples (their robot had a Barrett hand).

Hand frame (metres): origin at the centre of the palm's front face, ``+z`` the approach (palm → fingertips, the
palm normal), ``+x`` from the fixed finger F3 towards the spreading pair, ``+y = z × x`` (F1's side). F1 and F2
each turn on a spread joint about an axis parallel to ``z`` at ``(spread_axis_x, ±spread_axis_y)``, carrying
their knuckle ``knuckle_offset`` further out; one spread angle drives both, mirrored (the mimic is done in
software: both joints get the same target). F3's knuckle is fixed at ``(-f3_knuckle, 0)``. Every finger is two
links, proximal and distal, on revolute flexion joints whose axes are parallel to the palm; flexing moves the
fingertip inward along the finger's *closing direction* ``u`` (normal to ``z``: ``+x`` for F3,
``-(cos θ, ±sin θ)`` for F1 / F2 at spread ``θ``) and up towards the palm. At spread ``θ`` F1's flexion plane is
the plane parallel to ``z`` through its spread axis along ``(cos θ, sin θ)``, F2's its mirror image, F3's ``y = 0``.
The open hand holds its proximal joints a little past straight (splayed outward, the start of ``proximal_range``),
so the fingertips come down clear of a contact triple nearly as wide as the knuckles; the straight fingers, which
every closing passes through, are the deepest the hand reaches along its approach.

Closing, each finger drives its joints towards their closed limits with their torque limits, and each link that
contact stalls is stopped there (:meth:`Hand.grip`): its joint is then held a little past the angle of contact
with its torque limit, so the grip presses but does not go on curling round the object and roll or pinch it out.

* :class:`ThreeFingerHand` states the geometry and limits once; :func:`urdf` makes the URDF from primitives.
* :class:`Fingers` drives the fingers of a body holding the hand's links; :class:`Hand` is the free-floating hand
  in a client, held by a fixed constraint like the parallel gripper of :mod:`grasplib.sim.labelling`;
  :func:`execute_grasp` runs pregrasp → approach → close → lift (→ shake) → hold. On the Panda's flange the hand
  is :func:`grasplib.sim.robot.three_finger_urdf`'s, for the robot trials of :mod:`grasplib.sim.three_finger_trial`.
* :func:`draw_hand` draws a planned hand in meshcat (a loaded hand is drawn by
  :func:`grasplib.sim.meshcat_bridge.show` like any body).

Planning without running the physics (contact triples → poses, clearance on seen points) is in
:mod:`grasplib.sim.three_finger_plan`.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from ._pybullet import BulletClient, p, pose_matrix
from .labelling import _smooth, matrix_to_quat
from .world import World, make_client

FINGERS = ("f1", "f2", "f3")


@dataclass(frozen=True)
class ThreeFingerHand:
    """Geometry (m, kg), limits (rad, N·m, rad/s) and motor gains of the hand.

    The layout is the Barrett BH8-282's: two fingers on spread axes beside the palm centre, opposed by a third
    whose base is fixed, each finger an inner (proximal) and an outer (distal) link, the outer one coupled to the
    inner when closing. The sizes are chosen for the project's objects (2–10 cm; the Panda hand opens 8 cm):

    * ``f3_knuckle`` and ``spread_axis_x + knuckle_offset`` put the open fingers' knuckles 12 cm apart across
      ``x``, which leaves 12 cm less two finger radii between the straight fingers: room for a 10 cm object;
      ``spread_axis_y`` keeps F1 and F2 a finger's width apart at spread 0 (a 2 cm face takes both).
    * ``proximal_length`` and ``distal_length``: the inner link the longer, as Barrett's; together they let the
      fingertips meet near the palm axis, so a 2 cm object is reached at the tips.
    * ``finger_radius`` 7 mm: a round finger of the scaled Barrett finger's width; the fingertip is a sphere
      of the same radius. ``palm_radius`` covers the knuckles at every spread; ``palm_thickness`` is nominal
      (only the front face matters for contact and clearance).
    * ``spread_range`` is the part of Barrett's 0–180° spread in which F1 and F2 still oppose F3 (at 90° they
      oppose each other); ``proximal_range`` and ``distal_range`` are Barrett's inner (0–140°) and outer
      (0–48°) joint ranges, except that the inner joint opens 20° past straight (Barrett's stops at straight):
      the open hand's wider pre-grasp, which keeps fingertips from landing on an object whose contacts are
      nearly as wide as the knuckles (the distal joint stays at 0 while the proximal is below 0).
      ``coupling`` (distal speed / proximal speed) makes both reach their limits together, as Barrett's coupled
      drive does; a proximal link stopped by contact leaves the distal one closing, as Barrett's breakaway
      clutch does.
    * ``hold_squeeze``: how far past the angle where contact stalled it (:meth:`Hand.grip`) a link is then
      driven, with its torque limit: it keeps pressing, as Barrett's stalled motor and non-backdrivable drive
      do, but turns at most that much further. A link counts as stalled when it touches another body and turns
      slower than ``stall_speed`` of its closing speed, ``stall_steps`` physics steps after closing starts.
    * ``proximal_torque`` gives a fingertip force of the order of Barrett's (about 15 N) at this finger's length,
      ``distal_torque`` the same force at the distal link's length; ``spread_torque`` holds the spread against
      sideways loads.
    * ``position_gain`` / ``velocity_gain`` are PyBullet position-motor gains (as the parallel gripper's);
      ``close_speed`` (proximal, rad/s) closes the open hand in about a second like Barrett's.
    * masses: about the BH8-282's 1.2 kg in all, the links not much lighter than the objects they hold (links
      of a few grams let the solver push a blocked distal joint far past its limits); ``friction`` the links'
      lateral friction coefficient, the parallel gripper's rubber-like plates' (1.2). ``friction_anchor``: the
      links have friction anchors, as the Panda's finger pads (:mod:`grasplib.sim.robot`); without them
      PyBullet's contacts creep and a held object slides out of the fingers over a long hold.
    """

    palm_radius: float = 0.07
    palm_thickness: float = 0.03
    palm_mass: float = 0.4
    f3_knuckle: float = 0.06
    spread_axis_x: float = 0.02
    spread_axis_y: float = 0.01
    knuckle_offset: float = 0.04
    proximal_length: float = 0.05
    distal_length: float = 0.04
    finger_radius: float = 0.007
    spread_mass: float = 0.08
    proximal_mass: float = 0.16
    distal_mass: float = 0.12
    spread_range: tuple[float, float] = (0.0, np.pi / 2)
    proximal_range: tuple[float, float] = (np.radians(-20.0), np.radians(140.0))
    distal_range: tuple[float, float] = (0.0, np.radians(48.0))
    spread_torque: float = 1.0
    proximal_torque: float = 1.5
    distal_torque: float = 0.6
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    close_speed: float = 2.0
    spread_speed: float = 1.5
    friction: float = 1.2
    friction_anchor: bool = True
    hold_squeeze: float = 0.3
    stall_speed: float = 0.2
    stall_steps: int = 12

    @property
    def coupling(self) -> float:
        return self.distal_range[1] / self.proximal_range[1]

    @property
    def tip_length(self) -> float:
        """From the distal joint to the fingertip sphere's centre."""
        return self.distal_length - self.finger_radius

    def knuckles(self, spread: float) -> tuple[np.ndarray, np.ndarray]:
        """Knuckle positions ``(3, 2)`` (F1, F2, F3; hand ``x, y``) and closing directions ``(3, 2)`` at
        ``spread`` rad."""
        c, s = np.cos(spread), np.sin(spread)
        ax, ay, a1 = self.spread_axis_x, self.spread_axis_y, self.knuckle_offset
        pos = np.array([[ax + a1 * c, ay + a1 * s], [ax + a1 * c, -ay - a1 * s], [-self.f3_knuckle, 0.0]])
        u = np.array([[-c, -s], [-c, s], [1.0, 0.0]])
        return pos, u

    def straight_tips(self, spread: float) -> np.ndarray:
        """The straight fingers' fingertip sphere centres ``(3, 3)`` (hand frame) at ``spread`` rad: the deepest
        the hand reaches along its approach, open or closing (closing passes through straight, and any other
        flexion lifts the tips towards the palm)."""
        k, _ = self.knuckles(spread)
        return np.column_stack([k, np.full(3, self.proximal_length + self.tip_length)])

    def tip_path(self, flexion) -> tuple[np.ndarray, np.ndarray]:
        """The fingertip centre's inward reach and depth (m, in the finger's plane from its knuckle) at proximal
        angle ``flexion`` with the distal joint coupled (``coupling · flexion``, clipped to its range)."""
        q1 = np.asarray(flexion, float)
        q2 = np.clip(self.coupling * q1, *self.distal_range)
        L1, Lt = self.proximal_length, self.tip_length
        return L1 * np.sin(q1) + Lt * np.sin(q1 + q2), L1 * np.cos(q1) + Lt * np.cos(q1 + q2)


# -------------------------------------------------------------------------------------------------------- URDF
def _f(*values) -> str:
    return " ".join(f"{float(v):.10g}" for v in values)


def _link(name: str, mass: float, com, box, shapes: list[str], collide: bool, rgba: str) -> str:
    """A link whose inertia is the solid box ``box`` bounding its shapes (valid, and close enough for a hand)."""
    x, y, z = box
    out = [f'<link name="{name}"><inertial><origin xyz="{_f(*com)}"/><mass value="{_f(mass)}"/><inertia '
           f'ixx="{_f(mass * (y * y + z * z) / 12)}" iyy="{_f(mass * (x * x + z * z) / 12)}" '
           f'izz="{_f(mass * (x * x + y * y) / 12)}" ixy="0" ixz="0" iyz="0"/></inertial>']
    for shape in shapes:
        out.append(f'<visual>{shape}<material name="{name}"><color rgba="{rgba}"/></material></visual>')
        out += [f"<collision>{shape}</collision>"] if collide else []
    return "".join(out) + "</link>"


def _joint(name: str, parent: str, xyz, rpy, axis, limits, effort: float, velocity: float) -> str:
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{name}"/>'
            f'<origin xyz="{_f(*xyz)}" rpy="{_f(*rpy)}"/><axis xyz="{_f(*axis)}"/><limit lower="{_f(limits[0])}" '
            f'upper="{_f(limits[1])}" effort="{_f(effort)}" velocity="{_f(velocity)}"/></joint>')


def _shape(xyz, geometry: str) -> str:
    return f'<origin xyz="{_f(*xyz)}"/><geometry>{geometry}</geometry>'


def urdf(hand: ThreeFingerHand = ThreeFingerHand()) -> str:
    """The hand as URDF text, from cylinders, boxes and spheres (see the module docstring for the frames).

    Links and joints share names: ``f1_spread``, ``f1_proximal``, ``f1_distal``, the same for ``f2``, then
    ``f3_proximal``, ``f3_distal``; all revolute, with the ranges, efforts and speeds of ``hand``. The spread
    links lie inside the palm and have no collision shape."""
    return "\n".join(['<?xml version="1.0"?>', '<robot name="three_finger_hand">', *urdf_elements(hand),
                      "</robot>"]) + "\n"


def urdf_elements(hand: ThreeFingerHand = ThreeFingerHand()) -> list[str]:
    """:func:`urdf`'s links and joints, without the ``<robot>`` around them: the root link ``palm`` (its frame the
    hand frame) and the fingers, for a URDF that mounts the hand on an arm."""
    h, r = hand, hand.finger_radius
    L1, L2, t, a1 = h.proximal_length, h.distal_length, h.palm_thickness, h.knuckle_offset
    palm = _shape((0, 0, -t / 2), f'<cylinder radius="{_f(h.palm_radius)}" length="{_f(t)}"/>')
    parts = [_link("palm", h.palm_mass, (0, 0, -t / 2), (2 * h.palm_radius, 2 * h.palm_radius, t), [palm], True,
                   "0.25 0.25 0.3 1")]

    def finger(k: str, parent: str, xyz) -> None:
        prox = _shape((0, 0, L1 / 2), f'<cylinder radius="{_f(r)}" length="{_f(L1)}"/>')
        dist = _shape((0, 0, (L2 - r) / 2), f'<cylinder radius="{_f(r)}" length="{_f(L2 - r)}"/>')
        tip = _shape((0, 0, L2 - r), f'<sphere radius="{_f(r)}"/>')
        parts.extend([
            _link(f"{k}_proximal", h.proximal_mass, (0, 0, L1 / 2), (2 * r, 2 * r, L1), [prox], True,
                  "0.75 0.45 0.15 1"),
            _link(f"{k}_distal", h.distal_mass, (0, 0, L2 / 2), (2 * r, 2 * r, L2), [dist, tip], True,
                  "0.85 0.6 0.2 1"),
            _joint(f"{k}_proximal", parent, xyz, (0, 0, 0), (0, 1, 0), h.proximal_range, h.proximal_torque,
                   h.close_speed),
            _joint(f"{k}_distal", f"{k}_proximal", (0, 0, L1), (0, 0, 0), (0, 1, 0), h.distal_range,
                   h.distal_torque, h.close_speed * h.coupling)])

    for k, side in (("f1", 1.0), ("f2", -1.0)):
        # the spread link's x points inward (yaw π), its knuckle a1 behind the spread axis; F2 turns the other way
        box = _shape((-a1 / 2, 0, -t / 4), f'<box size="{_f(a1, 2 * r, t / 2)}"/>')
        parts.append(_link(f"{k}_spread", h.spread_mass, (-a1 / 2, 0, -t / 4), (a1, 2 * r, t / 2), [box], False,
                           "0.35 0.35 0.4 1"))
        parts.append(_joint(f"{k}_spread", "palm", (h.spread_axis_x, side * h.spread_axis_y, 0), (0, 0, np.pi),
                            (0, 0, side), h.spread_range, h.spread_torque, h.spread_speed))
        finger(k, f"{k}_spread", (-a1, 0, 0))
    finger("f3", "palm", (-h.f3_knuckle, 0, 0))
    return parts


def load(client: BulletClient, hand: ThreeFingerHand = ThreeFingerHand(), position=(0.0, 0.0, 2.0)) -> int:
    """Load :func:`urdf` into ``client`` (through a temporary file, removed at once); returns the body id."""
    fd, path = tempfile.mkstemp(suffix=".urdf", prefix="three_finger_")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(urdf(hand))
        return client.loadURDF(path, list(position), [0, 0, 0, 1])
    finally:
        os.unlink(path)


# -------------------------------------------------------------------------------------------------------- poses
@dataclass(frozen=True)
class HandPose:
    """The hand frame in the world: ``position`` (3,) the palm face's centre, ``rotation`` 3×3 (columns x y z)."""

    position: np.ndarray
    rotation: np.ndarray

    @property
    def approach(self) -> np.ndarray:
        return self.rotation[:, 2]

    @classmethod
    def from_approach(cls, position, approach, roll: float = 0.0) -> HandPose:
        """The pose at ``position`` with ``+z`` along ``approach`` and ``+x`` the world ``x`` (``y`` when the
        approach is along ``x``) made normal to it, then turned ``roll`` rad about the approach."""
        z = np.asarray(approach, float)
        z = z / np.linalg.norm(z)
        ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x0 = ref - z * (ref @ z)
        x0 /= np.linalg.norm(x0)
        y0 = np.cross(z, x0)
        x = np.cos(roll) * x0 + np.sin(roll) * y0
        return cls(np.asarray(position, float), np.column_stack([x, np.cross(z, x), z]))

    def moved(self, offset) -> HandPose:
        return HandPose(self.position + np.asarray(offset, float), self.rotation)

    @property
    def matrix(self) -> np.ndarray:
        """The pose as a ``4×4`` homogeneous transform (hand frame → world)."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.rotation, self.position
        return T

    def to_hand(self, points) -> np.ndarray:
        """World points ``(N, 3)`` in the hand frame (``R.T @ (p - t)``), as :mod:`grasplib.clearance` takes."""
        return (np.asarray(points, float) - self.position) @ self.rotation


# --------------------------------------------------------------------------------------------------------- hand
class Fingers:
    """The hand's fingers in the body that holds its links — the free-floating :class:`Hand`, or the hand on the
    Panda's flange (:mod:`grasplib.sim.robot`) — found by their joints' names (:func:`urdf`): their motors,
    :meth:`grip` and their state. ``palm`` is the palm's link index in ``body`` (-1: the base)."""

    def __init__(self, client: BulletClient, body: int, hand: ThreeFingerHand = ThreeFingerHand(), palm: int = -1):
        self.client, self.body, self.hand, self.palm = client, body, hand, palm
        names = {client.getJointInfo(body, j)[1].decode(): j for j in range(client.getNumJoints(body))}
        self.joints = {k: names[k] for k in (*(f"{f}_spread" for f in FINGERS[:2]),
                                             *(f"{f}_{j}" for f in FINGERS for j in ("proximal", "distal")))}
        self.spread_joints = (names["f1_spread"], names["f2_spread"])
        self.proximal = tuple(names[f"{k}_proximal"] for k in FINGERS)
        self.distal = tuple(names[f"{k}_distal"] for k in FINGERS)
        for link in (palm, *sorted(self.joints.values())):
            client.changeDynamics(body, link, lateralFriction=hand.friction, spinningFriction=0.002,
                                  frictionAnchor=int(hand.friction_anchor))
        self.spread = 0.0

    def reset_open(self, spread: float | None = None) -> None:
        """Teleport the fingers open (proximal joints at the start of their range, distal at 0) at ``spread`` rad
        (default: the current one), at rest, and hold them there."""
        c = self.client
        if spread is not None:
            self.spread = float(np.clip(spread, *self.hand.spread_range))
        for j in self.spread_joints:
            c.resetJointState(self.body, j, self.spread, 0.0)
        for j in self.proximal:
            c.resetJointState(self.body, j, self.hand.proximal_range[0], 0.0)
        for j in self.distal:
            c.resetJointState(self.body, j, self.hand.distal_range[0], 0.0)
        self.open()

    # -- motors --------------------------------------------------------------------------------------------
    def _drive(self, j: int, target: float, force: float, speed: float) -> None:
        h = self.hand
        self.client.setJointMotorControl2(self.body, j, p.POSITION_CONTROL, targetPosition=float(target),
                                          force=force, maxVelocity=speed, positionGain=h.position_gain,
                                          velocityGain=h.velocity_gain)

    def set_spread(self, spread: float) -> None:
        """Both spread joints to ``spread`` rad (clipped to the range): the software mimic."""
        self.spread = float(np.clip(spread, *self.hand.spread_range))
        for j in self.spread_joints:
            self._drive(j, self.spread, self.hand.spread_torque, self.hand.spread_speed)

    def _flex(self, proximal: float, distal: float) -> None:
        h = self.hand
        self.set_spread(self.spread)
        for j in self.proximal:
            self._drive(j, proximal, h.proximal_torque, h.close_speed)
        for j in self.distal:
            self._drive(j, distal, h.distal_torque, h.close_speed * h.coupling)

    def open(self) -> None:
        """Drive every flexion joint to the start of its range (the open hand; :meth:`grip` stops holding)."""
        self._held = None
        self._flex(self.hand.proximal_range[0], self.hand.distal_range[0])

    def close(self) -> None:
        """Drive every flexion joint towards its closed limit with its torque limit; :meth:`grip`, called after
        every physics step from then on, stops each link where contact stalls it (the caller steps the
        simulation)."""
        self._flex(self.hand.proximal_range[1], self.hand.distal_range[1])
        self._held, self._steps = np.zeros((3, 2), bool), 0

    def grip(self) -> None:
        """Stop each closing proximal link that contact has stalled (:class:`ThreeFingerHand`'s ``stall_*``):
        its target becomes ``hold_squeeze`` rad past the angle of the stall, with its torque limit. A stalled
        distal link (a blocked fingertip) stops its proximal link too and goes on pressing with its own torque;
        a stalled proximal link leaves the distal one closing (Barrett's breakaway). Does nothing before
        :meth:`close` or after :meth:`open`."""
        h, c = self.hand, self.client
        held = self._held
        if held is None or held.all():
            return
        self._steps += 1
        if self._steps < h.stall_steps:
            return
        states = c.getJointStates(self.body, list(self.proximal + self.distal))
        q = np.array([x[0] for x in states]).reshape(2, 3).T
        v = np.array([x[1] for x in states]).reshape(2, 3).T
        slow = v < h.stall_speed * h.close_speed * np.array([1.0, h.coupling])
        for k, (jp, jd) in enumerate(zip(self.proximal, self.distal, strict=True)):
            tip = not held[k, 1] and slow[k, 1] and bool(c.getContactPoints(bodyA=self.body, linkIndexA=jd))
            base = not held[k, 0] and (tip or slow[k, 0] and bool(c.getContactPoints(bodyA=self.body,
                                                                                        linkIndexA=jp)))
            if base:
                self._drive(jp, min(q[k, 0] + h.hold_squeeze, h.proximal_range[1]), h.proximal_torque,
                            h.close_speed)
                held[k, 0] = True
            if tip:
                held[k, 1] = True

    # -- state ---------------------------------------------------------------------------------------------
    def flexion(self) -> np.ndarray:
        """Joint angles ``(3, 2)`` rad: proximal and distal of F1, F2, F3."""
        s = self.client.getJointStates(self.body, list(self.proximal + self.distal))
        q = np.array([x[0] for x in s])
        return np.column_stack([q[:3], q[3:]])

    def set_flexion(self, proximal: float, distal: float | None = None) -> None:
        """Teleport every finger to ``proximal`` rad (``distal`` default: coupled) and hold it there."""
        h = self.hand
        distal = min(h.coupling * proximal, h.distal_range[1]) if distal is None else distal
        for j in self.proximal:
            self.client.resetJointState(self.body, j, proximal, 0.0)
        for j in self.distal:
            self.client.resetJointState(self.body, j, distal, 0.0)
        self._flex(proximal, distal)

    def finger_tip_positions(self) -> np.ndarray:
        """World positions ``(3, 3)`` of the fingertip spheres' centres (F1, F2, F3)."""
        out = []
        for j in self.distal:
            ls = self.client.getLinkState(self.body, j, computeForwardKinematics=True)
            T = pose_matrix(ls[4], ls[5])
            out.append(T[:3, 3] + T[:3, 2] * self.hand.tip_length)
        return np.array(out)

    def touching(self, body: int, tips_only: bool = False) -> tuple[bool, bool, bool]:
        """Whether each finger (its distal link only, with ``tips_only``) touches ``body``."""
        c = self.client
        links = [(d,) if tips_only else (q, d) for q, d in zip(self.proximal, self.distal, strict=True)]
        return tuple(any(c.getContactPoints(self.body, body, j, -1) for j in f) for f in links)


class Hand(Fingers):
    """The free-floating hand in a client, its palm held by a fixed constraint (parked far away when idle)."""

    PARK = (0.0, 0.0, 2.0)

    def __init__(self, client: BulletClient, hand: ThreeFingerHand = ThreeFingerHand(), hold_force: float = 400.0):
        super().__init__(client, load(client, hand, self.PARK), hand)
        self.hold_force = hold_force
        # the base's frame in PyBullet is its centre of mass, behind the palm face
        self.com = np.array(client.getDynamicsInfo(self.body, -1)[3])
        self.constraint = client.createConstraint(self.body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0],
                                                  (-self.com).tolist(), list(self.PARK))
        client.changeConstraint(self.constraint, maxForce=hold_force, erp=0.9)
        self.open()

    def place(self, pose: HandPose, spread: float | None = None) -> None:
        """Teleport the hand (at rest, fingers open: proximal joints at the start of their range, distal at 0) to
        ``pose`` with the fingers at ``spread`` rad."""
        c = self.client
        quat = matrix_to_quat(pose.rotation)
        c.resetBasePositionAndOrientation(self.body, (pose.position + pose.rotation @ self.com).tolist(), quat)
        c.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        self.reset_open(spread)
        c.changeConstraint(self.constraint, pose.position.tolist(), quat, maxForce=self.hold_force, erp=0.9)

    def move(self, pose: HandPose) -> None:
        """Drive the palm towards ``pose`` (the constraint's target)."""
        self.client.changeConstraint(self.constraint, np.asarray(pose.position).tolist(),
                                     matrix_to_quat(pose.rotation), maxForce=self.hold_force, erp=0.9)

    def pose(self) -> HandPose:
        pos, quat = self.client.getBasePositionAndOrientation(self.body)
        T = pose_matrix(pos, quat)
        return HandPose(T[:3, 3] - T[:3, :3] @ self.com, T[:3, :3])

    def remove(self) -> None:
        self.client.removeConstraint(self.constraint)
        self.client.removeBody(self.body)


# ------------------------------------------------------------------------------------------------------- trials
@dataclass(frozen=True)
class HandTrialConfig:
    """One grasp with the hand (seconds, metres, degrees), as :class:`grasplib.sim.labelling.GripperTrialConfig`
    for the parallel gripper; ``close_time`` is longer, the fingers turning through their arcs. ``shake_time`` 0
    skips the shake; perturbations (``sigma_*``) apply only when :func:`execute_grasp` is given a generator."""

    pregrasp: float = 0.10
    approach_time: float = 0.3
    dwell_time: float = 0.1
    close_time: float = 0.6
    lift: float = 0.20
    lift_time: float = 0.4
    shake_time: float = 0.0
    shake_amplitude: float = 0.02
    shake_angle: float = 15.0
    shake_frequency: float = 3.0
    hold_time: float = 0.3
    held_height: float = 0.10
    sigma_position: float = 0.004
    sigma_depth: float = 0.003
    sigma_angle: float = 5.0


def perturb(pose: HandPose, rng: np.random.Generator, config: HandTrialConfig = HandTrialConfig()) -> HandPose:
    """A small random perturbation of ``pose`` drawn as :func:`grasplib.sim.labelling.perturb` draws it (4
    numbers: offsets across and along the approach, a turn about it)."""
    dx, dy, dz = rng.normal(0.0, [config.sigma_position, config.sigma_position, config.sigma_depth])
    da = np.radians(rng.normal(0.0, config.sigma_angle))
    R = pose.rotation
    c, s = np.cos(da), np.sin(da)
    return HandPose(pose.position + R @ np.array([dx, dy, dz]), R @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))


def execute_grasp(world_or_client: World | BulletClient, body: int, pose: HandPose, spread: float,
                  config: HandTrialConfig = HandTrialConfig(), hand: Hand | None = None,
                  rng: np.random.Generator | None = None, observer=None) -> tuple[bool, str]:
    """One grasp of ``body`` from the current state: pregrasp ``config.pregrasp`` back along the approach →
    approach → close → lift straight up → shake (if ``shake_time``) → hold. Returns ``(success, reason)``,
    ``reason`` one of :data:`grasplib.sim.labelling.REASONS`; success means ``body`` rose ``held_height`` and a
    finger still touches it. ``hand`` defaults to a new :class:`Hand`, removed afterwards; ``rng`` perturbs the
    pose (:func:`perturb`); ``observer(stage, t)`` is called after every physics step."""
    if isinstance(world_or_client, World):
        c, dt = world_or_client.client, world_or_client.dt
    else:
        c = world_or_client
        dt = c.getPhysicsEngineParameters()["fixedTimeStep"]
    own = hand is None
    hand = Hand(c) if own else hand
    if rng is not None:
        pose = perturb(pose, rng, config)
    try:
        return _run(c, dt, hand, body, pose, spread, config, observer)
    finally:
        if own:
            hand.remove()


def _run(c, dt, hand: Hand, body: int, pose: HandPose, spread: float, config: HandTrialConfig, observer):
    clock = [0]

    def steps(stage: str, seconds: float, motion=None) -> None:
        n = max(1, int(round(seconds / dt)))
        for k in range(1, n + 1):
            if motion is not None:
                motion(k / n)
            c.stepSimulation()
            hand.grip()  # closing links stop where contact stalls them
            clock[0] += 1
            if observer is not None:
                observer(stage, clock[0] * dt)

    pre = pose.moved(-pose.approach * config.pregrasp)
    hand.place(pre, spread)
    c.performCollisionDetection()
    if c.getContactPoints(bodyA=hand.body):
        return False, "pregrasp_collision"
    z0 = c.getBasePositionAndOrientation(body)[0][2]
    steps("approach", config.approach_time, lambda s: hand.move(pre.moved((pose.position - pre.position) * _smooth(s))))
    steps("approach", config.dwell_time)  # the constraint lags a moving target: let it arrive
    hand.close()
    steps("close", config.close_time)
    if not any(hand.touching(body)):
        return False, "no_contact"
    up = np.array([0.0, 0.0, config.lift])
    steps("lift", config.lift_time, lambda s: hand.move(pose.moved(up * _smooth(s))))

    def held() -> bool:
        return c.getBasePositionAndOrientation(body)[0][2] - z0 > config.held_height and any(hand.touching(body))

    if not held():
        return False, "dropped_in_lift"
    top = pose.moved(up)
    if config.shake_time > 0:
        def shake(s: float) -> None:
            phase = np.sin(2 * np.pi * config.shake_frequency * s * config.shake_time)
            a = np.radians(config.shake_angle) * phase
            Rs = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
            hand.move(HandPose(top.position + np.array([config.shake_amplitude * phase, 0, 0]), Rs @ top.rotation))
        steps("shake", config.shake_time, shake)
        hand.move(top)
    steps("hold", config.hold_time)
    return (True, "ok") if held() else (False, "dropped_in_shake")


# -------------------------------------------------------------------------------------------------------- meshcat
def draw_hand(vis, pose: HandPose, spread: float, flexion: float = 0.0,
              hand: ThreeFingerHand = ThreeFingerHand()) -> None:
    """Draw the hand at ``pose`` with ``spread`` and coupled ``flexion`` under ``vis`` (cleared first), one node
    per link and shape as :func:`grasplib.sim.meshcat_bridge.show` names them: the hand is built in a scratch
    client and its shapes come from :func:`grasplib.sim.meshcat_bridge.body_shapes`."""
    from . import meshcat_bridge as mb  # meshcat only when drawing

    client = make_client()
    try:
        h = Hand(client, hand)
        h.place(pose, spread)
        h.set_flexion(flexion)
        vis.delete()
        counts: dict[int, int] = {}
        for link, geom, mat, T in mb.body_shapes(client, h.body, "visual"):
            if link == -1:
                world_T_com = pose_matrix(*client.getBasePositionAndOrientation(h.body))
            else:
                ls = client.getLinkState(h.body, link, computeForwardKinematics=True)
                world_T_com = pose_matrix(ls[0], ls[1])
            k = counts.get(link, 0)
            counts[link] = k + 1
            node = vis[f"link{link + 1:02d}"][f"shape{k:02d}"]
            node.set_object(geom, mat)
            node.set_transform(world_T_com @ T)
    finally:
        client.disconnect()
