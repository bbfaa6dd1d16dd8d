"""Finger clearance on the depth map (grasplib.clearance): constructed scenes against a box-shaped gripper whose
geometry is known exactly, and the Panda's profile measured on its URDF."""

import numpy as np
import pytest

from grasplib import clearance as C

CELL = 0.002
TIP, HAND = 0.010, -0.040  # fingertips 10 mm beyond the TCP, the hand's underside 40 mm behind it
PAD_X, PAD_T = 0.010, 0.010  # pads ±10 mm along x, 10 mm thick along the closing direction


def box_gripper(opening: float) -> C.GripperProfile:
    """A hand |x| < 30 mm, |y| < 100 mm and two pads from ±opening/2 outwards."""
    x0, y0 = -0.05, -0.12
    xs = x0 + (np.arange(50) + 0.5) * CELL
    ys = y0 + (np.arange(120) + 0.5) * CELL
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    lead = np.where((np.abs(X) < 0.03) & (np.abs(Y) < 0.10), HAND, -np.inf)
    pads = (np.abs(X) < PAD_X) & (np.abs(Y) >= opening / 2) & (np.abs(Y) < opening / 2 + PAD_T)
    lead[pads] = TIP
    return C.GripperProfile(opening, CELL, x0, y0, lead, PAD_X)


def slab(x, y, z, step=0.001):
    """Points of a horizontal surface at approach coordinate ``z`` over ``x``, ``y`` ranges (TCP frame)."""
    X, Y = np.meshgrid(np.arange(*x, step), np.arange(*y, step), indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])


TABLE_Z = 0.020  # the table 20 mm beyond the TCP
TABLE = slab((-0.06, 0.06), (-0.13, 0.13), TABLE_Z)
OPENINGS = [box_gripper(o) for o in (0.08, 0.07, 0.06, 0.05)]


def test_advance_is_the_gap_to_the_nearest_point_in_an_occupied_column():
    g = box_gripper(0.08)
    assert C.advance(TABLE, g) == pytest.approx(TABLE_Z - TIP)
    assert C.advance(np.array([[0.0, 0.0, -0.01]]), g) == pytest.approx(-0.01 - HAND)  # under the hand
    assert C.advance(np.array([[0.0, 0.2, -0.5]]), g) == float("inf")  # outside every column


def test_a_box_between_the_open_pads_is_clear_at_full_opening():
    box = slab((-0.02, 0.02), (-0.025, 0.025), -0.02)  # 5 cm across the closing direction, top 2 cm above the TCP
    pl, why = C.plan(np.vstack([TABLE, box]), OPENINGS)
    assert why == "" and pl.opening == 0.08 and pl.shift == 0.0
    assert pl.engagement == pytest.approx(TIP + 0.02)


def test_a_neighbour_under_the_open_finger_narrows_the_opening():
    box = slab((-0.02, 0.02), (-0.025, 0.025), -0.02)
    # a neighbour from 47 mm to the side, its top 30 mm above the TCP (below the hand): the 80 mm pads land on it
    wall = slab((-0.03, 0.03), (0.047, 0.07), -0.03)
    pl, _ = C.plan(np.vstack([TABLE, box, wall]), OPENINGS)
    assert pl.opening == pytest.approx(0.07) and pl.shift == 0.0


def test_a_tall_object_lifts_the_tcp_until_the_hand_clears_it():
    tall = slab((-0.01, 0.01), (-0.02, 0.02), -0.07)  # top 70 mm above the TCP, the hand 40 mm behind it
    pl, _ = C.plan(np.vstack([TABLE, tall]), OPENINGS, margin=0.002)
    assert pl.shift == pytest.approx(-0.07 - HAND - 0.002)
    assert pl.engagement == pytest.approx(TIP + pl.shift + 0.07)


def test_an_object_wider_than_the_gripper_is_refused_with_the_reason():
    wide = slab((-0.03, 0.03), (-0.06, 0.06), -0.02)  # 12 cm across: every pad lands on its top
    pl, why = C.plan(np.vstack([TABLE, wide]), OPENINGS)
    assert pl is None and "no opening clears" in why and "80 mm" in why


def test_the_bare_table_offers_nothing_to_grasp():
    pl, why = C.plan(TABLE, OPENINGS)
    assert pl is None and "fingertips stop" in why


def test_a_flat_object_needs_only_half_its_height_of_engagement():
    table_z = TIP + 0.002  # the pads can go no deeper than the planned pose: they stop 2 mm (the margin) short
    table = slab((-0.06, 0.06), (-0.13, 0.13), table_z)
    spoon = slab((-0.01, 0.01), (-0.01, 0.01), table_z - 0.008)  # 8 mm tall: the pads pass its top by 6 mm
    pl, why = C.plan(np.vstack([table, spoon]), OPENINGS, engagement=0.01)
    assert why == "" and pl.shift == 0.0 and pl.engagement == pytest.approx(0.006)
    coin = slab((-0.01, 0.01), (-0.01, 0.01), table_z - 0.003)  # 3 mm tall: 1 mm of pad on it, half is 1.5 mm
    pl, why = C.plan(np.vstack([table, coin]), OPENINGS, engagement=0.01)
    assert pl is None and "fingertips stop 1.0 mm past the top" in why


