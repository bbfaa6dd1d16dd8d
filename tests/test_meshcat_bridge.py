"""The PyBullet → meshcat bridge, checked without a browser: exported HTML is parsed back into meshcat commands."""

import base64
import re
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import umsgpack

from grasplib.sim import meshcat_bridge as mb
from grasplib.sim import primitives as P
from grasplib.sim import trials
from grasplib.sim.robot import EyeToHandCamera, load_panda
from grasplib.sim.trial_config import RobotTrialConfig, Setup
from grasplib.sim.world import create_world


def _commands(html: str) -> list[dict]:
    """The drawing commands a static meshcat HTML file embeds (base64 msgpack blobs)."""
    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def _recorded_trial(path):
    setup = replace(Setup(), trial=replace(RobotTrialConfig(), hold=1.0))
    rec = mb.record(fps=10)
    o = trials.run_robot_trial(P.TableSpec((P.primitive("cube"),), seed=5), "oracle", setup, observer=rec.observer)
    assert o.held and rec.frames > 20
    return rec, mb.export_html(rec, path)


def test_exported_html_holds_the_recorded_animation_of_the_trial(tmp_path):
    rec, path = _recorded_trial(tmp_path / "trial.html")
    # the same trial recorded again exports the same bytes (meshcat's time-based ids are renumbered)
    assert _recorded_trial(tmp_path / "again.html")[1].read_bytes() == path.read_bytes()
    html = path.read_text()
    assert "MeshCat.Viewer" in html and "<script" in html  # the viewer itself is embedded: self-contained
    cmds = _commands(html)
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1
    clips = {a["path"]: a["clip"] for a in anims[0]["animations"]}
    # every body drawn (table, floor, Panda, cube) has its links animated, frame by frame
    for body_path in rec.paths.values():
        assert any(k.startswith(body_path + "/") for k in clips), body_path
        drawn = [c for c in cmds if c["type"] == "set_object" and c["path"].startswith(body_path + "/")]
        assert drawn, f"no geometry under {body_path}"
    panda = [v for v in rec.paths.values() if "panda" in v][0]
    assert sum(k.startswith(panda + "/") for k in clips) == 13  # base + 12 links
    for clip in clips.values():
        tracks = {t["name"]: t for t in clip["tracks"]}
        assert set(tracks) == {".position", ".quaternion"}
        assert len(tracks[".position"]["keys"]) == rec.frames
    # the cube's own track shows the lift: it ends well above where it started
    cube = [v for v in rec.paths.values() if v.endswith("_body") and "body00" not in v]
    z = [[k["value"][2] for k in next(t for t in clips[c + "/link00"]["tracks"] if t["name"] == ".position")["keys"]]
         for c in cube]
    assert any(zz[-1] - zz[0] > 0.15 for zz in z)


def test_shapes_are_placed_where_pybullet_has_them():
    """Every drawn link's collision geometry, moved by the bridge's transforms, fills PyBullet's own AABB."""
    world = create_world()
    try:
        c = world.client
        robot = load_panda(c)
        robot.reset(np.array(robot.config.rest) + np.array([0.3, 0.2, -0.2, 0.3, 0.4, -0.3, 0.5]))
        q = P.primitive("marker")
        body = P.spawn_primitive(c, q, (0.05, 0.02), 0.7)
        vis = mb.offline_visualizer()
        mb.show(vis, c, [robot.body, body], detail="collision")
        for b in (robot.body, body):
            boxes: dict[int, list[np.ndarray]] = {}
            for link, geom, _, com_T_shape in mb.body_shapes(c, b, detail="collision"):
                world_T_com, _ = mb._com_frame(c, b, link)
                T_ = world_T_com @ com_T_shape
                if isinstance(geom, mb.g.TriangularMeshGeometry):
                    local = np.asarray(geom.vertices, float)
                elif isinstance(geom, mb.g.Cylinder):  # three.js cylinder: along +y
                    r, h = geom.radiusTop, geom.height
                    local = np.array([[-r, -h / 2, -r], [r, h / 2, r]])
                else:
                    continue
                # Bullet's AABB of a shape is its local box moved by the shape's pose (btTransformAabb)
                lo_l, hi_l = local.min(0), local.max(0)
                box = np.array([[x, y, z] for x in (lo_l[0], hi_l[0]) for y in (lo_l[1], hi_l[1])
                                for z in (lo_l[2], hi_l[2])])
                boxes.setdefault(link, []).append(box @ T_[:3, :3].T + T_[:3, 3])
            assert boxes
            for link, parts in boxes.items():
                pts = np.vstack(parts)
                lo, hi = (np.array(v) for v in c.getAABB(b, link))
                # equal up to Bullet's collision margin, which only ever enlarges its box (< 1 cm here)
                for gap in (pts.min(0) - lo, hi - pts.max(0)):
                    assert np.all(gap > -2e-3) and np.all(gap < 0.01), (b, link, gap)
    finally:
        world.close()


