"""Closed-form UR10 inverse kinematics against the DH forward kinematics, and continuity along a path."""

import numpy as np
from h2r.robot.assets import ROBOTS
from h2r.robot.joint_space import JointSpace
from h2r.robot.kinematics import dh_chain, forward_kinematics
from h2r.robot.ur_ik import UR_HOME, follow_path, ik_flange, tcp_position
from h2r.sim.config import RenderConfig


def test_every_solution_reaches_the_pose_and_the_original_is_among_them():
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, (200, 6)):
        T = dh_chain(q)[-1]
        sols = ik_flange(T)
        assert len(sols) >= 2
        assert np.allclose(dh_chain(sols)[:, -1], T, atol=1e-7)
        wrapped = np.angle(np.exp(1j * (sols - q)))
        assert np.abs(wrapped).max(axis=1).min() < 1e-6


def test_unreachable_pose_has_no_solution():
    T = np.eye(4)
    T[:3, 3] = (3.0, 0.0, 0.0)  # beyond the arm's 1.3 m reach
    assert len(ik_flange(T)) == 0


def test_path_is_continuous_and_on_target():
    cfg = RenderConfig()
    space = JointSpace.from_limits(ROBOTS["ur10"].joint_names, cfg.robot.joint_limits)
    base = np.eye(4)
    base[:3, 3] = cfg.robot.base_position
    s = np.linspace(0, 1, 60)[:, None]
    path = np.array([0.5, -0.4, 0.8]) * (1 - s) + np.array([0.8, 0.4, 1.0]) * s  # 90 cm across the table
    ik = follow_path(path, base, space, 0.16)
    assert ik.reachable.all()
    assert np.abs(np.diff(ik.joints, axis=0)).max() < 0.1
    assert np.linalg.norm(tcp_position(ik.joints, base, 0.16) - path, axis=1).max() < 1e-6
    T = forward_kinematics(ik.joints, base)
    assert np.allclose(T[:, :3, 2], [0, 0, -1], atol=1e-6)  # tool pointing down
    assert np.abs(ik.joints[0] - UR_HOME).max() < np.pi  # the home branch: elbow up, wrist down


def test_out_of_limits_is_flagged_and_the_last_pose_held():
    cfg = RenderConfig()
    limits = [list(v) for v in cfg.robot.joint_limits]
    limits[0] = [-0.5, 0.5]
    space = JointSpace.from_limits(ROBOTS["ur10"].joint_names, limits)
    base = np.eye(4)
    base[:3, 3] = cfg.robot.base_position
    path = np.array([[0.7, 0.0, 0.9], [0.7, 0.6, 0.9]])  # the second needs a pan of about 0.9 rad
    ik = follow_path(path, base, space, 0.16)
    assert ik.reachable.tolist() == [True, False]
    assert "joint limits" in ik.reason[1]
    assert np.allclose(ik.joints[1], ik.joints[0])
