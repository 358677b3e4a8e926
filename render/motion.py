"""Smooth random joint-space motion within limits, clear of the table and of the robot itself.

A trajectory is a chain of waypoints joined by minimum-jerk segments (zero velocity and acceleration at each
waypoint, so motion starts and stops like a person's or a controller's would). Frames are sampled at a fixed
rate along the whole chain. Every sampled configuration and every waypoint is collision-checked; a waypoint
whose segment collides is drawn again. The start is drawn uniformly within the limits until one is free.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from h2r.robot.joint_space import JointSpace
from h2r.robot.kinematics import BASE_LINK_T_DH_BASE
from h2r.robot.ur_ik import UR_HOME, ik_flange, nearest_in_limits, tool_down_pose
from h2r.sim.config import MotionConfig


class UnsatisfiableMotionError(ValueError):
    """The joint limits and the scene leave no (or almost no) collision-free configuration."""


def minimum_jerk(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Positions at normalised times s in [0, 1] [N] -> [N, dof]."""
    s = np.clip(s, 0.0, 1.0)[:, None]
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _segment_duration(q0: np.ndarray, q1: np.ndarray, cfg: MotionConfig) -> float:
    # Minimum-jerk peak speed is 1.875 * distance / duration.
    return max(cfg.min_segment_s, 1.875 * float(np.max(np.abs(q1 - q0))) / cfg.max_joint_speed)


def _workspace_waypoints(space: JointSpace, cfg: MotionConfig, rng: np.random.Generator, base_pose: np.ndarray,
                         tcp_offset: float) -> Callable[[np.ndarray | None], np.ndarray | None]:
    """A waypoint drawer for motion.space 'workspace': q -> the next waypoint (None when the drawn pose has no
    solution near q), None -> a start near the UR home."""
    world_T_dh = np.asarray(base_pose) @ BASE_LINK_T_DH_BASE
    dh_T_world = np.linalg.inv(world_T_dh)
    base_xy = np.asarray(base_pose)[:2, 3]
    box = np.asarray(cfg.workspace_box, float)

    def draw(q: np.ndarray | None) -> np.ndarray | None:
        tcp = rng.uniform(box[:, 0], box[:, 1])
        flange = tool_down_pose(tcp, base_xy, tcp_offset)
        yaw = np.deg2rad(rng.uniform(-cfg.max_yaw_deg, cfg.max_yaw_deg))
        axis_angle = rng.uniform(0, 2 * np.pi)
        tilt = np.deg2rad(cfg.max_tilt_deg) * np.sqrt(rng.uniform())  # uniform over the cone's cap, roughly
        axis = np.array([np.cos(axis_angle), np.sin(axis_angle), 0.0])
        R = _rotation(axis, tilt) @ flange[:3, :3] @ _rotation(np.array([0.0, 0.0, 1.0]), yaw)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = tcp - tcp_offset * R[:, 2]  # the TCP stays where it was drawn, whatever the tilt
        sols = ik_flange(dh_T_world @ T)
        ref = UR_HOME if q is None else q
        best = nearest_in_limits(sols, ref, space) if len(sols) else None
        if best is None or (q is not None and np.max(np.abs(best - q)) > cfg.workspace_max_step):
            return None
        return best

    return draw


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about the unit `axis` by `angle` (Rodrigues)."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def random_trajectory(
    joint_space: JointSpace,
    n_frames: int,
    cfg: MotionConfig,
    rng: np.random.Generator,
    in_collision: Callable[[np.ndarray], bool],
    tool: tuple[np.ndarray, float] | None = None,
) -> np.ndarray:
    """`n_frames` joint configurations [n_frames, dof] (radians) sampled at cfg.fps along one trajectory.
    `tool` is (world_T_base_link, TCP offset): what `cfg.space == "workspace"` needs to solve its waypoints."""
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

    if cfg.space == "workspace":
        if tool is None:
            raise ValueError("motion.space 'workspace' needs the robot's base pose and TCP offset")
        draw = _workspace_waypoints(joint_space, cfg, rng, *tool)
    else:
        def draw(q):
            if q is None:
                return joint_space.sample(rng)
            return np.clip(q + rng.uniform(-cfg.max_step, cfg.max_step, q.shape), lo, hi)

    q = draw(None)
    while q is None or in_collision(q):
        fail("start configuration")
        q = draw(None)
    failures = 0

    frames = [q]
    dt = 1.0 / cfg.fps
    t_next = dt  # time of the next frame, measured from the current waypoint
    while len(frames) < n_frames:
        target = draw(q)
        if target is None:
            fail("workspace waypoint (no IK solution within the limits and motion.workspace_max_step)")
            continue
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
