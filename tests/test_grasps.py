"""Your own camera and robot: a Frame from arrays, poses in the camera and robot frames, bad matrices refused."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from grasplib import grasps
from grasplib import rectangles as rect
from grasplib.camera import Intrinsics, deproject, rigid_transform
from grasplib.detectors import Detections, Detector
from grasplib.frame import FrameError

K = np.array([[600.0, 0.0, 319.5], [0.0, 600.0, 239.5], [0.0, 0.0, 1.0]])


class OneRectangle(Detector):
    """A fixed rectangle at the image centre, closing along x."""

    name = "one-rectangle"

    def __init__(self, seed: int = 0):
        super().__init__(seed)
        self.fitted = True

    def fit(self, frames):
        return self

    def detect(self, frame):
        c = rect.centre_to_corners(np.array([[319.5, 239.5, 0.0, 60.0, 24.0]]))
        return Detections(c, np.array([1.0]))

    def state(self):
        return {}, {}

    @classmethod
    def from_state(cls, arrays, meta):
        return cls()


def _scene():
    rgb = np.full((480, 640, 3), 90, np.uint8)
    depth = np.full((480, 640), 0.7, np.float32)
    depth[200:280, 280:360] = 0.65  # a block 5 cm above the table
    depth[0, 0] = 0.0  # no reading
    return rgb, depth


def test_frame_from_arrays_takes_a_matrix_and_marks_missing_readings():
    rgb, depth = _scene()
    f = grasps.frame_from_arrays(rgb, depth, K, background_depth=np.full((480, 640), 0.7))
    assert f.K == Intrinsics(600.0, 600.0, 319.5, 239.5, 640, 480) and np.isnan(f.depth[0, 0])
    assert f.background is not None and f.background.depth is not None
    with pytest.raises(ValueError, match="millimetres"):
        grasps.frame_from_arrays(rgb, depth * 1000, K)
    with pytest.raises(ValueError, match="depth has shape"):
        grasps.frame_from_arrays(rgb, depth[:-1], K)
    with pytest.raises(ValueError, match="3×3"):
        grasps.frame_from_arrays(rgb, depth, K[:2])
    with pytest.raises(ValueError, match="uint8"):
        grasps.frame_from_arrays(rgb.astype(float), depth, K)


def test_poses_in_the_camera_and_robot_frames():
    rgb, depth = _scene()
    frame = grasps.frame_from_arrays(rgb, depth, K)
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # camera looking down
    T[:3, 3] = [0.5, 0.0, 0.8]
    (g,) = grasps.detect_grasps(OneRectangle(), frame, camera_to_robot=T)
    np.testing.assert_allclose(g.pose_camera.position, deproject(319.5, 239.5, 0.65, frame.K), atol=1e-6)
    np.testing.assert_allclose(g.pose_camera.approach, [0, 0, 1])
    assert g.pose_camera.width == pytest.approx(60 * 0.65 / 600, rel=1e-6)
    np.testing.assert_allclose(g.pose_robot.position, [0.5, 0.0, 0.8 - 0.65], atol=1e-6)
    np.testing.assert_allclose(g.pose_robot.approach, [0, 0, -1], atol=1e-9)  # down onto the table
    assert g.pose_robot.width == g.pose_camera.width
    d = g.to_dict()
    assert set(d["pose_robot"]) == {"position", "approach", "closing", "width", "jaw"}
    (no_depth,) = grasps.detect_grasps(OneRectangle(), grasps.frame_from_arrays(rgb, None, K))
    assert no_depth.pose_camera is None and "no depth" in no_depth.pose_problem


def test_a_transform_that_is_not_rigid_is_refused():
    bad_row = np.vstack([np.eye(4)[:3], [1, 0, 0, 1]])
    for bad, msg in ((np.eye(3), "4×4"), (np.diag([2.0, 1, 1, 1]), "not a rotation"),
                     (np.diag([1.0, 1, -1, 1]), "not a rotation"), (bad_row, "last row")):
        with pytest.raises(ValueError, match=msg):
            rigid_transform(bad, "T")
    with pytest.raises(ValueError, match="skew"):
        Intrinsics.from_matrix([[600, 5, 320], [0, 600, 240], [0, 0, 1]], 640, 480)
    with pytest.raises(ValueError, match="positive"):
        Intrinsics.from_matrix([[-600, 0, 320], [0, 600, 240], [0, 0, 1]], 640, 480)


def test_a_method_that_cannot_use_the_frame_says_why():
    class NeedsDepth(OneRectangle):
        needs_depth = True

    rgb, _ = _scene()
    with pytest.raises(FrameError, match="no depth"):
        grasps.detect_grasps(NeedsDepth(), grasps.frame_from_arrays(rgb, None, K))


def test_detect_command_prints_poses_in_the_robot_frame_and_refuses_bad_matrices(tmp_path):
    from grasplib import detectors

    det = detectors.create("centroid-axis")
    model = det.save(tmp_path / "m.npz")
    rgb, depth = _scene()
    cv2.imwrite(str(tmp_path / "x.png"), rgb)
    np.save(tmp_path / "x.npy", depth)
    (tmp_path / "K.json").write_text(json.dumps(K.tolist()))
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    (tmp_path / "T.json").write_text(json.dumps(T.tolist()))
    (tmp_path / "bad.json").write_text(json.dumps(np.diag([1.0, 1.0, 2.0, 1.0]).tolist()))
    base = [sys.executable, "-m", "grasplib", "detect", "--model", str(model), "--rgb", str(tmp_path / "x.png"),
            "--depth", str(tmp_path / "x.npy"), "--intrinsics", str(tmp_path / "K.json")]
    bad = subprocess.run(base + ["--camera-to-robot", str(tmp_path / "bad.json")], capture_output=True, text=True)
    assert bad.returncode != 0 and "bad.json" in bad.stderr and "not a rotation" in bad.stderr
    bad_k = subprocess.run(base[:-1] + [str(tmp_path / "T.json")], capture_output=True, text=True)
    assert bad_k.returncode != 0 and "3×3" in bad_k.stderr
    out = subprocess.run(base + ["--camera-to-robot", str(tmp_path / "T.json")], capture_output=True, text=True)
    if out.returncode != 0:  # a baseline needs something to segment: without a background, the support plane
        pytest.fail(out.stderr)
    res = json.loads(out.stdout)
    assert res["intrinsics"]["fx"] == 600.0
    top = res["rectangles"][0]
    np.testing.assert_allclose(np.array(top["pose_robot"]["position"]) - top["pose_camera"]["position"],
                               [0.1, 0.2, 0.3], atol=1e-3)
