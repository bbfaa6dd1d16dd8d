"""The geometry convention of grasplib.rectangles, pinned: conversions, the Jiang rotation, exact overlaps."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasplib import rectangles as R

finite = dict(allow_nan=False, allow_infinity=False)
params_st = st.tuples(
    st.floats(-50, 700, **finite), st.floats(-50, 500, **finite), st.floats(-np.pi / 2, np.pi / 2 - 1e-6, **finite),
    st.floats(1, 200, **finite), st.floats(1, 200, **finite),
)


def box(x0, y0, w, h, theta=0.0):
    """Centre-form rectangle of opening w (along x when theta=0) and jaw h, upper-left at (x0, y0)."""
    return np.array([[x0 + w / 2, y0 + h / 2, theta, w, h]])


def test_centre_to_corners_order_follows_the_convention():
    c = R.centre_to_corners(box(0, 0, 4, 2))[0]
    np.testing.assert_allclose(c, [[0, 0], [4, 0], [4, 2], [0, 2]])
    # v0→v1 is the closing direction (opening width), v1→v2 a plate (jaw size)
    assert np.linalg.norm(c[1] - c[0]) == 4 and np.linalg.norm(c[2] - c[1]) == 2


@settings(max_examples=200, deadline=None)
@given(params_st)
def test_centre_corners_round_trip(p):
    back = R.corners_to_centre(R.centre_to_corners(np.array(p)))[0]
    np.testing.assert_allclose(back[[0, 1, 3, 4]], np.array(p)[[0, 1, 3, 4]], atol=1e-7)
    assert R.angle_difference(back[2], p[2]) < 1e-7


def test_angle_wrap_and_half_turn_symmetry():
    t = np.linspace(-10, 10, 101)
    w = R.wrap_angle(t)
    assert np.all(w >= -np.pi / 2) and np.all(w < np.pi / 2)
    np.testing.assert_allclose(R.angle_difference(t, t + np.pi), 0, atol=1e-12)
    assert R.angle_difference(0.0, np.pi / 2) == pytest.approx(np.pi / 2)
    # a rectangle and its half-turned copy have the same centre form
    a = box(10, 10, 30, 12, 0.3)
    b = a.copy()
    b[0, 2] += np.pi
    np.testing.assert_allclose(R.corners_to_centre(R.centre_to_corners(b)), R.corners_to_centre(
        R.centre_to_corners(a)), atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(params_st, st.sampled_from([(480, 640), (120, 160), (1024, 1024), (37, 91)]))
def test_jiang_round_trip(p, shape):
    p = np.array(p)
    back = R.from_jiang(R.to_jiang(p, shape), shape)[0]
    np.testing.assert_allclose(back[[0, 1, 3, 4]], p[[0, 1, 3, 4]], atol=1e-6)
    assert R.angle_difference(back[2], p[2]) < 1e-9


@pytest.mark.parametrize("theta_deg", [-90, -75, -45, -15, 0, 15, 30, 60, 75])
def test_rotation_turns_the_closing_direction_into_rows(theta_deg):
    theta = np.radians(theta_deg)
    A, (rows, cols) = R.rotation(theta, (480, 640))
    u = np.array([np.cos(theta), np.sin(theta)])
    np.testing.assert_allclose(A[:, :2] @ u, [0, 1], atol=1e-12)
    # the canvas holds the whole image: all four image corners land inside it
    corners = np.array([[-0.5, -0.5], [639.5, -0.5], [639.5, 479.5], [-0.5, 479.5]]) @ A[:, :2].T + A[:, 2]
    assert corners.min() >= -0.5 - 1e-6 and corners[:, 0].max() <= cols - 0.5 + 1e-6
    assert corners[:, 1].max() <= rows - 0.5 + 1e-6
    # a Jiang rectangle's rows r..r+n-1 are exactly the rectangle's extent in the rotated image
    p = np.array([[300.0, 200.0, theta, 40.0, 16.0]])
    r, c, n, m, _ = R.to_jiang(p, (480, 640))[0]
    rc = R.centre_to_corners(p)[0] @ A[:, :2].T + A[:, 2]
    np.testing.assert_allclose([rc[:, 1].min(), rc[:, 1].max()], [r - 0.5, r + n - 0.5], atol=1e-9)
    np.testing.assert_allclose([rc[:, 0].min(), rc[:, 0].max()], [c - 0.5, c + m - 0.5], atol=1e-9)


def test_rotation_matches_opencv_warp():
    img = np.zeros((48, 64), np.float32)
    img[10, 20] = 1.0  # pixel at x=20, y=10
    A, (rows, cols) = R.rotation(np.radians(30), img.shape)
    out = cv2.warpAffine(img, A, (cols, rows), flags=cv2.INTER_LINEAR)
    y, x = np.unravel_index(np.argmax(out), out.shape)
    expected = A[:, :2] @ [20, 10] + A[:, 2]
    assert abs(x - expected[0]) <= 1 and abs(y - expected[1]) <= 1
    # and the centroid of the warped mass sits exactly at the mapped point
    yy, xx = np.indices(out.shape)
    np.testing.assert_allclose([(xx * out).sum() / out.sum(), (yy * out).sum() / out.sum()], expected, atol=0.1)


def test_exact_areas_of_hand_computed_cases():
    a = R.centre_to_corners(box(0, 0, 4, 2))
    assert R.area(a)[0] == 8
    # a unit-offset copy: overlap 3 × 1
    b = R.centre_to_corners(box(1, 1, 4, 2))
    assert R.intersection_area(a, b)[0, 0] == pytest.approx(3.0, abs=1e-12)
    assert R.iou(a, b)[0, 0] == pytest.approx(3 / 13, abs=1e-12)
    # a 45°-rotated square of side s centred on an axis-aligned square of side s: octagon of area 2(√2−1)s²
    s = 2.0
    sq = R.centre_to_corners([[0, 0, 0, s, s]])
    diamond = R.centre_to_corners([[0, 0, np.pi / 4, s, s]])
    assert R.intersection_area(sq, diamond)[0, 0] == pytest.approx(2 * (np.sqrt(2) - 1) * s * s, rel=1e-12)
    # disjoint rectangles
    far = R.centre_to_corners(box(100, 100, 4, 2))
    assert R.iou(a, far)[0, 0] == 0


@settings(max_examples=100, deadline=None)
@given(st.lists(params_st, min_size=1, max_size=4), st.lists(params_st, min_size=1, max_size=4))
def test_overlap_identity_symmetry_and_bounds(pa, pb):
    a, b = R.centre_to_corners(np.array(pa)), R.centre_to_corners(np.array(pb))
    np.testing.assert_allclose(np.diag(R.iou(a, a)), 1, atol=1e-9)
    np.testing.assert_allclose(R.iou(a, b), R.iou(b, a).T, atol=1e-9)
    i = R.iou(a, b)
    assert np.all(i >= 0) and np.all(i <= 1 + 1e-9)
    cov = R.coverage(a, b)
    assert np.all(cov >= i - 1e-9) and np.all(cov <= 1 + 1e-9)


def test_shape_errors_are_clear():
    with pytest.raises(ValueError, match=r"\(N, 4, 2\)"):
        R.corners_to_centre(np.zeros((3, 3, 2)))
    with pytest.raises(ValueError, match=r"\(N, 5\)"):
        R.centre_to_corners(np.zeros((2, 4)))
