"""Post-processing of a route's joints: unwrapping, smoothing, clamping, timing against the robot's limits."""

import numpy as np
import pytest
from h2r.conversion.postprocess import PostprocessConfig, derivatives, postprocess, unwrap

NAMES = ["pan", "wrist"]
NORM = (np.array([-1.4, -np.pi]), np.array([1.4, np.pi]))  # pan: task range; wrist: a full turn
ROBOT = (np.array([-2 * np.pi, -2 * np.pi]), np.array([2 * np.pi, 2 * np.pi]))
VMAX = np.array([2.0, 3.0])


def wrap(q):
    return (np.asarray(q) + np.pi) % (2 * np.pi) - np.pi


def run(q, fps=15.0, **cfg):
    return postprocess(q, fps, NORM, ROBOT, VMAX, NAMES, PostprocessConfig(**cfg))


def test_a_wrist_turning_past_pi_is_unwrapped_and_kept_inside_the_robot_limits():
    t = np.arange(40) / 15
    true = np.c_[0.2 * np.sin(t), 2.6 + 0.02 * 15 * t]  # the wrist passes pi at about frame 27
    seen = np.c_[true[:, 0], wrap(true[:, 1])]
    assert np.abs(np.diff(seen[:, 1])).max() > 6  # the network's view: a jump of almost 2 pi
    traj = run(seen, smoothing="none", timing="flag")
    assert np.allclose(traj.q, true, atol=1e-9)
    assert traj.flagged()["unwrapped"] == [int(np.argmax(np.abs(np.diff(seen[:, 1])) > 6)) + 1]
    assert traj.unwrapped_joints == ["wrist"]  # the pan joint's range is not a full turn
    off = run(seen, smoothing="none", timing="flag", unwrap=False)
    assert np.abs(np.diff(off.q[:, 1])).max() > 6 and not off.flagged()["unwrapped"]


def test_unwrap_recentres_by_whole_turns():
    q = np.c_[np.zeros(5), np.full(5, 7.0)]
    out, jumped, full = unwrap(q, *NORM)
    assert full == [1] and np.allclose(out[:, 1], 7.0 - 2 * np.pi) and not jumped.any()


@pytest.mark.parametrize("method", ["savgol", "one_euro"])
def test_smoothing_removes_jitter(method):
    rng = np.random.default_rng(0)
    t = np.arange(90) / 15
    true = np.c_[0.8 * np.sin(t), 0.5 * np.cos(0.7 * t)]
    noisy = true + rng.normal(0, 0.03, true.shape)
    traj = run(noisy, smoothing=method, timing="flag")
    jitter = np.abs(np.diff(traj.q, 2, axis=0)).mean() / np.abs(np.diff(noisy, 2, axis=0)).mean()
    assert jitter < 0.35
    if method == "savgol":  # zero-phase: closer to the truth than the raw signal (One Euro is causal, so it lags)
        assert np.sqrt(np.mean((traj.q - true) ** 2)) < 0.6 * np.sqrt(np.mean((noisy - true) ** 2))


def test_clamping_to_the_task_range_flags_the_frames():
    q = np.c_[np.linspace(0, 1.39, 10), np.zeros(10)]
    # Savitzky-Golay of a line is the line; the task limits of the pan joint are +-1.4, so nothing is clamped...
    assert not run(q, limits="task", timing="flag").flagged()["clamped"]
    # ...until the range is narrower than the motion.
    narrow = postprocess(q, 15, NORM, (np.array([-1.0, -4.0]), np.array([1.0, 4.0])), VMAX, NAMES,
                         PostprocessConfig(smoothing="none", timing="flag"))
    assert narrow.q[:, 0].max() == pytest.approx(1.0)
    assert narrow.flagged()["clamped"] == [i for i in range(10) if q[i, 0] > 1.0]


def test_timing_scale_brings_speed_and_acceleration_within_limits():
    fps = 15.0
    t = np.arange(60) / fps
    q = np.c_[1.2 * np.sin(2 * t), np.zeros(60)]  # peak speed 2.4 rad/s > 2.0; peak acceleration 4.8 rad/s^2
    traj = run(q, smoothing="none", timing="scale")
    v, a = derivatives(traj.q, np.diff(traj.t).mean())
    assert traj.time_scale > 1.1
    assert np.abs(v).max() <= VMAX[0] + 1e-6 and np.abs(a).max() <= 10.0 + 1e-6
    assert np.abs(v).max() == pytest.approx(VMAX[0], rel=1e-6)  # the smallest factor: exactly at the limit
    assert np.allclose(traj.q, q)  # the path is unchanged, only the time stamps stretch
    assert not traj.flagged().get("over_velocity")
    # An acceleration-bound case: the factor is the square root of the acceleration ratio.
    slow = run(q, smoothing="none", timing="scale", max_acceleration=1.2, velocity_scale=10)
    a_raw = derivatives(q, 1 / fps)[1]
    assert slow.time_scale == pytest.approx(np.sqrt(np.abs(a_raw).max() / 1.2))


def test_timing_flag_keeps_the_clock_and_flags_fast_frames():
    t = np.arange(60) / 15
    q = np.c_[1.2 * np.sin(2 * t), np.zeros(60)]
    traj = run(q, smoothing="none", timing="flag")
    v = derivatives(q, 1 / 15)[0]
    assert traj.time_scale == 1.0 and np.allclose(traj.t, t)
    assert traj.flagged()["over_velocity"] == np.flatnonzero(np.abs(v[:, 0]) > 2.0).tolist() != []


def test_short_sequences_survive():
    for n in (1, 2, 4):
        traj = run(np.zeros((n, 2)))
        assert traj.q.shape == (n, 2) and len(traj.frame_flags()) == n


def test_the_speed_check_sees_frame_to_frame_jitter_and_a_single_spike():
    """The moves the robot executes: a joint alternating +-0.5 rad every frame moves at 15 rad/s each frame, and a
    one-frame spike is two fast moves (a central difference sees neither)."""
    n = 54
    jitter = np.zeros((n, 2))
    jitter[:, 0] = 0.5 * (-1.0) ** np.arange(n)
    traj = run(jitter, smoothing="none", timing="flag")
    assert traj.flagged()["over_velocity"] == list(range(n - 1))  # every move; the last frame makes none
    assert traj.flagged()["over_acceleration"] == list(range(1, n - 1))
    v, a = derivatives(jitter, 1 / 15)
    assert np.allclose(np.abs(v[:-1, 0]), 15.0) and np.allclose(np.abs(a[1:-1, 0]), 450.0)
    scaled = run(jitter, smoothing="none", timing="scale")
    assert scaled.time_scale >= 15.0 / VMAX[0] - 1e-9  # slowed until each move is within the limit
    spike = np.zeros((n, 2))
    spike[20, 0] = 0.5
    flagged = run(spike, smoothing="none", timing="flag").flagged()["over_velocity"]
    assert flagged == [19, 20]  # the move up to the spike and the move back
