import numpy as np
import pytest

from datasets.robot_frames import RobotFrames
from render.robot_scene import RobotScene
from robot.kinematics import forward_kinematics, pose_matrix
from tests.conftest import tiny_config


@pytest.fixture(scope="module")
def scene():
    with RobotScene(tiny_config()) as s:
        yield s


def test_pybullet_flange_matches_published_dh_to_1mm(scene):
    rng = np.random.default_rng(0)
    base = scene.base_pose_matrix()
    for _ in range(50):
        q = scene.joint_space.sample(rng)
        scene.set_joints(q)
        pos, quat = scene.link_pose(scene.flange)
        dh = forward_kinematics(q, base)
        assert np.linalg.norm(dh[:3, 3] - pos) < 1e-3
        # Orientation too: the angle between the two frames under 0.1 degree.
        R = dh[:3, :3].T @ pose_matrix(pos, quat)[:3, :3]
        assert np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))) < 0.1


def test_dh_detects_a_wrong_link_length(scene):
    """The check above can fail: a UR10 with a 1 cm longer upper arm is caught."""
    from robot.kinematics import UR10_DH, DHParams

    longer = DHParams(UR10_DH.d, (0.0, -0.622, -0.5723, 0.0, 0.0, 0.0), UR10_DH.alpha)
    q = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.1])
    scene.set_joints(q)
    pos, _ = scene.link_pose(scene.flange)
    assert np.linalg.norm(forward_kinematics(q, scene.base_pose_matrix(), longer)[:3, 3] - pos) > 5e-3


def test_recorded_ee_pose_agrees_with_dh(tiny_dataset):
    ds = RobotFrames(tiny_dataset)
    base = np.eye(4)
    base[:3, 3] = ds.manifest["config"]["robot"]["base_position"]
    fk = forward_kinematics(ds.labels["joints_rad"], base)
    err = np.linalg.norm(fk[:, :3, 3] - ds.labels["ee_position"], axis=1)
    assert err.max() < 1e-3
