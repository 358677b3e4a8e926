"""UR forward kinematics in torch: differentiable, batched, on any device; the same DH chain as
`robot.kinematics` (numpy), which it is tested against.

For losses and metrics in the gripper's space: joint-space L2 weighs a wrist radian like a shoulder radian,
while the shoulder moves the gripper a metre and the last wrist joint not at all. `TcpKinematics` maps a batch of
normalised joint vectors (what J_E outputs) to world TCP positions in metres.
"""

from __future__ import annotations

import numpy as np
import torch
from h2r.robot.joint_space import JointSpace
from h2r.robot.kinematics import BASE_LINK_T_DH_BASE, UR10_DH, DHParams


def dh_flange(q: torch.Tensor, dh: DHParams = UR10_DH) -> torch.Tensor:
    """Flange pose in the DH base frame [..., 4, 4] for joint angles `q` [..., 6] (radians)."""
    T = None
    for i, (d, a, alpha) in enumerate(zip(dh.d, dh.a, dh.alpha, strict=True)):
        ct, st = torch.cos(q[..., i]), torch.sin(q[..., i])
        ca, sa = float(np.cos(alpha)), float(np.sin(alpha))
        zero, one = torch.zeros_like(ct), torch.ones_like(ct)
        A = torch.stack([torch.stack([ct, -st * ca, st * sa, a * ct], -1),
                         torch.stack([st, ct * ca, -ct * sa, a * st], -1),
                         torch.stack([zero, zero + sa, zero + ca, zero + d], -1),
                         torch.stack([zero, zero, zero, one], -1)], -2)
        T = A if T is None else T @ A
    return T


class TcpKinematics(torch.nn.Module):
    """Normalised joints [..., 6] in [0, 1] -> world TCP positions [..., 3] (metres), differentiably.

    `base_pose` is world_T_base_link (the robot's placement in the scene), `tcp_offset` the gripper length along
    the flange z (the TCP `robot.ur_ik.tcp_position` uses)."""

    def __init__(self, space: JointSpace, base_pose: np.ndarray, tcp_offset: float, dh: DHParams = UR10_DH):
        super().__init__()
        self.dh = dh
        self.register_buffer("lower", torch.tensor(space.lower, dtype=torch.float32))
        self.register_buffer("span", torch.tensor(np.subtract(space.upper, space.lower), dtype=torch.float32))
        world_T_dh = np.asarray(base_pose, float) @ BASE_LINK_T_DH_BASE
        self.register_buffer("world_T_dh", torch.tensor(world_T_dh, dtype=torch.float32))
        self.tcp_offset = float(tcp_offset)

    def radians(self, u: torch.Tensor) -> torch.Tensor:
        return self.lower + u * self.span

    def forward(self, u: torch.Tensor) -> torch.Tensor:
        T = self.world_T_dh @ dh_flange(self.radians(u.float()), self.dh)
        return T[..., :3, 3] + self.tcp_offset * T[..., :3, 2]