def test_show_twice_redraws_instead_of_piling_up():
    world = create_world()
    try:
        vis = mb.offline_visualizer()
        mb.show(vis, world.client)
        n1 = len(_commands(vis.static_html()))
        mb.show(vis, world.client)
        assert len(_commands(vis.static_html())) == n1
    finally:
        world.close()


def test_markers_are_drawn():
    vis = mb.offline_visualizer()
    cam = EyeToHandCamera.from_config()
    mb.camera_frustum(vis["camera"], cam)
    T_tcp = np.eye(4)
    T_tcp[:3, 3] = [0.0, 0.0, 0.05]
    mb.grasp_marker(vis["grasp"], T_tcp, 0.06)
    corners = np.array([[300.0, 200.0], [340.0, 200.0], [340.0, 220.0], [300.0, 220.0]])
    mb.rectangle_marker(vis["rectangle"], corners, 0.7, cam)
    paths = {c["path"] for c in _commands(vis.static_html()) if c["type"] == "set_object"}
    assert {"/meshcat/camera", "/meshcat/grasp/plate_a", "/meshcat/grasp/plate_b", "/meshcat/grasp/approach",
            "/meshcat/rectangle/opening", "/meshcat/rectangle/plates"} <= paths


@pytest.mark.parametrize("ending", ["exit", "SIGKILL"])
def test_live_viewer_server_dies_with_the_process(ending):
    """Also when the process is killed, as nbval and JupyterLab stop kernels (no atexit handler runs then)."""
    code = ("import os, signal; from grasplib.sim import meshcat_bridge as mb; "
            "print(mb.live_viewer().window.server_proc.pid, flush=True)"
            + ("; os.kill(os.getpid(), signal.SIGKILL)" if ending == "SIGKILL" else ""))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    pid = int(out.split()[-1])
    for _ in range(100):  # the kernel delivers the parent-death signal asynchronously
        if not Path(f"/proc/{pid}").exists():
            break
        time.sleep(0.05)
    assert not Path(f"/proc/{pid}").exists(), "the meshcat server outlived the process that started it"


def test_live_server_listens_on_loopback_only_and_is_shut_down():
    vis = mb.live_viewer()
    try:
        assert vis.url().startswith("http://127.0.0.1:")
        world = create_world()
        try:
            drawn = mb.show(vis, world.client, [world.table])
        finally:
            world.close()
        cmds = _commands(vis.static_html())
        assert any(c["type"] == "set_object" and c["path"].startswith(drawn[world.table]) for c in cmds)
        # the server hands a browser that connects later the framed camera too
        assert _camera_eye(cmds) is not None
    finally:
        mb.close(vis)
    assert vis.window.server_proc.poll() is not None


def test_unsupported_input_is_refused_with_a_message():
    with pytest.raises(TypeError, match="Visualizer or a Recording"):
        mb.export_html(object())
    with pytest.raises(ValueError, match="detail"):
        world = create_world()
        try:
            mb.body_shapes(world.client, world.table, detail="fancy")
        finally:
            world.close()
    assert p.GEOM_BOX == 3  # the geometry ids the bridge dispatches on


