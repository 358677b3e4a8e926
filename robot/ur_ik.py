"""Closed-form inverse kinematics of the UR arms (standard DH), and continuous IK along a path.

For a flange pose the UR geometry has up to eight solutions: shoulder left/right (theta1), wrist up/down
(theta5) and elbow up/down (theta3); theta6, theta2 and theta4 then follow. The derivation is the usual one
for this joint layout (parallel axes 2-3-4, wrist offsets d4, d5, d6): the wrist centre fixes theta1, the
flange height above the shoulder plane fixes theta5, the tool's x/y axes fix theta6, and the remaining planar
2R chain gives theta2 and theta3. Every solution is checked by forward kinematics before it is returned.

`follow_path` turns a sequence of gripper (TCP) positions into a joint trajectory with no branch flips: the
first frame takes the solution nearest a home configuration, every later one the solution nearest the
previous frame (each joint may be shifted by 2 pi to stay within limits and close).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from h2r.robot.joint_space import JointSpace, wrap_angle
from h2r.robot.kinematics import BASE_LINK_T_DH_BASE, UR10_DH, DHParams, dh_chain, forward_kinematics

# Elbow up, tool pointing down, wrist clear of the forearm: the UR's usual "home" for table-top work.
UR_HOME = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


def _dh_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def ik_flange(T: np.ndarray, dh: DHParams = UR10_DH, tol: float = 1e-5) -> np.ndarray:
    """All joint solutions [K, 6] (K <= 8, angles in [-pi, pi)) for the flange pose T in the DH base frame."""
    d1, _, _, d4, d5, d6 = dh.d
    _, a2, a3, _, _, _ = dh.a
    T = np.asarray(T, float)
    p06, R = T[:3, 3], T[:3, :3]
    p05 = p06 - d6 * R[:, 2]
    r = np.hypot(p05[0], p05[1])
    if r < abs(d4) + 1e-9:
        return np.zeros((0, 6))
    psi = np.arctan2(p05[1], p05[0])
    phi = np.arccos(np.clip(d4 / r, -1, 1))
    out = []
    for t1 in (psi + phi + np.pi / 2, psi - phi + np.pi / 2):
        s1, c1 = np.sin(t1), np.cos(t1)
        c5 = (p06[0] * s1 - p06[1] * c1 - d4) / d6
        if abs(c5) > 1 + 1e-9:
            continue
        for t5 in (np.arccos(np.clip(c5, -1, 1)), -np.arccos(np.clip(c5, -1, 1))):
            s5 = np.sin(t5)
            if abs(s5) < 1e-9:  # wrist singularity: theta6 is free; keep it at zero
                t6 = 0.0
            else:
                t6 = np.arctan2((-R[0, 1] * s1 + R[1, 1] * c1) / s5, (R[0, 0] * s1 - R[1, 0] * c1) / s5)
            T01 = _dh_matrix(t1, d1, 0.0, dh.alpha[0])
            T45 = _dh_matrix(t5, d5, 0.0, dh.alpha[4])
            T56 = _dh_matrix(t6, d6, 0.0, dh.alpha[5])
            T14 = np.linalg.inv(T01) @ T @ np.linalg.inv(T45 @ T56)
            px, pz = T14[0, 3], T14[1, 3]  # frame 1's x/y plane is the arm plane (alpha1 = pi/2)
            dist2 = px * px + pz * pz
            c3 = (dist2 - a2 * a2 - a3 * a3) / (2 * a2 * a3)
            if abs(c3) > 1 + 1e-9:
                continue
            for t3 in (np.arccos(np.clip(c3, -1, 1)), -np.arccos(np.clip(c3, -1, 1))):
                t2 = np.arctan2(pz, px) - np.arctan2(a3 * np.sin(t3), a2 + a3 * np.cos(t3))
                T12 = _dh_matrix(t2, 0.0, a2, dh.alpha[1])
                T23 = _dh_matrix(t3, 0.0, a3, dh.alpha[2])
                T34 = np.linalg.inv(T12 @ T23) @ T14
                t4 = np.arctan2(T34[1, 0], T34[0, 0])
                out.append([t1, t2, t3, t4, t5, t6])
    if not out:
        return np.zeros((0, 6))
    q = wrap_angle(out)
    fk = dh_chain(q, dh)[:, -1]
    good = np.linalg.norm(fk - T, axis=(1, 2)) < tol  # drops the spurious branches the clipping let through
    return q[good]


def nearest_in_limits(solutions: np.ndarray, ref: np.ndarray, space: JointSpace) -> np.ndarray | None:
    """For each solution, shift each joint by a multiple of 2 pi to be in limits and nearest `ref`; return the
    solution nearest `ref` overall (None if none fits the limits)."""
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    best, best_d = None, np.inf
    for q in solutions:
        shifted = np.empty_like(q)
        ok = True
        for j, v in enumerate(q):
            cands = v + 2 * np.pi * np.arange(-2, 3)
            cands = cands[(cands >= lo[j] - 1e-9) & (cands <= hi[j] + 1e-9)]
            if not len(cands):
                ok = False
                break
            shifted[j] = cands[np.argmin(np.abs(cands - ref[j]))]
        if ok:
            d = float(np.max(np.abs(shifted - ref)))
            if d < best_d:
                best, best_d = np.clip(shifted, lo, hi), d
    return best


def ik_nearest(world_T_flange: np.ndarray, base_pose: np.ndarray, space: JointSpace, ref: np.ndarray,
               dh: DHParams = UR10_DH) -> np.ndarray | None:
    """The joints within `space` putting the flange at the world pose `world_T_flange` [4, 4] nearest `ref` (a UR
    with world_T_base_link `base_pose`); None where no solution fits the limits."""
    T = np.linalg.inv(np.asarray(base_pose) @ BASE_LINK_T_DH_BASE) @ np.asarray(world_T_flange, float)
    sols = ik_flange(T, dh)
    return nearest_in_limits(sols, np.asarray(ref, float), space) if len(sols) else None


@dataclass
class PathIK:
    """Result of `follow_path`: joints [N, 6] radians, and which frames had a valid solution."""

    joints: np.ndarray
    reachable: np.ndarray  # [N] bool: an in-limit, collision-free solution was found (else the last one is held)
    reason: list[str]  # per frame: "" or why it is unreachable


def tool_down_pose(tcp_world: np.ndarray, base_xy: np.ndarray, tcp_offset: float) -> np.ndarray:
    """World flange pose putting the TCP at `tcp_world`, tool z pointing down, tool x along the line from the
    robot base to the target (so wrist 3 turns with the pan joint rather than spinning)."""
    d = np.asarray(tcp_world[:2], float) - np.asarray(base_xy, float)
    yaw = np.arctan2(d[1], d[0])
    x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = np.asarray(tcp_world, float) - tcp_offset * z
    return T


def follow_path(
    tcp_path: np.ndarray,
    base_pose: np.ndarray,
    space: JointSpace,
    tcp_offset: float,
    in_collision: Callable[[np.ndarray], bool] | None = None,
    home: np.ndarray = UR_HOME,
    dh: DHParams = UR10_DH,
) -> PathIK:
    """Continuous IK along world TCP positions [N, 3] for a UR with world_T_base_link `base_pose`."""
    world_T_dh = np.asarray(base_pose) @ BASE_LINK_T_DH_BASE
    dh_T_world = np.linalg.inv(world_T_dh)
    base_xy = np.asarray(base_pose)[:2, 3]
    n = len(tcp_path)
    joints = np.zeros((n, 6))
    reachable = np.zeros(n, bool)
    reason = [""] * n
    prev = np.asarray(home, float)
    for i, target in enumerate(np.asarray(tcp_path, float)):
        T = dh_T_world @ tool_down_pose(target, base_xy, tcp_offset)
        sols = ik_flange(T, dh)
        q = nearest_in_limits(sols, prev, space) if len(sols) else None
        if q is None:
            reason[i] = "no IK solution" if not len(sols) else "no IK solution within the joint limits"
        elif in_collision is not None and in_collision(q):
            reason[i], q = "the solution collides with the table or the robot", None
        if q is None:
            joints[i] = prev
            continue
        joints[i], reachable[i], prev = q, True, q
    return PathIK(joints, reachable, reason)


def tcp_position(q: np.ndarray, base_pose: np.ndarray, tcp_offset: float) -> np.ndarray:
    """World TCP positions [..., 3] of joint vectors [..., 6] (flange + tcp_offset along the flange z)."""
    T = forward_kinematics(q, base_pose)
    return T[..., :3, 3] + tcp_offset * T[..., :3, 2]
