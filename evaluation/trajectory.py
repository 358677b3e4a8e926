"""Trajectory metrics of predicted robot joints against a demo's ground truth (shared by every route).

End-effector error: forward kinematics (DH) of the predicted joints puts the TCP somewhere; its distance from the
person's hand is the error (the reference robot puts its TCP exactly there). Joint RMSE is against the reference
configuration. Smoothness is the mean absolute joint change per frame and the mean absolute jerk (third
difference, per s^3).
"""

from __future__ import annotations

import numpy as np

from robot.joint_space import JointSpace
from robot.ur_ik import tcp_position


def tcp_error_cm(q: np.ndarray, hand: np.ndarray, base_pose: np.ndarray, tcp_offset: float) -> np.ndarray:
    """Distance (cm) from the TCP at joints `q` [N, D] to the person's hand [N, 3] (or one point [3])."""
    return 100 * np.linalg.norm(tcp_position(q, base_pose, tcp_offset) - hand, axis=-1)


def trajectory_metrics(q: np.ndarray, hand: np.ndarray, reference: np.ndarray, space: JointSpace,
                       base_pose: np.ndarray, tcp_offset: float, fps: float) -> dict:
    """q, reference: [N, D] radians; hand: [N, 3] world. Returns a flat dict of floats."""
    q, reference = np.asarray(q, float), np.asarray(reference, float)
    err_cm = tcp_error_cm(q, hand, base_pose, tcp_offset)
    dq = np.diff(q, axis=0)
    jerk = np.diff(q, n=3, axis=0) * fps**3 if len(q) > 3 else np.zeros((1, q.shape[1]))
    return {
        "ee_error_cm_mean": float(err_cm.mean()),
        "ee_error_cm_median": float(np.median(err_cm)),
        "ee_error_cm_p90": float(np.percentile(err_cm, 90)),
        "joint_rmse_deg": float(np.degrees(np.sqrt(((q - reference) ** 2).mean()))),
        "within_limits": float(space.within(q).mean()),
        "mean_abs_dq_rad": float(np.abs(dq).mean()) if len(dq) else 0.0,
        "mean_abs_jerk_rad_s3": float(np.abs(jerk).mean()),
        "frames": int(len(q)),
    }
