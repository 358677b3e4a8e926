"""The trajectory metrics, one definition each, called by every route and report (evaluation/artifacts.py,
`evaluate.py cycleae --demos`, bench/pose_route.py).

- End-effector (TCP) error: forward kinematics (DH) of the predicted joints puts the TCP somewhere; its distance
  from the person's hand in cm is the error (the reference robot puts its TCP exactly there).
- Joint error against the reference configuration: wrapped (a joint off by a whole turn is in the same place,
  robot/joint_space.angle_diff), in radians, RMSE over every joint and frame.
- Smoothness: the mean absolute joint change per frame (rad) and the mean absolute jerk (third difference, rad/s^3),
  averaged over the joints of each frame.
- Feasibility: the share of frames within the joint limits.
"""

from __future__ import annotations

import numpy as np

from robot.joint_space import JointSpace, angle_diff
from robot.ur_ik import tcp_position


def tcp_error_cm(q: np.ndarray, hand: np.ndarray, base_pose: np.ndarray, tcp_offset: float) -> np.ndarray:
    """Distance (cm) from the TCP at joints `q` [N, D] to the person's hand [N, 3] (or one point [3])."""
    return 100 * np.linalg.norm(tcp_position(q, base_pose, tcp_offset) - hand, axis=-1)


def joint_sq_error(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Squared wrapped joint errors [N, D] (rad^2): RMSE is the square root of their mean over any set of frames."""
    return angle_diff(q, reference) ** 2


def abs_dq(q: np.ndarray) -> np.ndarray:
    """Mean absolute joint change [N - 1] (rad per frame), over the joints of each frame pair."""
    return np.abs(np.diff(q, axis=0)).mean(1) if len(q) > 1 else np.zeros(0)


def abs_jerk(q: np.ndarray, fps: float) -> np.ndarray:
    """Mean absolute jerk [N - 3] (rad/s^3, third differences), over the joints of each frame."""
    return np.abs(np.diff(q, n=3, axis=0) * fps**3).mean(1) if len(q) > 3 else np.zeros(0)


def trajectory_metrics(q: np.ndarray, hand: np.ndarray, reference: np.ndarray, space: JointSpace,
                       base_pose: np.ndarray, tcp_offset: float, fps: float) -> dict:
    """q, reference: [N, D] radians; hand: [N, 3] world. Returns a flat dict of floats."""
    q, reference = np.asarray(q, float), np.asarray(reference, float)
    err_cm = tcp_error_cm(q, hand, base_pose, tcp_offset)
    rmse = float(np.sqrt(joint_sq_error(q, reference).mean()))
    dq, jerk = abs_dq(q), abs_jerk(q, fps)
    return {
        "ee_error_cm_mean": float(err_cm.mean()),
        "ee_error_cm_median": float(np.median(err_cm)),
        "ee_error_cm_p90": float(np.percentile(err_cm, 90)),
        "joint_rmse_rad": rmse,
        "joint_rmse_deg": float(np.degrees(rmse)),
        "within_limits": float(space.within(q).mean()),
        "mean_abs_dq_rad": float(dq.mean()) if len(dq) else 0.0,
        "mean_abs_jerk_rad_s3": float(jerk.mean()) if len(jerk) else 0.0,
        "frames": int(len(q)),
    }
