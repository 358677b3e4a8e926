"""A pinhole camera for PyBullet: view/projection matrices plus the intrinsics and extrinsics they imply."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from h2r.sim.config import CameraConfig


@dataclass(frozen=True)
class Camera:
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_deg: float
    near: float
    far: float
    width: int
    height: int

    @classmethod
    def from_config(cls, cfg: CameraConfig, size: int, rng: np.random.Generator | None = None,
                    position_std: float = 0.0, target_std: float = 0.0) -> Camera:
        eye, target = np.array(cfg.eye, float), np.array(cfg.target, float)
        if rng is not None:
            eye = eye + rng.normal(0.0, position_std, 3) if position_std > 0 else eye
            target = target + rng.normal(0.0, target_std, 3) if target_std > 0 else target
        return cls(tuple(eye), tuple(target), tuple(cfg.up), cfg.fov_deg, cfg.near, cfg.far, size, size)

    def view_matrix(self) -> list[float]:
        import pybullet as p  # the camera's matrices only: its intrinsics are used without a simulator

        return p.computeViewMatrix(self.eye, self.target, self.up)

    def projection_matrix(self) -> list[float]:
        import pybullet as p  # the camera's matrices only: its intrinsics are used without a simulator

        return p.computeProjectionMatrixFOV(self.fov_deg, self.width / self.height, self.near, self.far)

    def intrinsics(self) -> np.ndarray:
        """K for pixel coordinates with the origin at the top-left pixel's corner, v pointing down."""
        fy = 0.5 * self.height / math.tan(math.radians(self.fov_deg) / 2)
        fx = fy  # square pixels; PyBullet's FOV is vertical
        return np.array([[fx, 0, self.width / 2], [0, fy, self.height / 2], [0, 0, 1.0]])

    def extrinsics(self) -> np.ndarray:
        """camera_T_world in the OpenCV convention (x right, y down, z forward)."""
        eye, target, up = (np.array(v, float) for v in (self.eye, self.target, self.up))
        z = target - eye
        z /= np.linalg.norm(z)
        x = np.cross(z, up)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, -R @ eye
        return T

    def _in_camera(self, points_world: np.ndarray) -> np.ndarray:
        """World points [N, 3] in the camera's frame [3, N] (OpenCV: z forward)."""
        pts = np.asarray(points_world, float).reshape(-1, 3)
        return (self.extrinsics() @ np.c_[pts, np.ones(len(pts))].T)[:3]

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) [N, 2] of world points [N, 3]."""
        cam = self._in_camera(points_world)
        uv = (self.intrinsics() @ cam)[:2] / cam[2]
        return uv.T

    def depth(self, points_world: np.ndarray) -> np.ndarray:
        """Depth [N] of world points [N, 3]: metres along the optical axis, as a depth camera (and our renderers'
        depth frames, datasets/depth.py) measure it."""
        return self._in_camera(points_world)[2]

    def sees(self, point_world) -> bool:
        """Whether a world point projects inside the image and lies in front of the camera."""
        pts = np.asarray(point_world, float).reshape(1, 3)
        depth = (self.extrinsics() @ np.r_[pts[0], 1.0])[2]
        u, v = self.project(pts)[0]
        return bool(depth > self.near and 0 <= u < self.width and 0 <= v < self.height)


def _workspace_points(cfg, reach: float, height: float) -> np.ndarray:
    """World points [10, 3] that bound the task's workspace: the table top's corners and those `height` above it,
    and the robot's base and the point `reach` above it (the person stands there)."""
    s, base = cfg.scene, np.asarray(cfg.robot.base_position, float)
    (cx, cy), (dx, dy) = s.table_center, (s.table_size[0] / 2, s.table_size[1] / 2)
    pts = [[cx + a * dx, cy + b * dy, s.table_height + z] for a in (-1, 1) for b in (-1, 1) for z in (0.0, height)]
    return np.asarray(pts + [base.tolist(), (base + [0.0, 0.0, reach]).tolist()])


def workspace_depth(cfg, reach: float = 1.3, height: float = 0.45, margin: float = 0.25) -> tuple[float, float]:
    """(near, far) metres along the scene camera's axis (`cfg`: a RenderConfig) that the workspace spans (the
    points `workspace_crop` frames), widened by `margin` each way: the range a reader's depth channel is normalised
    in (datasets.transforms.Silhouette). The person's body, which stands at the robot base's place and leans in, lies
    inside it."""
    z = Camera.from_config(cfg.camera, 1000).depth(_workspace_points(cfg, reach, height))
    return max(float(z.min()) - margin, 0.01), float(z.max()) + margin


def workspace_crop(cfg, reach: float = 1.3, height: float = 0.45, margin: float = 0.04) -> tuple[float, float, float]:
    """The fixed square cut around the task workspace, (top, left, side) in fractions of the frame, from the
    scene's camera (`cfg`: a RenderConfig) and table: the bounding box of the table top and of the space `height`
    above it, and of the robot's base up to `reach` above it (where the arm can be), padded by `margin` of the
    frame, made square about its centre and moved (not shrunk) to lie within the frame. The same box serves both
    domains: the person stands where the robot's base is."""
    uv = Camera.from_config(cfg.camera, 1000).project(_workspace_points(cfg, reach, height)) / 1000.0
    lo, hi = uv.min(0) - margin, uv.max(0) + margin
    side = float(min(1.0, max(hi - lo)))
    centre = (lo + hi) / 2
    left, top = (float(np.clip(c - side / 2, 0.0, 1.0 - side)) for c in centre)
    return top, left, side
