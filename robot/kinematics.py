"""UR10 kinematics from its published Denavit-Hartenberg parameters (numpy, no simulator).

The renderer records end-effector poses from PyBullet; this module is the independent reference they are
tested against, and what evaluation uses for FK of predicted joints. Frames: the DH base frame is the URDF's
`base` link (= `base_link` turned by pi about z), and the DH tool frame is the URDF's `tool0` (the flange).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DHParams:
    """Standard DH: T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)."""

    d: tuple[float, ...]
    a: tuple[float, ...]
    alpha: tuple[float, ...]


# Universal Robots' published values for the UR10 (CB series), in metres and radians.
UR10_DH = DHParams(
    d=(0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922),
    a=(0.0, -0.612, -0.5723, 0.0, 0.0, 0.0),
    alpha=(np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0),
)

# base_link -> DH base frame (the URDF's base_link-base_fixed_joint).
BASE_LINK_T_DH_BASE = np.array([[-1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])


def dh_chain(q: np.ndarray, dh: DHParams = UR10_DH) -> np.ndarray:
    """Frames of every DH link for joint angles `q` [..., 6] -> [..., 7, 4, 4] (index 0 is the base)."""
    q = np.asarray(q, dtype=np.float64)
    batch = q.shape[:-1]
    frames = np.empty(batch + (len(dh.d) + 1, 4, 4))
    T = np.broadcast_to(np.eye(4), batch + (4, 4)).copy()
    frames[..., 0, :, :] = T
    for i, (d, a, alpha) in enumerate(zip(dh.d, dh.a, dh.alpha, strict=True)):
        ct, st = np.cos(q[..., i]), np.sin(q[..., i])
        ca, sa = np.cos(alpha), np.sin(alpha)
        A = np.zeros(batch + (4, 4))
        A[..., 0, 0], A[..., 0, 1], A[..., 0, 2], A[..., 0, 3] = ct, -st * ca, st * sa, a * ct
        A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = st, ct * ca, -ct * sa, a * st
        A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = sa, ca, d
        A[..., 3, 3] = 1.0
        T = T @ A
        frames[..., i + 1, :, :] = T
    return frames


def forward_kinematics(q: np.ndarray, base_pose: np.ndarray | None = None, dh: DHParams = UR10_DH) -> np.ndarray:
    """World pose of the flange (tool0) [..., 4, 4]; `base_pose` is world_T_base_link (identity if None)."""
    T = dh_chain(q, dh)[..., -1, :, :]
    world_T_base = BASE_LINK_T_DH_BASE if base_pose is None else np.asarray(base_pose) @ BASE_LINK_T_DH_BASE
    return world_T_base @ T


def pose_matrix(position, quaternion_xyzw) -> np.ndarray:
    """4x4 from a position and an (x, y, z, w) quaternion, PyBullet's convention."""
    x, y, z, w = quaternion_xyzw
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, position
    return T
