"""The trajectory metrics, one definition each, and the one summary of them: called by every route and report
(evaluation/artifacts.py, `evaluate.py cycleae --demos`, the benches).

- End-effector (TCP) error: forward kinematics (DH) of the predicted joints puts the TCP somewhere; its distance
  from the person's hand in cm is the error (the reference robot puts its TCP exactly there).
- Joint error against the reference configuration: wrapped (a joint off by a whole turn is in the same place,
  robot/joint_space.angle_diff), in radians, RMSE over every joint and frame.
- Smoothness: the mean absolute joint change per frame (rad) and the mean absolute jerk (third difference, rad/s^3),
  averaged over the joints of each frame.
- Feasibility: the share of frames within the joint limits (robot/joint_space.within_limits).

`summarise` turns per-frame values into the figures every output reports under the same names: the mean of each,
and for the TCP error (`ee_error_cm`, the mean) also `_median` and `_p90` (the judge's: `_median`); squared joint
errors (`_joint_sq`) become `joint_rmse_rad`.
"""

from __future__ import annotations

import numpy as np
from h2r.robot.joint_space import JointSpace, angle_diff, within_limits
from h2r.robot.ur_ik import tcp_position


def tcp_error_cm(q: np.ndarray, hand: np.ndarray, base_pose: np.ndarray, tcp_offset: float) -> np.ndarray:
    """Distance (cm) from the TCP at joints `q` [N, D] to the person's hand [N, 3] (or one point [3])."""
    return 100 * np.linalg.norm(tcp_position(q, base_pose, tcp_offset) - hand, axis=-1)


def ray_split_cm(tcp: np.ndarray, hand: np.ndarray, camera_T_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The TCP's miss [N, 3] from the hand split by the camera's ray through the hand (cm, [N] each): along it (the
    depth a single view cannot see directly; signed, + beyond the hand) and across it (what the image shows).
    `camera_T_world` [N, 4, 4] or [4, 4], the demos' extrinsics."""
    E = np.broadcast_to(np.asarray(camera_T_world, float), (len(hand), 4, 4))
    eye = -np.einsum("nji,nj->ni", E[:, :3, :3], E[:, :3, 3])  # the camera centre in the world: -R^T t
    ray = hand - eye
    ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
    miss = tcp - hand
    along = np.sum(miss * ray, axis=-1)
    return 100 * along, 100 * np.linalg.norm(miss - along[:, None] * ray, axis=-1)


def joint_sq_error(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Squared wrapped joint errors [N, D] (rad^2): RMSE is the square root of their mean over any set of frames."""
    return angle_diff(q, reference) ** 2


def joint_rmse(q: np.ndarray, reference: np.ndarray) -> float:
    """Wrapped joint RMSE (rad) over every joint and frame."""
    return float(np.sqrt(joint_sq_error(q, reference).mean()))


def abs_dq(q: np.ndarray) -> np.ndarray:
    """Mean absolute joint change [N - 1] (rad per frame), over the joints of each frame pair."""
    return np.abs(np.diff(q, axis=0)).mean(1) if len(q) > 1 else np.zeros(0)


def abs_jerk(q: np.ndarray, fps: float) -> np.ndarray:
    """Mean absolute jerk [N - 3] (rad/s^3, third differences), over the joints of each frame."""
    return np.abs(np.diff(q, n=3, axis=0) * fps**3).mean(1) if len(q) > 3 else np.zeros(0)


def mean(x) -> float | None:
    """The mean of the finite values (None where there are none)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else None


def p90(x) -> float:
    return float(np.percentile(x, 90))


# Per-frame keys whose summary also gives a median (and a p90), and squared-error keys that give an RMSE.
DISTRIBUTIONS = {"ee_error_cm": {"median": np.median, "p90": p90}, "judge_ee_error_cm": {"median": np.median},
                 "judge_to_trajectory_cm": {"median": np.median},
                 "judge_render_to_trajectory_cm": {"median": np.median}}
RMSES = {"_joint_sq": "joint_rmse_rad", "_judge_sq": "judge_joint_rmse_rad"}


def summarise(per_frame: dict[str, np.ndarray]) -> dict[str, float | None]:
    """Per-frame values (key -> [N] floats; keys starting with '_' are inputs only) -> the reported figures."""
    out: dict[str, float | None] = {k: mean(v) for k, v in per_frame.items() if not k.startswith("_")}
    for k, stats in DISTRIBUTIONS.items():
        if k in per_frame and np.size(per_frame[k]):
            e = np.asarray(per_frame[k], float)
            out.update({f"{k}_{name}": float(stat(e)) for name, stat in stats.items()})
    for k, name in RMSES.items():
        if k in per_frame and np.size(per_frame[k]):
            out[name] = float(np.sqrt(np.mean(per_frame[k])))
    return out


def trajectory_metrics(q: np.ndarray, hand: np.ndarray, reference: np.ndarray, space: JointSpace,
                       base_pose: np.ndarray, tcp_offset: float, fps: float) -> dict:
    """q, reference: [N, D] radians; hand: [N, 3] world. Returns a flat dict of floats (the report's names)."""
    q, reference = np.asarray(q, float), np.asarray(reference, float)
    rmse = joint_rmse(q, reference)
    dq, jerk = abs_dq(q), abs_jerk(q, fps)
    out = summarise({"ee_error_cm": tcp_error_cm(q, hand, base_pose, tcp_offset),
                     "within_limits": within_limits(q, space.lower, space.upper)})
    return {**out, "joint_rmse_rad": rmse, "joint_rmse_deg": float(np.degrees(rmse)),
            "mean_abs_dq_rad": float(dq.mean()) if len(dq) else 0.0,
            "mean_abs_jerk_rad_s3": float(jerk.mean()) if len(jerk) else 0.0,
            "frames": int(len(q))}
