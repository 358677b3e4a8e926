import numpy as np
import pytest
from h2r.datasets.robot_frames import RobotFrames
from h2r.robot.joint_space import JointSpace
from h2r.sim.config import RenderConfig


def test_round_trip_and_limits_map_to_unit_interval():
    cfg = RenderConfig()
    js = JointSpace.from_limits([f"j{i}" for i in range(6)], cfg.robot.joint_limits)
    q = js.sample(np.random.default_rng(0))
    np.testing.assert_allclose(js.denormalize(js.normalize(q)), q, atol=1e-12)
    np.testing.assert_allclose(js.normalize(js.lower), 0.0)
    np.testing.assert_allclose(js.normalize(js.upper), 1.0)
    u = np.random.default_rng(1).uniform(size=(100, 6))
    np.testing.assert_allclose(js.normalize(js.denormalize(u)), u, atol=1e-12)


def test_bad_limits_are_rejected():
    with pytest.raises(ValueError, match="lower limit"):
        JointSpace.from_limits(["a"], [(1.0, -1.0)])
    with pytest.raises(ValueError, match="expected 2 joint limits"):
        JointSpace.from_limits(["a", "b"], [(0.0, 1.0)])


def test_recorded_joints_within_limits_and_consistent(tiny_dataset):
    ds = RobotFrames(tiny_dataset)
    j = ds.manifest["joints"]
    js = JointSpace(tuple(j["names"]), tuple(j["lower"]), tuple(j["upper"]))
    assert js.within(ds.labels["joints_rad"]).all()
    assert ((ds.labels["joints_norm"] >= 0) & (ds.labels["joints_norm"] <= 1)).all()
    np.testing.assert_allclose(js.normalize(ds.labels["joints_rad"]), ds.labels["joints_norm"], atol=1e-9)


def test_motion_is_smooth_within_episodes(tiny_dataset):
    ds = RobotFrames(tiny_dataset)
    q, ep = ds.labels["joints_rad"], ds.labels["episode"]
    same = ep[1:] == ep[:-1]
    step = np.abs(np.diff(q, axis=0))[same]
    fps = ds.manifest["fps"]
    speed = ds.manifest["config"]["motion"]["max_joint_speed"]
    # No joint moves faster than the configured peak speed between two frames (small slack for sampling).
    assert step.max() <= speed / fps * 1.05
    assert step.max() > 0  # and it does move