def test_an_object_the_sensor_cannot_see_is_grasped_on_the_fingers_paths_alone():
    # a dark bar 4 cm across the closing direction, 1 cm wide: the sensor returned nothing there, so its pixels
    # sit on the table (where their rays meet it), marked unseen; the table itself is the known support
    # each point of the 1 mm grid stands for 1 mm²
    bar = ((np.abs(TABLE[:, 0]) < 0.005) & (np.abs(TABLE[:, 1]) < 0.02)) * 1e-6
    pl, why = C.plan(TABLE, OPENINGS, table=np.ones(len(TABLE), bool), unseen=bar)
    assert why == "" and pl.opening == 0.08 and pl.shift == 0.0 and np.isnan(pl.engagement)
    # the same table seen in full is empty between the pads at every opening
    pl, why = C.plan(TABLE, OPENINGS, table=np.ones(len(TABLE), bool))
    assert pl is None and why.count("nothing between the pads") == len(OPENINGS)
    # a few dropped pixels (less than UNSEEN_SHARE of the space between the pads) are not an object
    speck = ((np.abs(TABLE[:, 0]) < 0.002) & (np.abs(TABLE[:, 1]) < 0.002)) * 1e-6
    assert C.plan(TABLE, OPENINGS, table=np.ones(len(TABLE), bool), unseen=speck)[0] is None
    # an unseen object does not make the fingers' paths clear: a neighbour under the 80 mm pads still narrows it
    wall = slab((-0.03, 0.03), (0.047, 0.07), -0.03)
    pts = np.vstack([TABLE, wall])
    is_table = np.arange(len(pts)) < len(TABLE)
    pl, _ = C.plan(pts, OPENINGS, table=is_table, unseen=np.concatenate([bar, np.zeros(len(wall))]))
    assert pl.opening == pytest.approx(0.07)
    # only the unseen points are needed, not the seen table around them
    pl, why = C.plan(TABLE[bar > 0], OPENINGS, table=np.ones(int((bar > 0).sum()), bool), unseen=bar[bar > 0])
    assert why == "" and pl.opening == 0.08
    with pytest.raises(ValueError, match="one entry per point"):
        C.plan(TABLE, OPENINGS, table=np.ones(3, bool))


def test_non_finite_points_are_ignored_and_no_profile_is_an_error():
    box = slab((-0.02, 0.02), (-0.025, 0.025), -0.02)
    nan = np.full((5, 3), np.nan)
    assert C.plan(np.vstack([TABLE, box, nan]), OPENINGS)[0] == C.plan(np.vstack([TABLE, box]), OPENINGS)[0]
    with pytest.raises(ValueError, match="profile"):
        C.plan(TABLE, [])


def test_the_panda_profile_matches_its_urdf():
    from grasplib.sim.ik import Kinematics

    kin = Kinematics()
    try:
        q = np.array(kin.rest)
        before = kin.fk(q)
        wide, narrow = kin.gripper_profile(0.08), kin.gripper_profile(0.04)
        np.testing.assert_allclose(kin.fk(q), before)  # measuring leaves the kinematic copy as it was
    finally:
        kin.close()
    assert 0.005 < wide.tip < 0.012 and wide.tip == pytest.approx(narrow.tip, abs=1e-4)
    assert 0.008 <= wide.pad_half_width <= 0.016
    ys = wide.y0 + (np.arange(wide.lead.shape[1]) + 0.5) * wide.cell
    for prof in (wide, narrow):
        tips = np.abs(ys[np.any(prof.lead > prof.tip - 0.003, axis=0)])
        assert tips.min() == pytest.approx(prof.opening / 2, abs=0.003)  # the pads' inner faces
    centre = wide.lead[wide.lead.shape[0] // 2, len(ys) // 2]
    assert -0.045 < centre < -0.03  # between the pads only the hand's underside, about 38 mm behind the TCP


def test_inflating_the_profile_catches_a_surface_beside_the_pad():
    g = box_gripper(0.08)
    rim = np.array([[0.0, 0.038, -0.01]])  # 2 mm inside the pad's inner face, above the fingertips
    assert C.advance(rim, g) == pytest.approx(-0.01 - HAND)  # only the hand is over it
    assert C.advance(rim, g.inflated(0.004)) == pytest.approx(-0.01 - TIP)  # the grown pad meets it
    assert g.inflated(0.0) is g