def _camera_eye(cmds: list[dict]) -> np.ndarray | None:
    """The eye (world) of the last camera position a command list sets, checking its rig is at the origin."""
    rig = [c for c in cmds if c["type"] == "set_transform" and c["path"] == "/Cameras/default"]
    pos = [c for c in cmds if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"
           and c["property"] == "position"]
    if not pos:
        return None
    assert rig and np.allclose(np.array(rig[-1]["matrix"]).reshape(4, 4), np.eye(4))
    x, y, z = pos[-1]["value"]  # the rig's "rotated" frame is y-up: world (x, y, z) is (x, z, -y) there
    return np.array([x, -z, y])


def _table_and_panda():
    world = create_world()
    robot = load_panda(world.client)
    box = world.client.createMultiBody(0.1, world.client.createCollisionShape(p.GEOM_BOX, halfExtents=[0.02] * 3),
                                       world.client.createVisualShape(p.GEOM_BOX, halfExtents=[0.02] * 3),
                                       basePosition=[0.05, 0.0, 0.02])
    return world, robot, box


def test_exported_replay_opens_framed_on_the_table_and_the_robot(tmp_path):
    world, robot, box = _table_and_panda()
    try:
        c = world.client
        vis = mb.offline_visualizer()
        mb.show(vis, c, detail="collision")
        eye = _camera_eye(_commands(mb.export_html(vis, tmp_path / "scene.html").read_text()))
        lo, hi = mb.scene_bounds(c)
        # the floor plane (10 m) is left out: the box is the table, the Panda at its edge and the cube
        table_lo, table_hi = (np.array(v) for v in c.getAABB(world.table))
        hand_lo, hand_hi = (np.array(v) for v in c.getAABB(robot.body, c.getNumJoints(robot.body) - 1))
        assert np.all(lo <= np.minimum(table_lo, hand_lo)) and np.all(hi >= np.maximum(table_hi, hand_hi))
        assert lo[2] == pytest.approx(table_lo[2]) and hi[2] > 0.5  # down to the table's underside, not the floor
    finally:
        world.close()
    # in front of the robot (+x), above the table, nearer than meshcat's default eye (3, 0, 1), and far enough
    # that every corner of that box is in the 75° view looking at the table's centre (the origin), 4:3 pane
    assert eye[0] > 0 and eye[2] > 0.3 and 0.5 < np.linalg.norm(eye) < 0.9 * np.linalg.norm([3.0, 0.0, 1.0])
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    t = np.tan(np.radians(75.0) / 2)
    for corner in ([x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])):
        rel = np.array(corner) - eye
        depth = rel @ forward
        assert depth > 0
        assert abs(rel @ up) <= t * depth and abs(rel @ right) <= t * 4 / 3 * depth, corner
    # and not needlessly far: some corner comes near the edge of the view
    margins = [min(t * (c_ - eye) @ forward - abs((c_ - eye) @ up),
                   t * 4 / 3 * (c_ - eye) @ forward - abs((c_ - eye) @ right)) / ((c_ - eye) @ forward)
               for c_ in (np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2]))]
    assert min(margins) < 0.15


def test_camera_commands_do_not_pile_up_and_can_be_left_out():
    world, _, box = _table_and_panda()
    try:
        vis = mb.offline_visualizer()
        mb.show(vis, world.client)
        mb.show(vis, world.client)
        cmds = _commands(vis.static_html())
        assert sum(c["path"] == "/Cameras/default/rotated/<object>" for c in cmds) == 1
        mb.set_camera(vis, [0.4, 0.3, 0.5])
        assert np.allclose(_camera_eye(_commands(vis.static_html())), [0.4, 0.3, 0.5])
        plain = mb.offline_visualizer()
        mb.show(plain, world.client, [box], frame=False)
        assert _camera_eye(_commands(plain.static_html())) is None
        with pytest.raises(ValueError, match="origin"):
            mb.set_camera(vis, [0.0, 0.0, 0.0])
        with pytest.raises(ValueError, match="no body"):
            mb.scene_bounds(world.client, [world.floor])
    finally:
        world.close()
