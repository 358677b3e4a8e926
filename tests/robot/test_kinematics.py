import numpy as np
import pytest
from h2r.datasets.robot_frames import RobotFrames
from h2r.robot.kinematics import forward_kinematics, pose_matrix
from h2r.sim.robot_scene import RobotScene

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
    from h2r.robot.kinematics import UR10_DH, DHParams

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


def test_torch_tcp_kinematics_matches_numpy_and_has_gradients():
    """The differentiable FK (robot.kinematics_torch) puts the TCP where robot.ur_ik.tcp_position does, for a
    placed base, and its gradient matches a finite difference."""
    import torch
    from h2r.robot.joint_space import JointSpace
    from h2r.robot.kinematics import pose_matrix
    from h2r.robot.kinematics_torch import TcpKinematics
    from h2r.robot.ur_ik import tcp_position

    space = JointSpace.from_limits([f"j{i}" for i in range(6)], [(-2 * np.pi, 2 * np.pi)] * 6)
    base = pose_matrix([0.1, -0.2, 0.7], [0, 0, np.sin(0.3), np.cos(0.3)])
    fk = TcpKinematics(space, base, tcp_offset=0.16)
    u = np.random.default_rng(0).uniform(0, 1, (64, 6))
    want = tcp_position(space.denormalize(u), base, 0.16)
    got = fk(torch.tensor(u, dtype=torch.float64)).double().numpy()
    assert np.abs(got - want).max() < 1e-5  # float32 chain: micrometres
    x = torch.tensor(u[:1], dtype=torch.float32, requires_grad=True)
    fk(x)[0, 0].backward()
    eps = 1e-3
    for j in range(6):
        d = np.zeros((1, 6))
        d[0, j] = eps
        fd = (tcp_position(space.denormalize(u[:1] + d), base, 0.16) -
              tcp_position(space.denormalize(u[:1] - d), base, 0.16))[0, 0] / (2 * eps)
        assert abs(float(x.grad[0, j]) - fd) < 1e-2 * max(1.0, abs(fd)), j
