"""The three-finger hand (grasplib.sim.three_finger): its URDF, closing on an object and on air, lifting, the
clearance check on seen points, contact triples to poses, drawing, determinism."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from grasplib.sim import meshcat_bridge as mb
from grasplib.sim import three_finger as tf
from grasplib.sim import three_finger_plan as tp
from grasplib.sim._pybullet import p
from grasplib.sim.world import WorldConfig, create_world

HAND = tf.ThreeFingerHand()
CENTRE = np.array([0.05, -0.03])  # where the test cylinder stands on the table


def cylinder_scene(diameter: float = 0.05, height: float = 0.10):
    world = create_world(WorldConfig(floor=False))
    c = world.client
    col = c.createCollisionShape(p.GEOM_CYLINDER, radius=diameter / 2, height=height)
    body = c.createMultiBody(0.15, col, -1, basePosition=[*CENTRE, height / 2])
    c.changeDynamics(body, -1, lateralFriction=0.8)
    world.settle([body])
    return world, body


def triple(diameter: float, angle: float, height: float = 0.05) -> np.ndarray:
    """Contacts on a standing cylinder: the pair at ±``angle`` (degrees) from ``+x``, the lone one opposite."""
    r, a = diameter / 2, np.radians(angle)
    pts = np.array([[r * np.cos(a), r * np.sin(a)], [r * np.cos(a), -r * np.sin(a)], [-r, 0.0]]) + CENTRE
    return np.column_stack([pts, np.full(3, height)])


def test_the_urdf_loads_with_its_joints_limits_and_valid_inertias():
    ET.fromstring(urdf_text := tf.urdf(HAND))  # well-formed
    assert urdf_text.count("<joint ") == 8
    world = create_world(WorldConfig(floor=False))
    c = world.client
    body = tf.load(c, HAND)
    info = {c.getJointInfo(body, j)[1].decode(): c.getJointInfo(body, j) for j in range(c.getNumJoints(body))}
    expected = {"spread": (HAND.spread_range, HAND.spread_torque), "proximal": (HAND.proximal_range,
                HAND.proximal_torque), "distal": (HAND.distal_range, HAND.distal_torque)}
    names = {f"{k}_{j}" for k in ("f1", "f2") for j in expected} | {"f3_proximal", "f3_distal"}
    assert set(info) == names
    for name, i in info.items():
        (lo, hi), torque = expected[name.split("_")[1]]
        assert i[2] == p.JOINT_REVOLUTE
        assert (i[8], i[9], i[10]) == pytest.approx((lo, hi, torque))
    for link in range(-1, c.getNumJoints(body)):
        d = c.getDynamicsInfo(body, link)
        inertia = np.array(d[2])
        # positive, and each principal moment at most the sum of the other two
        assert d[0] > 0 and np.all(inertia > 0) and np.all(inertia.sum() - inertia >= inertia)
    world.close()


def grasp_cylinder(watch, config: tf.HandTrialConfig | None = None):
    """The 5 cm test cylinder grasped from the triple at ±30°; ``watch(hand, body)`` is taken once, as the lift
    starts. Returns ``(world, body, hand, grasp, (ok, why), watched)``."""
    world, body = cylinder_scene(0.05)
    g = tp.contacts_to_pose(triple(0.05, 30.0))
    hand = tf.Hand(world.client)
    watched = []

    def observer(stage, t):
        if stage == "lift" and not watched:
            watched.append(watch(hand, body))

    result = tf.execute_grasp(world, body, g.pose, g.spread, config or tf.HandTrialConfig(), hand=hand,
                              observer=observer)
    return world, body, hand, g, result, watched


def test_closing_on_a_5cm_cylinder_touches_it_with_three_fingertips_and_lifts_it():
    world, body, hand, _, (ok, why), tips_after_close = grasp_cylinder(lambda h, b: h.touching(b, tips_only=True))
    assert tips_after_close == [(True, True, True)]
    assert (ok, why) == (True, "ok")
    assert world.client.getBasePositionAndOrientation(body)[0][2] > 0.05 + 0.15  # lifted with the hand
    assert hand.touching(body, tips_only=True) == (True, True, True)
    world.close()


def test_the_fingers_stop_where_they_meet_the_cylinder_and_hold_it_through_lift_and_shake():
    config = tf.HandTrialConfig(shake_time=0.4, hold_time=0.2)
    world, body, hand, g, result, closed = grasp_cylinder(lambda h, b: h.flexion(), config)
    assert result == (True, "ok")
    # each proximal joint stopped by contact, within the hold's squeeze of where its fingertip meets the cylinder,
    # far from its limit; no distal joint pushed out of its range
    assert np.all(np.abs(closed[0][:, 0] - g.flexion) < HAND.hold_squeeze + 0.05)
    assert np.all(hand.flexion()[:, 0] < g.flexion + HAND.hold_squeeze + 0.05)
    q = hand.flexion()[:, 1]
    assert np.all((q > HAND.distal_range[0] - 0.02) & (q < HAND.distal_range[1] + 0.02))
    world.close()
    # and under the trials' perturbations, the cylinder is held nearly every time
    held = 0
    for seed in range(5):
        world, body = cylinder_scene(0.05)
        ok, _ = tf.execute_grasp(world, body, g.pose, g.spread, config, rng=np.random.default_rng(seed))
        held += ok
        world.close()
    assert held >= 4


def test_closing_on_air_closes_every_finger_fully():
    world = create_world(WorldConfig(floor=False))
    hand = tf.Hand(world.client)
    hand.place(tf.HandPose.from_approach([0.0, 0.0, 0.6], [0.0, 0.0, -1.0]), 0.4)
    hand.close()
    world.step(int(1.5 / world.dt))
    q = hand.flexion()
    assert q[:, 0] == pytest.approx(np.full(3, HAND.proximal_range[1]), abs=0.02)
    assert q[:, 1] == pytest.approx(np.full(3, HAND.distal_range[1]), abs=0.02)
    world.close()


def _slab(x, y, z, step=0.002):
    X, Y = np.meshgrid(np.arange(*x, step), np.arange(*y, step), indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])


def test_clearance_refuses_a_hand_posed_into_the_table_and_passes_one_above_a_small_box():
    table = _slab((-0.2, 0.2), (-0.2, 0.2), 0.0)
    box = _slab((-0.015, 0.015), (-0.015, 0.015), 0.03)  # the top of a 3 cm box
    tips = float(HAND.tip_path(HAND.proximal_range[0])[1]) + HAND.finger_radius  # the open fingertips' reach
    above = tf.HandPose.from_approach([0.0, 0.0, tips + 0.01], [0.0, 0.0, -1.0], roll=0.2)
    into = tf.HandPose.from_approach([0.0, 0.0, tips - 0.02], [0.0, 0.0, -1.0], roll=0.2)
    ok, why = tp.plan_clearance(above.to_hand(np.vstack([table, box])), HAND, 0.5)
    assert why == "" and ok.shift == 0.0 and ok.engagement == pytest.approx(0.02)
    no, why = tp.plan_clearance(into.to_hand(table), HAND, 0.5)
    assert no is None and "fingertips pass" in why
    no, why = tp.plan_clearance(into.to_hand(np.vstack([table, box])), HAND, 0.5, max_shift=0.0)
    assert no is None and "meets the surface" in why
    # a neighbour's top in F3's column, 5 cm in front of the palm (hand frame): that finger cannot pass it
    k, _ = HAND.knuckles(0.5)
    wall = _slab((k[2, 0] - 0.01, k[2, 0] + 0.01), (-0.01, 0.01), 0.05)
    no, why = tp.plan_clearance(np.vstack([above.to_hand(np.vstack([table, box])), wall]), HAND, 0.5,
                                max_shift=0.0)
    assert no is None and "meets the surface" in why


@pytest.mark.parametrize("diameter, angle", [(0.05, 30.0), (0.03, 45.0), (0.08, 20.0), (0.02, 70.0)])
def test_contacts_to_pose_puts_the_fingertips_closing_lines_through_the_contacts(diameter, angle):
    pts = triple(diameter, angle)
    # seen from above with x towards the pair, the hand's +y (F1) is the world's -y: the pair's second point
    assert tp.contacts_to_pose(pts).order == (1, 0, 2)
    pts = pts[[1, 0, 2]]
    g = tp.contacts_to_pose(pts)
    assert g.order == (0, 1, 2)
    assert g.pose.approach == pytest.approx([0.0, 0.0, -1.0])
    assert HAND.spread_range[0] <= g.spread <= HAND.spread_range[1]
    # the physics engine's kinematics: each fingertip at the computed flexion, pushed a finger radius along its
    # closing direction, lands on its contact
    world = create_world(WorldConfig(floor=False))
    hand = tf.Hand(world.client)
    hand.place(g.pose, g.spread)
    hand.set_flexion(g.flexion)
    _, u = HAND.knuckles(g.spread)
    closing = np.column_stack([u, np.zeros(3)]) @ g.pose.rotation.T
    reached = hand.finger_tip_positions() + HAND.finger_radius * closing
    expected = pts[list(g.order)]
    miss = np.linalg.norm(reached - expected, axis=1)
    assert miss == pytest.approx(g.residual, abs=1e-4)
    assert np.all(miss < 0.0015)
    world.close()


def test_contacts_to_pose_with_normals_and_out_of_range_triples():
    pts = triple(0.05, 30.0)
    normals = np.column_stack([(pts - [*CENTRE, 0.05])[:, :2], np.zeros(3)]) / 0.025
    g = tp.contacts_to_pose(pts, normals)
    assert np.all(g.residual < 1e-4)
    with pytest.raises(ValueError, match="wider"):
        tp.contacts_to_pose(triple(0.14, 30.0))
    with pytest.raises(ValueError, match="collinear"):
        tp.contacts_to_pose(np.array([[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0]], float))


def test_draw_hand_draws_every_link():
    vis = mb.offline_visualizer()
    tf.draw_hand(vis["hand"], tf.HandPose.from_approach([0.0, 0.0, 0.2], [0.0, 0.0, -1.0]), 0.5, 0.3)
    links = vis.window.tree["meshcat"]["hand"]
    assert len(links.keys()) == 9  # the palm and eight links
    assert "MeshCat.Viewer" in vis.static_html()


def _perturbed_trial(seed: int):
    world, body = cylinder_scene(0.05)
    g = tp.contacts_to_pose(triple(0.05, 30.0))
    config = tf.HandTrialConfig(shake_time=0.3)
    # a bare client (its time step read from the engine) and a hand made and removed by the call
    out = tf.execute_grasp(world.client, body, g.pose, g.spread, config, rng=np.random.default_rng(seed))
    pos, orn = world.client.getBasePositionAndOrientation(body)
    world.close()
    return out, pos, orn


def test_the_same_seed_gives_the_same_outcome():
    a, b = _perturbed_trial(0), _perturbed_trial(0)
    assert a == b and a[0] == (True, "ok")
