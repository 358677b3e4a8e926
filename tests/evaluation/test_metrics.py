"""The metrics at known values: one definition each (evaluation/metrics.py), the one summary of them."""

import numpy as np
import pytest
from h2r.evaluation import metrics
from h2r.robot.joint_space import JointSpace, within_limits
from h2r.robot.ur_ik import tcp_position

BASE = np.eye(4)
BASE[2, 3] = 0.72
OFFSET = 0.15
Q = np.array([[0.1, -1.2, 1.4, -1.6, -1.5, 0.2], [0.4, -1.0, 1.1, -1.7, -1.5, -0.3],
              [-0.3, -1.5, 1.9, -1.9, -1.4, 0.0]])


def test_a_joint_off_by_a_full_turn_is_no_error():
    turned = Q + np.array([0, 0, 0, 2 * np.pi, -2 * np.pi, 4 * np.pi])
    assert metrics.joint_rmse(turned, Q) == pytest.approx(0.0, abs=1e-12)
    assert metrics.joint_rmse(Q + 0.1, Q) == pytest.approx(0.1)
    # 0.25 rad on one joint of six: sqrt(0.25^2 / 6)
    off = Q.copy()
    off[:, 0] += 0.25
    assert metrics.joint_rmse(off, Q) == pytest.approx(0.25 / np.sqrt(6))


def test_the_reference_robot_has_no_tcp_error_and_an_offset_hand_its_distance():
    hand = tcp_position(Q, BASE, OFFSET)
    np.testing.assert_allclose(metrics.tcp_error_cm(Q, hand, BASE, OFFSET), 0.0, atol=1e-9)
    np.testing.assert_allclose(metrics.tcp_error_cm(Q, hand + [0.03, 0.04, 0.0], BASE, OFFSET), 5.0)


def test_within_limits_and_smoothness_at_known_values():
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    q = np.array([[0.0, 0.0], [1.0, -1.0], [1.0 + 1e-6, 0.0], [0.0, np.nan]])
    assert within_limits(q, lo, hi).tolist() == [True, True, False, False]
    assert JointSpace(("a", "b"), tuple(lo), tuple(hi)).within(q).tolist() == [True, True, False, False]
    ramp = np.c_[np.arange(5) * 0.1, np.zeros(5)]
    np.testing.assert_allclose(metrics.abs_dq(ramp), 0.05)  # 0.1 on one joint of two
    np.testing.assert_allclose(metrics.abs_jerk(ramp, 10.0), 0.0, atol=1e-9)  # a ramp has no jerk
    cubic = np.c_[(np.arange(6) / 10.0) ** 3, np.zeros(6)]
    np.testing.assert_allclose(metrics.abs_jerk(cubic, 10.0), 3.0)  # d3(t^3)/dt3 = 6, over two joints


def test_summarise_gives_means_percentiles_and_rmses_under_the_reported_names():
    e = np.array([1.0, 2.0, 3.0, 4.0, 10.0])
    out = metrics.summarise({"ee_error_cm": e, "within_limits": np.array([1.0, 0.0, 1.0, 1.0]),
                             "_joint_sq": np.array([0.01, 0.03]), "empty": np.array([np.nan])})
    assert out["ee_error_cm"] == pytest.approx(4.0) and out["ee_error_cm_median"] == 3.0
    assert out["ee_error_cm_p90"] == pytest.approx(7.6)  # between 4 and 10, 0.6 of the way
    assert out["within_limits"] == 0.75 and out["joint_rmse_rad"] == pytest.approx(np.sqrt(0.02))
    assert out["empty"] is None and "_joint_sq" not in out


def test_trajectory_metrics_use_the_reports_names():
    space = JointSpace(tuple("abcdef"), (-np.pi,) * 6, (np.pi,) * 6)
    hand = tcp_position(Q, BASE, OFFSET)
    m = metrics.trajectory_metrics(Q, hand + [0.0, 0.0, 0.02], Q, space, BASE, OFFSET, fps=15)
    assert m["ee_error_cm"] == pytest.approx(2.0) and m["ee_error_cm_median"] == pytest.approx(2.0)
    assert m["joint_rmse_rad"] == 0.0 and m["within_limits"] == 1.0 and m["frames"] == 3
    assert "ee_error_cm_mean" not in m


def test_the_miss_splits_along_and_across_the_cameras_ray_through_the_hand():
    from h2r.sim.camera import Camera
    from h2r.sim.config import RenderConfig

    cam = Camera.from_config(RenderConfig().camera, 64)
    hand = np.array([[0.7, 0.0, 0.8], [0.6, 0.2, 0.9]])
    eye = np.asarray(cam.eye, float)
    ray = (hand - eye) / np.linalg.norm(hand - eye, axis=1, keepdims=True)
    side = np.cross(ray, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    tcp = hand + 0.05 * ray + 0.02 * side  # 5 cm beyond the hand, 2 cm to its side
    along, across = metrics.ray_split_cm(tcp, hand, cam.extrinsics())
    assert along == pytest.approx([5.0, 5.0], abs=1e-6) and across == pytest.approx([2.0, 2.0], abs=1e-6)
    along, _ = metrics.ray_split_cm(hand - 0.03 * ray, hand, np.stack([cam.extrinsics()] * 2))
    assert along == pytest.approx([-3.0, -3.0], abs=1e-6)  # nearer the camera than the hand: negative
