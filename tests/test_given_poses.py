"""Robot trials execute a detector's own gripper pose (``Detections.poses``) as it is — here approaches 45° off
vertical — and the finger-clearance check refuses given poses whose fingers would go through the table or land on
the object, and passes over one the arm cannot reach. A detector without poses is executed from its rectangles
(tests/test_trials.py)."""

from dataclasses import replace

import numpy as np
import pytest

from grasplib import rectangles as rect
from grasplib.camera import GripperPose
from grasplib.detectors import Detections, Detector
from grasplib.sim import execution, grasp_pose, ik, trial_scene
from grasplib.sim import primitives as P
from grasplib.sim.trial_config import RobotTrialConfig, Setup

FAST = replace(Setup(), trial=replace(RobotTrialConfig(), hold=2.0))
TILT = 45.0  # degrees off vertical


class GivenPoses(Detector):
    """A detector that knows where to grasp: world-frame grasps ``(surface point (3,), rotation 3×3 with columns
    closing / plates / approach, width)``, returned as camera-frame poses through the camera the robot believes it
    has, with the rectangle each projects to."""

    def __init__(self, grasps, camera, seed: int = 0):
        super().__init__(seed)
        self.grasps, self.camera, self.fitted = grasps, camera, True

    def fit(self, frames):
        return self

    def state(self):
        return {}, {}

    @classmethod
    def from_state(cls, arrays, meta):
        raise NotImplementedError("a test detector is not saved")

    def detect(self, frame):
        T = self.camera.T_world_cam_believed
        poses, corners = [], []
        for position, R, width in self.grasps:
            poses.append(GripperPose(position=T[:3, :3].T @ (position - T[:3, 3]), rotation=T[:3, :3].T @ R,
                                     width=width, jaw=0.02))
            c, b = R[:, 0] * width / 2, R[:, 1] * 0.01
            corners.append(self.camera.project(np.array([position - c - b, position + c - b, position + c + b,
                                                         position - c + b])))
        return Detections(np.array(corners), -np.arange(len(poses), dtype=float), poses=poses)


def side_grasp(position, tilt_deg: float = TILT) -> tuple[np.ndarray, np.ndarray]:
    """A grasp at ``position`` (world) approaching ``tilt_deg`` off vertical, moving away from the robot's base
    (+x), closing along the world's y axis."""
    t = np.radians(tilt_deg)
    a = np.array([np.sin(t), 0.0, -np.cos(t)])
    c = np.array([0.0, 1.0, 0.0])
    return np.asarray(position, float), np.column_stack([c, np.cross(a, c), a])


def top_of(scene, name: str) -> np.ndarray:
    pos, _ = scene.world.client.getBasePositionAndOrientation(scene.bodies[0])
    return np.array(pos) + [0.0, 0.0, P.primitive(name).height / 2]


@pytest.fixture
def built():
    made = []

    def build(name: str, seed: int = 5):
        scene = trial_scene.Scene.build(P.TableSpec((P.primitive(name),), seed=seed), FAST)
        kin = ik.Kinematics(FAST.robot)
        made.append((scene, kin))
        return scene, kin

    yield build
    for scene, kin in made:
        kin.close()
        scene.close()


def test_a_side_approach_is_executed_as_given_and_holds_the_can(built):
    scene, kin = built("can")
    position, R = side_grasp(top_of(scene, "can"))
    path = []

    def observer(sc, stage, t):
        if stage == "approach":
            path.append(sc.robot.tcp_pose())

    o, _ = execution.trial_on(scene, "given", FAST, GivenPoses([(position, R, 0.06)], scene.camera), kin, observer)
    assert o.given_pose and (o.reached, o.grasped, o.held, o.failure) == (True, True, True, ""), o
    a = np.array(o.approach)
    np.testing.assert_allclose(a, R[:, 2], atol=1e-9)  # the approach the detector gave, not the camera's axis
    assert np.degrees(np.arccos(-a[2])) == pytest.approx(TILT)
    # the straight approach runs along that direction from the pregrasp, backed off along it, to the grasp
    start = path[0][:3, 3]
    off_line = [np.linalg.norm(np.cross(T[:3, 3] - start, a)) for T in path]
    assert max(off_line) < 0.002
    assert 0.08 < (path[-1][:3, 3] - start) @ a <= FAST.trial.pregrasp + 0.002
    # and the hand is turned to it: its approach axis within the reach tolerance of the given one
    assert np.degrees(np.arccos(np.clip(path[-1][:3, 2] @ a, -1, 1))) < np.degrees(FAST.trial.reach_orientation_tol)


def test_a_given_pose_whose_fingers_would_go_through_the_table_is_refused(built):
    # a lid 2 cm high, approached at 45° near the table: the depth map has room for the hand, but its lower edge
    # would be under the table's surface
    scene, kin = built("lid")
    position, R = side_grasp(top_of(scene, "lid"))
    detector = GivenPoses([(position, R, 0.06)], scene.camera)
    d = detector.detect(scene.frame)
    T, width = grasp_pose.grasp_pose_world(scene.frame, rect.corners_to_centre(d.corners[0])[0], scene.camera,
                                           FAST.trial, d.poses[0])
    assert grasp_pose.clear_pose(scene, T, width, FAST.trial, kin)[0] is not None  # clear of what the camera sees
    refused = grasp_pose.clear_pose(scene, T, width, FAST.trial, kin, table=True)
    assert refused[0] is None and "below the table at the grasp" in refused[2]
    o, _ = execution.trial_on(scene, "given", FAST, detector, kin, None)
    assert (o.failure, o.reached, o.sim_time) == ("no_clearance", False, 0.0) and "below the table" in o.detail, o


def test_a_given_pose_whose_pads_would_land_on_the_object_is_refused(built):
    # the wide box is wider than the hand opens: from the side as from above, the pads would land on it
    scene, kin = built("wide box")
    position, R = side_grasp(top_of(scene, "wide box"))
    o, _ = execution.trial_on(scene, "given", FAST, GivenPoses([(position, R, 0.06)], scene.camera), kin, None)
    assert o.given_pose and (o.failure, o.reached, o.sim_time) == ("no_clearance", False, 0.0), o
    assert "no opening clears the depth map" in o.detail


def test_a_given_pose_the_arm_cannot_reach_is_passed_over_for_the_next():
    # a can at the table's far side: approached 30° off vertical towards the robot's base (the hand turned back
    # on the arm) it is clear of the depth map and the table but out of the Panda's reach; the next pose, 45° off
    # vertical away from the base, is taken and holds it
    scene = trial_scene.Scene.build(P.TableSpec((P.primitive("can"),), seed=5, spread=0.0, centre=(0.2, 0.0)), FAST)
    kin = ik.Kinematics(FAST.robot)
    try:
        rest = scene.robot.joint_positions()
        top = top_of(scene, "can")
        back, away = (side_grasp(top, tilt) for tilt in (-30.0, TILT))
        d = GivenPoses([(*back, 0.06)], scene.camera).detect(scene.frame)
        T, width = grasp_pose.grasp_pose_world(scene.frame, rect.corners_to_centre(d.corners[0])[0], scene.camera,
                                               FAST.trial, d.poses[0])
        cleared = grasp_pose.clear_pose(scene, T, width, FAST.trial, kin, table=True)[0]
        assert cleared is not None and not grasp_pose.reachable(kin, cleared, [rest], FAST.trial)
        o, _ = execution.trial_on(scene, "given", FAST, GivenPoses([(*back, 0.06), (*away, 0.06)], scene.camera),
                                  kin, None)
        assert o.rank == 1 and o.held, o
    finally:
        kin.close()
        scene.close()
