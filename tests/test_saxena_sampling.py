"""Saxena 2008's configuration sampler (grasplib.saxena2008_sampling): the approaches fill the spherical cap with its
area law, the frames are orthonormal, every range holds, the draws are seeded; feasible configurations only when the
table plane is given (none below it, a point under the table counted, the same draws where nothing is refused); the
table's direction and plane from a camera pose and from a cluttered tilted plane; configurations as gripper poses
and image rectangles."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from grasplib import camera as cam
from grasplib.features import saxena as S
from grasplib.frame import Frame, FrameError
from grasplib.saxena2008_sampling import (
    WORLD_TABLE_TOP,
    SamplingConfig,
    contact_pair_configurations,
    feasible,
    image_rectangle,
    max_opening_at,
    pose_table_plane,
    sample_configurations,
    support_plane,
    table_down,
    table_plane,
    to_gripper_pose,
)

K = cam.Intrinsics(525.0, 525.0, 319.5, 239.5, 640, 480)
DOWN = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])  # a tilted camera's view of the table


def _tilts(configs: S.Configuration, down: np.ndarray) -> np.ndarray:
    return np.arccos(np.clip(configs.approach @ down, -1.0, 1.0))


DEFAULT = SamplingConfig()


def _draw(n=20000, hand="parallel", config=DEFAULT, seed=0, points=None):
    pts = np.array([[0.01, -0.02, 0.6]]) if points is None else points
    return sample_configurations(pts, DOWN, n, hand, np.random.default_rng(seed), config).configurations


@pytest.mark.parametrize("max_tilt", [np.pi / 2, np.radians(40.0)])
def test_the_approaches_fill_the_cap_by_its_area_law(max_tilt):
    c = _draw(config=SamplingConfig(max_tilt=max_tilt))
    t = _tilts(c, DOWN)
    assert t.max() <= max_tilt + 1e-9
    # P(tilt ≤ x) = (1 − cos x) / (1 − cos max_tilt): the cap's area up to x over its whole area
    grid = np.linspace(0, max_tilt, 50)
    law = (1 - np.cos(grid)) / (1 - np.cos(max_tilt))
    empirical = (t[None, :] <= grid[:, None]).mean(axis=1)
    assert np.abs(empirical - law).max() < 0.015
    # the azimuth is uniform: the mean approach points straight down into the table
    mean = c.approach.mean(axis=0)
    assert np.degrees(np.arccos(mean @ DOWN / np.linalg.norm(mean))) < 1.0
    assert np.linalg.norm(mean) == pytest.approx((1 + np.cos(max_tilt)) / 2, abs=0.01)  # E[cos tilt]


@pytest.mark.parametrize("hand", S.HANDS)
def test_frames_are_orthonormal_and_rolls_cover_their_range(hand):
    c = _draw(5000, hand)
    R = c.rotation
    assert np.allclose(np.einsum("nji,njk->nik", R, R), np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(R), 1.0)
    # the roll about the approach, from the horizontal closing direction of roll 0
    h = c.approach - np.outer(c.approach @ DOWN, DOWN)
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    g = np.cross(DOWN, h)
    roll = np.arctan2((c.closing * np.cross(c.approach, g)).sum(1), (c.closing * g).sum(1)) % (2 * np.pi)
    top = np.pi if hand == "parallel" else 2 * np.pi
    assert roll.max() < top + 1e-9 and roll.min() >= 0
    assert np.abs(np.sort(roll) / top - (np.arange(len(roll)) + 0.5) / len(roll)).max() < 0.03  # uniform
    flat = _draw(200, hand, SamplingConfig(parallel_roll=(0.0, 0.0), three_finger_roll=(0.0, 0.0)))
    assert np.allclose(flat.closing @ DOWN, 0.0, atol=1e-9)  # roll 0: the closing direction is horizontal


def test_openings_spreads_and_depths_keep_their_ranges():
    cfg = SamplingConfig()
    pts = np.random.default_rng(3).normal(size=(50, 3)) * 0.05 + [0, 0, 0.7]
    for hand in S.HANDS:
        c = _draw(100, hand, cfg, points=pts)
        vol = S.DEFAULT.volume(hand)
        _, opening, spread = cfg.ranges(hand)
        assert len(c) == 5000 and c.hand == hand
        assert np.all(c.opening >= opening[0]) and np.all(c.opening <= opening[1])
        assert np.all(c.opening <= max_opening_at(vol, c.spread) + 1e-12)
        assert np.all(c.spread >= spread[0]) and np.all(c.spread <= spread[1])
        S.check_volume(c, vol)
        # point-major: configuration i·n + j is the j-th about point i, pushed along its approach
        offset = c.centre - np.repeat(pts, 100, axis=0)
        depth = (offset * c.approach).sum(axis=1)
        assert np.allclose(offset, depth[:, None] * c.approach, atol=1e-12)
        assert depth.min() >= cfg.grasp_depth[0] and depth.max() <= cfg.grasp_depth[1]
    assert np.all(_draw(100, "parallel").spread == 0)
    wide = _draw(5000, "three-finger").spread
    assert wide.max() > 1.5 and wide.min() < 0.05
    # the three-finger hand's widest opening at full spread: the pair's knuckles come 4 cm closer to F3
    assert max_opening_at(S.THREE_FINGER, np.pi / 2) == pytest.approx(0.08)


def test_the_draws_are_seeded():
    a, b, c = _draw(50, "three-finger", seed=1), _draw(50, "three-finger", seed=1), _draw(50, "three-finger", seed=2)
    for k in ("centre", "approach", "closing", "opening", "spread"):
        assert np.array_equal(getattr(a, k), getattr(b, k))
        assert not np.array_equal(getattr(a, k), getattr(c, k))
    empty = sample_configurations(np.zeros((0, 3)), DOWN, 3, "parallel", np.random.default_rng(0))
    assert len(empty) == 0 and len(empty.configurations) == 0 and empty.short == 0


# ------------------------------------------------------------------------------------------------ feasibility
OFFSET = 0.7  # the table plane DOWN · p = OFFSET
CLEAR = SamplingConfig().table_clearance


def _heights(configs: S.Configuration) -> np.ndarray:
    """Heights above the table (m) of the hand centre and every fingertip, ``(N, 1 + F)``."""
    pts = np.concatenate([configs.centre[:, None], configs.fingertips()], axis=1)
    return OFFSET - pts @ DOWN


def _near_table(m=40, seed=4) -> np.ndarray:
    """Seen surface points 25 to 60 mm above the table plane: many unconstrained draws reach below it."""
    rng = np.random.default_rng(seed)
    e1 = np.cross(DOWN, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(DOWN, e1)
    a, b = rng.uniform(-0.1, 0.1, (2, m))
    return (OFFSET - rng.uniform(0.025, 0.06, m))[:, None] * DOWN + a[:, None] * e1 + b[:, None] * e2


def test_feasibility_is_every_fingertip_and_the_centre_above_the_table():
    # straight down into the table (DOWN = +z here), closing along x: the tips are level with the centre
    down, offset = np.array([0, 0, 1.0]), 0.7
    for hand in S.HANDS:
        c = S.Configuration([[0, 0, 0.7 - CLEAR - 1e-6], [0, 0, 0.7 - CLEAR + 1e-4]], [[0, 0, 1.0]] * 2,
                            [[1.0, 0, 0]] * 2, [0.05, 0.05], 0.3 if hand == "three-finger" else 0.0, hand)
        assert feasible(c, down, offset).tolist() == [True, False]
        # closing tilted 30° out of the table's plane: one fingertip goes o/2 · sin 30° deeper than the centre
        t = np.radians(30.0)
        tilted = S.Configuration([[0, 0, 0.6]], [[-np.sin(t), 0, np.cos(t)]], [[np.cos(t), 0, np.sin(t)]], [0.08],
                                 0.0, hand)
        low = 0.7 - 0.6 - 0.04 * np.sin(t)  # the deepest fingertip's height
        assert feasible(tilted, down, offset, clearance=low - 1e-6).tolist() == [True]
        assert feasible(tilted, down, offset, clearance=low + 1e-6).tolist() == [False]


@pytest.mark.parametrize("hand", S.HANDS)
def test_no_sampled_fingertip_is_below_the_table(hand):
    pts = _near_table()
    free = sample_configurations(pts, DOWN, 5, hand, np.random.default_rng(0)).configurations
    assert (_heights(free).min(axis=1) < CLEAR).mean() > 0.05  # the unconstrained sampler puts some below
    s = sample_configurations(pts, DOWN, 5, hand, np.random.default_rng(0), table_offset=OFFSET)
    c = s.configurations
    assert _heights(c).min() >= CLEAR - 1e-12 and feasible(c, DOWN, OFFSET).all()
    assert len(c) == 5 * len(pts) and s.short == 0 and np.all(s.counts == 5)
    assert np.array_equal(s.point, np.repeat(np.arange(len(pts)), 5))  # point-major
    assert np.all(s.draws >= 5) and s.draws.max() > 5  # refused draws were replaced
    offset = c.centre - pts[s.point]
    assert np.allclose(offset, (offset * c.approach).sum(1, keepdims=True) * c.approach, atol=1e-12)
    # round 0 is the unconstrained draw: its feasible configurations come first about each point, unchanged
    ok = feasible(free, DOWN, OFFSET).reshape(len(pts), 5)
    for i in range(len(pts)):
        first = free.centre[i * 5:(i + 1) * 5][ok[i]]
        assert np.array_equal(c.centre[s.point == i][:len(first)], first)


def test_a_point_under_the_table_gets_no_configuration_and_is_counted():
    pts = np.vstack([_near_table(3), OFFSET * DOWN + 0.01 * DOWN])  # the last point 1 cm below the table
    config = SamplingConfig(feasible_rounds=4)
    s = sample_configurations(pts, DOWN, 3, "three-finger", np.random.default_rng(2), config, table_offset=OFFSET)
    assert s.counts.tolist() == [3, 3, 3, 0] and s.short == 1 and len(s) == 9
    assert s.draws[3] == 4 * 3  # tried for every round, then given up
    assert 3 not in s.point
    # a table no configuration clears (the camera below it): every point short, nothing kept
    none = sample_configurations(pts, DOWN, 2, "parallel", np.random.default_rng(2), config, table_offset=-1.0)
    assert len(none) == 0 and none.short == 4 and none.counts.tolist() == [0] * 4


def test_feasible_draws_are_seeded_and_a_far_table_changes_nothing():
    pts = _near_table(10)
    a, b, c = (sample_configurations(pts, DOWN, 4, "three-finger", np.random.default_rng(seed), table_offset=OFFSET)
               for seed in (5, 5, 6))
    for k in ("centre", "approach", "closing", "opening", "spread"):
        assert np.array_equal(getattr(a.configurations, k), getattr(b.configurations, k))
        assert not np.array_equal(getattr(a.configurations, k), getattr(c.configurations, k))
    assert np.array_equal(a.point, b.point) and np.array_equal(a.draws, b.draws)
    far = sample_configurations(pts, DOWN, 4, "three-finger", np.random.default_rng(5), table_offset=10.0)
    free = sample_configurations(pts, DOWN, 4, "three-finger", np.random.default_rng(5))
    assert np.array_equal(far.configurations.centre, free.configurations.centre) and np.all(far.draws == 4)
    with pytest.raises(ValueError, match="table_offset"):
        sample_configurations(pts, DOWN, 1, "parallel", np.random.default_rng(0), table_offset=np.nan)
    with pytest.raises(ValueError, match="feasible_rounds"):
        SamplingConfig(feasible_rounds=0)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="max_tilt"):
        SamplingConfig(max_tilt=2.0)
    with pytest.raises(ValueError, match="max_opening"):
        SamplingConfig(parallel_opening=(0.01, 0.1))
    with pytest.raises(ValueError, match="low ≤ high"):
        SamplingConfig(grasp_depth=(0.03, 0.01))
    with pytest.raises(ValueError, match="down"):
        sample_configurations(np.zeros((1, 3)), np.zeros(3), 2, "parallel", np.random.default_rng(0))
    with pytest.raises(ValueError, match="hand"):
        sample_configurations(np.zeros((1, 3)), DOWN, 2, "four-finger", np.random.default_rng(0))
    with pytest.raises(TypeError, match="Generator"):
        sample_configurations(np.zeros((1, 3)), DOWN, 2, "parallel", 0)


# ------------------------------------------------------------------------------------------------ the table
def _frame(depth, **meta) -> Frame:
    return Frame(rgb=np.zeros((K.height, K.width, 3), np.uint8), depth=depth, K=K, meta={"image_id": "t", **meta})


def test_the_table_direction_comes_from_the_camera_pose():
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [170, 15, 40], degrees=True).as_matrix()
    T[:3, 3] = [0.1, 0.0, 0.6]
    want = T[:3, :3].T @ [0, 0, -1]
    for meta in ({"camera": SimpleNamespace(T_world_cam=T)}, {"T_world_cam": T}, {"camera": {"T_world_cam": T}}):
        assert np.allclose(table_down(_frame(None, **meta)), want)  # no depth needed
        down, offset = table_plane(_frame(None, **meta))
        assert np.array_equal(down, table_down(_frame(None, **meta))) and offset == pytest.approx(0.6)
    assert table_plane(_frame(None, T_world_cam=T, table_top=0.1))[1] == pytest.approx(0.5)
    # the world origin's table point, seen from the camera, lies on the plane
    down, offset = pose_table_plane(T)
    p = T[:3, :3].T @ (np.array([0.3, -0.2, WORLD_TABLE_TOP]) - T[:3, 3])
    assert down @ p == pytest.approx(offset)
    with pytest.raises(ValueError, match="frame 't'.*rotation"):
        table_down(_frame(None, T_world_cam=np.diag([1.0, 1.0, 2.0, 1.0])))


def test_the_table_direction_is_the_support_plane_of_a_cluttered_tilted_table():
    rng = np.random.default_rng(0)
    normal = np.array([0.25, -0.35, 1.0])
    normal /= np.linalg.norm(normal)  # pointing away from the camera
    offset = 0.75
    rows, cols = np.indices((K.height, K.width))
    rays = np.stack([(cols - K.cx) / K.fx, (rows - K.cy) / K.fy, np.ones(rows.shape)], axis=-1)
    z = offset / (rays @ normal)  # the plane n · p = offset along each pixel's ray
    for r0, c0, h, w, up in ((100, 120, 120, 90, 0.08), (260, 380, 90, 150, 0.05), (60, 420, 70, 70, 0.12)):
        z[r0:r0 + h, c0:c0 + w] -= up  # boxes standing on it, nearer the camera
    z = z + rng.normal(0, 0.0015, z.shape)  # sensor noise
    z[rng.random(z.shape) < 0.1] = np.nan  # missing readings
    down = table_down(_frame(z.astype(np.float32)))
    assert np.degrees(np.arccos(down @ normal)) < 0.5
    assert np.array_equal(down, table_down(_frame(z.astype(np.float32))))  # its default generator is seeded
    pts = cam.deproject(cols, rows, z, K).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    n, off, inliers = support_plane(pts, np.random.default_rng(1))
    assert off == pytest.approx(offset, abs=0.002) and 0.8 < inliers.mean() < 0.95
    d, o = table_plane(_frame(z.astype(np.float32)))
    assert np.array_equal(d, down) and o == pytest.approx(offset, abs=0.002)


def test_the_world_table_top_is_the_simulator_s():
    from grasplib.sim.world import WorldConfig

    assert WorldConfig().table_top == WORLD_TABLE_TOP


def test_a_frame_without_depth_is_named():
    with pytest.raises(FrameError, match="frame 't'.*no depth"):
        table_down(_frame(None))
    with pytest.raises(FrameError, match="frame 't'"):
        table_down(_frame(np.full((K.height, K.width), np.nan, np.float32)))


# ------------------------------------------------------------------------------------------------ rectangles
def _config(centre, approach, closing, opening=0.05, hand="parallel") -> S.Configuration:
    return S.Configuration(np.atleast_2d(centre), np.atleast_2d(approach), np.atleast_2d(closing), [opening], 0.0,
                           hand)


def test_a_configuration_seen_straight_down_is_the_rectangle_expected():
    z = 0.6
    c = _config([0.0, 0.0, z], [0, 0, 1.0], [np.cos(0.3), np.sin(0.3), 0.0], opening=0.06)
    x, y, theta, w, h = image_rectangle(c, K)[0]
    assert (x, y) == pytest.approx((K.cx, K.cy))
    assert theta == pytest.approx(0.3)
    assert w == pytest.approx(0.06 * K.fx / z) and h == pytest.approx(S.PARALLEL.finger_width * K.fx / z)
    # a half turn of the closing direction is the same rectangle
    flipped = _config([0.0, 0.0, z], [0, 0, 1.0], [-np.cos(0.3), -np.sin(0.3), 0.0], opening=0.06)
    assert np.allclose(image_rectangle(flipped, K), image_rectangle(c, K))
    pose = to_gripper_pose(c, 0)
    assert np.allclose(pose.position, c.centre[0]) and np.allclose(pose.rotation, c.rotation[0])
    assert (pose.width, pose.jaw) == (pytest.approx(0.06), S.PARALLEL.finger_width)


def test_the_rectangle_round_trips_through_the_pose_lifted_from_depth():
    z = 0.7
    centre = cam.deproject(410.0, 150.0, z, K)
    c = _config(centre, [0, 0, 1.0], [np.cos(-1.0), np.sin(-1.0), 0.0], opening=0.045)
    params = image_rectangle(c, K)[0]
    pose = cam.rectangle_to_pose(params, np.full((K.height, K.width), z, np.float32), K)
    assert np.allclose(pose.position, centre, atol=1e-9)
    assert abs(pose.closing @ c.closing[0]) == pytest.approx(1.0)
    assert pose.width == pytest.approx(0.045) and pose.jaw == pytest.approx(S.PARALLEL.finger_width)


def test_a_tilted_configuration_s_rectangle_follows_the_projected_closing_line():
    c = _draw(20, points=np.array([[0.05, -0.03, 0.6]]))
    R = image_rectangle(c, K)
    for k in range(len(c)):
        a, b = cam.project(c.centre[k] + 1e-6 * np.array([-1, 1])[:, None] * c.closing[k], K)
        assert R[k, :2] == pytest.approx(cam.project(c.centre[k], K))
        assert np.cos(R[k, 2] - np.arctan2(*(b - a)[::-1])) ** 2 == pytest.approx(1.0, abs=1e-6)
    three = _draw(1, "three-finger")
    pose = to_gripper_pose(three, 0)
    assert np.allclose(pose.rotation, three.rotation[0]) and pose.jaw == S.DEFAULT.volume("three-finger").finger_width
    with pytest.raises(ValueError, match="in front of the camera"):
        image_rectangle(_config([0, 0, -0.1], [0, 0, 1.0], [1.0, 0, 0]), K)


def test_a_contact_pair_becomes_the_configuration_that_closes_on_it():
    a = np.array([[0.0, 0.0, 0.5], [0.1, 0.0, 0.6]])
    b = np.array([[0.04, 0.0, 0.5], [0.1, 0.2, 0.6]])  # the second pair wider than the hand
    c = contact_pair_configurations(a, b, [0.0, 0.3, 1.0], grasp_depth=0.01, margin=0.005)
    assert np.allclose(c.closing, [[1, 0, 0], [0, 1, 0]])
    assert np.allclose(np.einsum("ij,ij->i", c.approach, c.closing), 0) and np.all(c.approach[:, 2] > 0.9)
    assert np.allclose(c.approach[0], np.array([0.0, 0.3, 1.0]) / np.hypot(0.3, 1.0))
    assert np.allclose(c.centre, (a + b) / 2 + 0.01 * c.approach)
    assert np.allclose(c.opening, [0.05, S.DEFAULT.volume("parallel").max_opening])
    with pytest.raises(ValueError, match="coincident"):
        contact_pair_configurations(a, a, [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="along the approach"):
        contact_pair_configurations(a[:1], a[:1] + [0.0, 0.0, 0.05], [0.0, 0.0, 1.0])
