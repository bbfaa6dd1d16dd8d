"""The simulated camera and sensor model: projection ↔ intrinsics, metric depth, noise statistics,
missing readings, determinism."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from grasplib import camera as cam
from grasplib.sim import objects as objs
from grasplib.sim import render as rd
from grasplib.sim import scene as sc
from grasplib.sim.world import WorldConfig, create_world

K = cam.Intrinsics(525.0, 525.0, 319.5, 239.5, 640, 480)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rendered_points_deproject_to_their_known_positions(seed):
    rng = np.random.default_rng(seed)
    world = create_world(WorldConfig(floor=False))
    c = world.client
    try:
        target = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 0.0])
        tilt, az = np.radians(rng.uniform(0, 20)), rng.uniform(0, 2 * np.pi)
        eye = target + 0.55 * np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        camera = rd.Camera(K, rd.look_at(eye, target, roll=rng.uniform(-np.pi, np.pi)))
        # small spheres at known points: the mask centroid is the projection of the centre (a sphere's image is
        # symmetric about it to first order), and the depth at it is the nearest surface point
        centres = [target + np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.08, 0.08), rng.uniform(0.02, 0.1)])
                   for _ in range(3)]
        vis = c.createVisualShape(p.GEOM_SPHERE, radius=0.008)
        bodies = [c.createMultiBody(0, -1, vis, basePosition=q.tolist()) for q in centres]
        rgb, depth, seg = rd.render(c, camera)
        T_cam_world = np.linalg.inv(camera.T_world_cam)
        for b, q in zip(bodies, centres, strict=True):
            rows, cols = np.nonzero(seg == b)
            pc = T_cam_world[:3, :3] @ q + T_cam_world[:3, 3]
            u, v = cam.project(pc, K)
            assert abs(cols.mean() - u) < 0.3 and abs(rows.mean() - v) < 0.3
            # the pixel nearest the projected centre sees the sphere's front at depth ≈ |centre| - radius along
            # the ray: deproject it back to the world and compare
            j, i = int(round(u)), int(round(v))
            pw = camera.T_world_cam[:3, :3] @ cam.deproject(j, i, depth[i, j], K) + camera.T_world_cam[:3, 3]
            assert abs(np.linalg.norm(pw - q) - 0.008) < 0.0015
        # the table plane z = 0 seen at pixels away from the spheres deprojects to z = 0
        table = seg == world.table
        ii, jj = np.nonzero(table)
        pick = rng.choice(len(ii), 50, replace=False)
        pts = cam.deproject(jj[pick], ii[pick], depth[ii[pick], jj[pick]], K)
        world_pts = pts @ camera.T_world_cam[:3, :3].T + camera.T_world_cam[:3, 3]
        assert np.abs(world_pts[:, 2]).max() < 5e-4
    finally:
        world.close()


def test_sensor_noise_grows_with_distance_and_is_quantised():
    model = rd.SensorModel(dropout=0.0)
    grey = np.full((480, 640, 3), 128, np.uint8)
    stats = {}
    for z in (0.5, 1.0):
        ideal = np.full((480, 640), z, np.float32)
        out = model.apply(ideal, grey, K, np.random.default_rng(0)).astype(np.float64)
        inner = out[10:-10, 10:-10]
        assert np.isfinite(inner).all()
        # every reading lies on the disparity lattice f·b/z ∈ q·ℤ
        disparity = K.fx * model.baseline / inner
        assert np.allclose(disparity / model.disparity_step, np.round(disparity / model.disparity_step), atol=1e-3)
        sigma = model.sigma_coeff * z**2
        step = model.disparity_step * z**2 / (K.fx * model.baseline)
        expected = np.sqrt(sigma**2 + step**2 / 12)
        assert abs(inner.mean() - z) < 2e-4
        assert 0.8 * expected < inner.std() < 1.25 * expected
        stats[z] = inner.std()
    assert stats[1.0] > 2.5 * stats[0.5]


def test_missing_readings_at_edges_dark_and_grazing_surfaces():
    model = rd.SensorModel(dropout=0.0)
    ideal = np.full((480, 640), 0.6, np.float32)
    ideal[:, 320:] = 0.55  # a 5 cm step: a depth discontinuity at column 320
    rgb = np.full((480, 640, 3), 150, np.uint8)
    rgb[100:150, 50:100] = 10  # a dark patch
    out = model.apply(ideal, rgb, K, np.random.default_rng(1))
    band = np.isnan(out[:, 318:322])
    assert 0.5 < band.mean() < 0.9  # edge_drop = 0.7 in the band
    assert np.isnan(out[100:150, 50:100]).all()
    assert np.isfinite(out[200:400, 100:300]).mean() > 0.999
    # a plane seen at 85° from its normal returns nothing
    rows, cols = np.indices((480, 640))
    x = (cols - K.cx) / K.fx
    grazing = (0.6 / (1 + np.tan(np.radians(85)) * x)).astype(np.float32)  # plane tilted about the y axis
    ok = (grazing > 0.2) & (grazing < 2)
    out = model.apply(np.where(ok, grazing, np.nan).astype(np.float32), rgb * 0 + 150, K, np.random.default_rng(2))
    assert np.isnan(out[200:280, 300:340]).mean() > 0.95


def test_scene_sampling_and_rendering_are_deterministic():
    catalogue = objs.load_catalogue()
    ids = [catalogue[3].id, catalogue[40].id, catalogue[77].id]
    a = sc.sample_scene("t", "clutter", 12, ids, catalogue)
    b = sc.sample_scene("t", "clutter", 12, ids, catalogue)
    assert a.to_dict() == b.to_dict()
    f1, w1, _ = sc.render_frame(a, catalogue)
    w1.close()
    f2, w2, _ = sc.render_frame(sc.SceneSpec.from_dict(b.to_dict()), catalogue)
    w2.close()
    for x, y in ((f1.rgb, f2.rgb), (f1.object_ids, f2.object_ids), (f1.background.rgb, f2.background.rgb)):
        assert np.array_equal(x, y)
    for x, y in ((f1.depth, f2.depth), (f1.meta["ideal_depth"], f2.meta["ideal_depth"]),
                 (f1.background.depth, f2.background.depth)):
        assert np.array_equal(x, y, equal_nan=True)
    assert set(np.unique(f1.object_ids)) == {0, 1, 2, 3}
    assert f1.rgb.shape == (480, 640, 3) and f1.depth.dtype == np.float32
    # the sensor depth differs from the ideal one, but not by much where both are valid
    both = np.isfinite(f1.depth) & np.isfinite(f1.meta["ideal_depth"])
    assert 0 < np.abs(f1.depth - f1.meta["ideal_depth"])[both].mean() < 0.002
