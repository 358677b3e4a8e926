"""Smooth random joint-space motion within limits, clear of the table and of the robot itself.

A trajectory is a chain of waypoints joined by minimum-jerk segments (zero velocity and acceleration at each
waypoint, so motion starts and stops like a person's or a controller's would). Frames are sampled at a fixed
rate along the whole chain. Every sampled configuration and every waypoint is collision-checked; a waypoint
whose segment collides is drawn again. The start is drawn uniformly within the limits until one is free.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from render.config import MotionConfig
from robot.joint_space import JointSpace


class UnsatisfiableMotionError(ValueError):
    """The joint limits and the scene leave no (or almost no) collision-free configuration."""


def minimum_jerk(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Positions at normalised times s in [0, 1] [N] -> [N, dof]."""
    s = np.clip(s, 0.0, 1.0)[:, None]
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _segment_duration(q0: np.ndarray, q1: np.ndarray, cfg: MotionConfig) -> float:
    # Minimum-jerk peak speed is 1.875 * distance / duration.
    return max(cfg.min_segment_s, 1.875 * float(np.max(np.abs(q1 - q0))) / cfg.max_joint_speed)


def random_trajectory(
    joint_space: JointSpace,
    n_frames: int,
    cfg: MotionConfig,
    rng: np.random.Generator,
    in_collision: Callable[[np.ndarray], bool],
) -> np.ndarray:
    """`n_frames` joint configurations [n_frames, dof] (radians) sampled at cfg.fps along one trajectory."""
    lo, hi = np.asarray(joint_space.lower), np.asarray(joint_space.upper)
    failures = 0

    def fail(what: str) -> None:
        nonlocal failures
        failures += 1
        if failures > cfg.max_tries:
            raise UnsatisfiableMotionError(
                f"{what}: {failures} samples in a row collided with the scene or the robot itself. The joint "
                f"limits {joint_space.to_dict()} and clearance {cfg.clearance} m leave (almost) no free space; "
                "widen robot.joint_limits or move the table"
            )

    q = joint_space.sample(rng)
    while in_collision(q):
        fail("start configuration")
        q = joint_space.sample(rng)
    failures = 0

    frames = [q]
    dt = 1.0 / cfg.fps
    t_next = dt  # time of the next frame, measured from the current waypoint
    while len(frames) < n_frames:
        target = np.clip(q + rng.uniform(-cfg.max_step, cfg.max_step, q.shape), lo, hi)
        T = _segment_duration(q, target, cfg)
        times = np.arange(t_next, T + 1e-9, dt)
        # Check every frame and the waypoint. Between two frames a joint moves at most max_joint_speed / fps
        # (0.06 rad by default, a few cm at the gripper), which motion.clearance is there to cover.
        # The waypoint goes first: most rejected segments end in the table, and one check then rejects them.
        check = minimum_jerk(q, target, np.r_[1.0, times / T])
        if any(in_collision(c) for c in check):
            fail("random motion segment")
            continue
        failures = 0
        frames.extend(minimum_jerk(q, target, times / T))
        t_next = (times[-1] + dt - T) if len(times) else t_next - T
        q = target
    out = np.asarray(frames[:n_frames])
    return np.clip(out, lo, hi)
