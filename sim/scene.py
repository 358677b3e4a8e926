"""The task scene in one PyBullet DIRECT client: floor, backdrop, table, pedestal and a block.

The robot scenes and the human demonstrations share it, so both image domains see the same table, block
locations and camera. Bodies are plain boxes made with createMultiBody (coloured per episode when
randomising); the backdrop gives TinyRenderer a background it would otherwise leave white.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p
from h2r.sim.camera import Camera
from h2r.sim.config import LightConfig, SceneConfig


@dataclass(frozen=True)
class Light:
    """Every lighting argument of getCameraImage: PyBullet keeps unspecified ones from the previous call."""

    direction: tuple[float, float, float]
    color: tuple[float, float, float]
    distance: float
    ambient: float
    diffuse: float
    specular: float
    shadow: bool

    @classmethod
    def from_config(cls, cfg: LightConfig) -> Light:
        return cls(tuple(cfg.direction), tuple(cfg.color), cfg.distance, cfg.ambient, cfg.diffuse,
                   cfg.specular, cfg.shadow)


def _box(client: int, half_extents, position, rgb, collide: bool = True) -> int:
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half_extents, rgbaColor=[*rgb, 1.0], physicsClientId=client)
    col = (p.createCollisionShape(p.GEOM_BOX, halfExtents=half_extents, physicsClientId=client)
           if collide else -1)
    return p.createMultiBody(0, col, vis, basePosition=position, physicsClientId=client)


class TableScene:
    """Static bodies of the scene. Holds body ids only; the client belongs to the caller."""

    def __init__(self, client: int, cfg: SceneConfig, pedestal_height: float | None = None):
        self.client, self.cfg = client, cfg
        cx, cy = cfg.table_center
        sx, sy = cfg.table_size
        h = cfg.table_height
        self.floor = _box(client, [4, 4, 0.01], [0, 0, -0.01], cfg.floor_color)
        self.backdrop = _box(client, [0.01, 4, 2.5], [-1.6, 0, 2.5], cfg.background_color, collide=False)
        self.side_wall = _box(client, [4, 0.01, 2.5], [0, 2.6, 2.5], cfg.background_color, collide=False)
        self.table = _box(client, [sx / 2, sy / 2, 0.02], [cx, cy, h - 0.02], cfg.table_color)
        leg = 0.03
        self.legs = [
            _box(client, [leg, leg, (h - 0.04) / 2], [cx + dx * (sx / 2 - leg), cy + dy * (sy / 2 - leg),
                 (h - 0.04) / 2], cfg.table_color)
            for dx in (-1, 1) for dy in (-1, 1)
        ]
        self.pedestal = None
        if pedestal_height is not None and pedestal_height > 0.01:
            self.pedestal = _box(client, [0.12, 0.12, pedestal_height / 2], [0, 0, pedestal_height / 2],
                                 cfg.pedestal_color)
        b = cfg.block_size / 2
        self.block = _box(client, [b, b, b], [*cfg.block_locations[0], h + b], cfg.block_color)

    @property
    def obstacles(self) -> list[int]:
        """Bodies a robot must keep clear of (the block is not one: random motion may pass over it)."""
        return [self.floor, self.table, *self.legs] + ([self.pedestal] if self.pedestal is not None else [])

    def place_block(self, env_setting: int) -> tuple[float, float, float]:
        x, y = self.cfg.block_locations[env_setting]
        pos = (x, y, self.cfg.block_rest_height)
        p.resetBasePositionAndOrientation(self.block, pos, [0, 0, 0, 1], physicsClientId=self.client)
        return pos

    def set_colors(self, table: tuple, background: tuple, floor: tuple) -> None:
        for body in (self.table, *self.legs):
            p.changeVisualShape(body, -1, rgbaColor=[*table, 1], physicsClientId=self.client)
        for body in (self.backdrop, self.side_wall):
            p.changeVisualShape(body, -1, rgbaColor=[*background, 1], physicsClientId=self.client)
        p.changeVisualShape(self.floor, -1, rgbaColor=[*floor, 1], physicsClientId=self.client)


def linear_depth(buffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """PyBullet's z-buffer (OpenGL's [0, 1] non-linear depth) -> metres along the camera's optical axis (what a
    depth camera such as a RealSense reports as z), `far` where nothing was drawn."""
    d = np.asarray(buffer, np.float64)
    return far * near / (far - (far - near) * d)


def render_image(client: int, camera: Camera, light: Light,
                 view: list[float] | None = None, proj: list[float] | None = None, depth: bool = False
                 ) -> tuple[np.ndarray, ...]:
    """RGB [H, W, 3] uint8 and the segmentation [H, W] int32 (body unique id per pixel, -1 for none); with `depth`,
    also the depth [H, W] float32 in metres along the optical axis (`linear_depth`)."""
    _, _, rgba, zbuf, seg = p.getCameraImage(
        camera.width, camera.height,
        viewMatrix=view if view is not None else camera.view_matrix(),
        projectionMatrix=proj if proj is not None else camera.projection_matrix(),
        lightDirection=light.direction, lightColor=light.color, lightDistance=light.distance,
        shadow=int(light.shadow), lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse,
        lightSpecularCoeff=light.specular, renderer=p.ER_TINY_RENDERER,
        physicsClientId=client,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(camera.height, camera.width, 4)[:, :, :3]
    seg = np.asarray(seg, dtype=np.int32).reshape(camera.height, camera.width)
    if not depth:
        return rgb, seg
    z = linear_depth(np.asarray(zbuf).reshape(camera.height, camera.width), camera.near, camera.far)
    return rgb, seg, z.astype(np.float32)
