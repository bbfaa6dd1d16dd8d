"""The Panda's kinematics and Zhang 2019 §3.4's Jacobian IK (Eqs. 9–12) against forward kinematics."""

import numpy as np
import pytest

from grasplib.sim import ik
from grasplib.sim.robot import EyeToHandCamera, RobotConfig, gripper_rotation, matrix_to_quaternion, pose_matrix


@pytest.fixture(scope="module")
def kin():
    k = ik.Kinematics(RobotConfig())
    yield k
    k.close()


def _reachable_targets(kin, n, seed, spread=0.6):
    """Poses made by forward kinematics of random joint angles around rest: reachable by construction."""
    rng = np.random.default_rng(seed)
    qs = np.clip(kin.rest + rng.uniform(-spread, spread, (n, 7)), kin.lower, kin.upper)
    return qs, [kin.fk(q) for q in qs]


def test_jacobian_matches_finite_differences_of_forward_kinematics(kin):
    q = kin.rest + np.array([0.1, -0.2, 0.3, 0.2, -0.1, 0.2, 0.3])
    J = kin.jacobian(q)
    eps = 1e-4
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        Tp, Tm = kin.fk(q + dq), kin.fk(q - dq)
        np.testing.assert_allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps), atol=2e-3)
        w = ik.rotation_error(Tp[:3, :3], Tm[:3, :3]) / (2 * eps)
        np.testing.assert_allclose(J[3:, i], w, atol=2e-3)


def test_jacobian_ik_reaches_random_reachable_poses(kin):
    _, targets = _reachable_targets(kin, 25, seed=7)
    cfg = ik.IKConfig()
    for T in targets:
        r = ik.jacobian_ik(kin, T, config=cfg)
        assert r.success, r.reason
        pe, oe = kin.residual(r.q, T)
        assert pe <= cfg.position_tol + 1e-9 and oe <= cfg.orientation_tol + 1e-9
        assert np.all(r.q >= kin.lower - 1e-9) and np.all(r.q <= kin.upper + 1e-9)
        assert r.reason == "" and r.method == "jacobian"


def test_builtin_ik_result_is_checked_against_forward_kinematics(kin):
    _, targets = _reachable_targets(kin, 10, seed=3, spread=0.3)
    results = [ik.builtin_ik(kin, T) for T in targets]
    for T, r in zip(targets, results, strict=True):
        pe, oe = kin.residual(r.q, T)
        assert np.isclose(pe, r.position_error, atol=1e-6) and np.isclose(oe, r.orientation_error, atol=1e-6)
        assert r.success == (pe <= 1e-3 and oe <= np.radians(1.0) and r.reason == "")
    assert sum(r.success for r in results) >= 5  # near rest the built-in solver mostly converges too


def test_null_space_term_keeps_the_solution_near_rest(kin):
    """Same targets, null-space pull on and off: with it the posture stays closer to rest (Eq. 10's ``z``)."""
    _, targets = _reachable_targets(kin, 12, seed=11, spread=0.35)
    on, off = ik.IKConfig(null_gain=2.0), ik.IKConfig(null_gain=0.0)
    d_on, d_off = [], []
    for T in targets:
        # start away from rest so that the solver has to choose where in the null space to end
        q0 = np.clip(kin.rest + np.array([0.6, 0.0, -0.6, 0.0, 0.6, 0.0, 0.0]), kin.lower, kin.upper)
        a, b = ik.jacobian_ik(kin, T, q0, on), ik.jacobian_ik(kin, T, q0, off)
        assert a.success and b.success, (a.reason, b.reason)
        d_on.append(np.linalg.norm(a.q - kin.rest))
        d_off.append(np.linalg.norm(b.q - kin.rest))
    assert np.mean(d_on) < 0.85 * np.mean(d_off)
    assert sum(a < b for a, b in zip(d_on, d_off, strict=True)) >= 9


def test_unreachable_pose_reports_failure_with_a_reason(kin):
    T = np.eye(4)
    T[:3, :3] = gripper_rotation(np.diag([1.0, -1.0, -1.0]))
    T[:3, 3] = [1.2, 0.0, 0.3]  # 1.8 m from the base: beyond the reach sphere
    for solver in (ik.jacobian_ik, ik.builtin_ik):
        r = solver(kin, T)
        assert not r.success
        assert r.failure_kind == "unreachable" and "reach" in r.reason
        assert r.position_error > 0.5


def test_quaternion_round_trip_and_gripper_frame_is_right_handed():
    rng = np.random.default_rng(0)
    for _ in range(20):
        A = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        A *= np.sign(np.linalg.det(A))
        np.testing.assert_allclose(pose_matrix([0, 0, 0], matrix_to_quaternion(A))[:3, :3], A, atol=1e-6)
        R = gripper_rotation(A)
        assert np.isclose(np.linalg.det(R), 1.0)
        np.testing.assert_allclose(R[:, 1], A[:, 0])  # TCP +y: closing
        np.testing.assert_allclose(R[:, 2], A[:, 2])  # TCP +z: approach


def test_calibration_error_moves_only_the_believed_pose_by_the_stated_distance():
    cam = EyeToHandCamera.from_config()
    bad = cam.with_calibration_error(np.random.default_rng(1), translation=0.003)
    np.testing.assert_array_equal(bad.T_world_cam, cam.T_world_cam)
    assert np.isclose(np.linalg.norm(bad.T_world_cam_believed[:3, 3] - cam.T_world_cam[:3, 3]), 0.003)
    p = np.array([0.01, -0.02, 0.6])
    assert np.isclose(np.linalg.norm(bad.to_world(p) - cam.to_world(p)), 0.003)


def test_camera_projection_matches_the_rendered_segmentation():
    """The GL matrices reproduce the pinhole model: a small box projects where the renderer draws it."""
    import pybullet as p

    from grasplib.sim.world import create_world

    world = create_world()
    try:
        c = world.client
        # a thin tile, so that the camera sees (almost) only its top face
        col = c.createCollisionShape(p.GEOM_BOX, halfExtents=[0.02, 0.02, 0.0005])
        vis = c.createVisualShape(p.GEOM_BOX, halfExtents=[0.02, 0.02, 0.0005])
        b = c.createMultiBody(0.0, col, vis, basePosition=[0.05, -0.08, 0.0005])
        cam = EyeToHandCamera.from_config()
        _, depth, seg = cam.capture(c)
        ys, xs = np.nonzero(seg == b)
        u, v = cam.project(np.array([0.05, -0.08, 0.001]))  # top face centre
        assert abs(xs.mean() - u) < 0.75 and abs(ys.mean() - v) < 0.75  # edge rasterisation
        # depth along the optical axis of the top face centre
        z_cam = (np.linalg.inv(cam.T_world_cam) @ np.array([0.05, -0.08, 0.001, 1.0]))[2]
        assert abs(depth[int(round(v)), int(round(u))] - z_cam) < 2e-3
    finally:
        world.close()
