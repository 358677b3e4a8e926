"""The robot's kinematic skeleton at given joints, drawn in the robot camera's view: what a G conditioned on the
joints reads beside the frame (`model.generator_condition: sketch`).

J_D draws the arm from six numbers by regression and blurs its thin links (its silhouette IoU at the true joints is
0.61 on the test demos, against 0.73 for the renders themselves: docs/results.md); the UR10's forward kinematics and
the camera put every link exactly. The sketch is the chain of DH frame origins from the base to the TCP, one
colour per link, drawn over black at the robot frames' size and cut and resized as the frames are
(`datasets.transforms.Preprocess`). It is a picture of where the links are, not of the robot: G learns the robot's
looks from the robot frames, whose own joints give their sketch.

The geometry (camera, robot base, TCP offset, joint normalisation, cut) is one vector kept as a buffer, so that a
checkpoint draws the same sketch in conversion with nothing else to load.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
from h2r.datasets.transforms import Preprocess
from h2r.robot.kinematics import BASE_LINK_T_DH_BASE, dh_chain
from h2r.sim.camera import Camera
from torch import nn

# One colour per link (base to shoulder, upper arm, forearm, three wrist links, tool), BGR-free RGB in 0..255.
LINK_COLOURS = ((255, 255, 255), (255, 64, 64), (64, 255, 64), (64, 64, 255), (255, 255, 64), (255, 64, 255),
                (64, 255, 255), (255, 160, 0))
# The geometry vector: camera eye, target, up (9), fov, near, far, width, height (5), base pose (16), TCP offset,
# joint lower (6) and upper (6), load size, crop size, box or -1 (3), line width in pixels.
GEOMETRY_SIZE = 9 + 5 + 16 + 1 + 6 + 6 + 2 + 3 + 1


class ArmSketch(nn.Module):
    def __init__(self):
        super().__init__()
        self.register_buffer("geometry", torch.zeros(GEOMETRY_SIZE, dtype=torch.float64))

    def set_geometry(self, camera: Camera, base_pose: np.ndarray, tcp_offset: float, lower, upper,
                     preprocess: Preprocess, line_px: float = 2.0) -> None:
        """The robot camera (at the robot frames' size), world_T_base_link, the TCP offset (m), the [0, 1] joint
        normalisation and the frames' preprocessing."""
        box = preprocess.box if preprocess.box is not None else (-1.0, -1.0, -1.0)
        g = np.concatenate([camera.eye, camera.target, camera.up,
                            [camera.fov_deg, camera.near, camera.far, camera.width, camera.height],
                            np.asarray(base_pose, float).reshape(16), [tcp_offset], lower, upper,
                            [preprocess.load_size, preprocess.crop_size], box, [line_px]])
        self.geometry.copy_(torch.as_tensor(g, dtype=torch.float64))

    def _parts(self):
        g = self.geometry.cpu().numpy()
        cam = Camera(tuple(g[0:3]), tuple(g[3:6]), tuple(g[6:9]), float(g[9]), float(g[10]), float(g[11]),
                     int(g[12]), int(g[13]))
        base, offset = g[14:30].reshape(4, 4), float(g[30])
        lower, upper = g[31:37], g[37:43]
        box = None if g[45] < 0 else tuple(float(v) for v in g[45:48])
        return cam, base, offset, lower, upper, Preprocess(int(g[43]), int(g[44]), box), float(g[48])

    def points(self, joints_norm: np.ndarray) -> np.ndarray:
        """World points [N, 8, 3] of the chain: the DH frame origins from the base to the flange, then the TCP."""
        _, base, offset, lower, upper, _, _ = self._parts()
        q = lower + np.asarray(joints_norm, float) * (upper - lower)
        frames = (base @ BASE_LINK_T_DH_BASE) @ dh_chain(q)  # [N, 7, 4, 4]
        tcp = frames[:, -1, :3, 3] + offset * frames[:, -1, :3, 2]
        return np.concatenate([frames[:, :, :3, 3], tcp[:, None]], 1)

    @torch.compiler.disable  # drawn on the CPU with OpenCV: outside any compiled graph
    @torch.no_grad()
    def forward(self, joints_norm: torch.Tensor) -> torch.Tensor:
        """Normalised joints [N, dof] -> the sketch [N, 3, S, S] in [-1, 1] (black where no link is), on their
        device; no gradient flows back to the joints."""
        if not self.geometry.abs().sum():
            raise ValueError("the arm sketch has no geometry (set_geometry before training)")
        cam, _, _, _, _, pre, line_px = self._parts()
        pts = self.points(joints_norm.detach().float().cpu().numpy())
        uv = cam.project(pts.reshape(-1, 3)).reshape(len(pts), -1, 2)
        shift = 4  # sub-pixel line ends
        out = []
        for chain in uv:
            canvas = np.zeros((cam.height, cam.width, 3), np.uint8)
            ends = np.round(chain * (1 << shift)).astype(np.int64)
            for k in range(len(ends) - 1):
                cv2.line(canvas, tuple(int(v) for v in ends[k]), tuple(int(v) for v in ends[k + 1]),
                         LINK_COLOURS[k], max(1, round(line_px)), cv2.LINE_AA, shift)
            out.append(pre(canvas))
        return torch.stack(out).to(joints_norm.device)
