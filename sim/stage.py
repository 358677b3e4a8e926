"""The robot executing a trajectory in the task scene: collision checks and the PyBullet re-render.

The scene is the one the robot frames were rendered in (conversion.robot.scene_config picks it), so the re-render
shows the robot where J_D learned to draw it, its fingers at the trajectory's gripper state. The scene's static
block is taken out: the re-render is kinematic, and a block there would not follow the fingers; the physics replay
(sim/physics.py) puts a free block into this stage's client and lets the gripper carry it.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig
from h2r.sim.robot_scene import RobotScene
from h2r.sim.scene import Light

COLLISION_FLAGS = {"table": "table_collision", "floor": "floor_collision", "pedestal": "pedestal_collision",
                   "self": "self_collision"}


class RobotStage:
    """One PyBullet client with the robot in the task scene (a context manager)."""

    def __init__(self, cfg: RenderConfig):
        self.cfg = cfg
        self.scene = RobotScene(cfg)
        sc = self.scene.scene
        p.resetBasePositionAndOrientation(sc.block, (0, 0, -50), (0, 0, 0, 1), physicsClientId=self.scene.client)
        self.camera = Camera.from_config(cfg.camera, cfg.size)
        self.light = Light.from_config(cfg.light)
        self._view, self._proj = self.camera.view_matrix(), self.camera.projection_matrix()
        self.physics = None  # the physics replay that puts its free block into this client (sim/physics.py), once

    @property
    def names(self) -> list[str]:
        return list(self.scene.spec.joint_names)

    @property
    def robot_limits(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.scene.hardware_space
        return np.asarray(s.lower), np.asarray(s.upper)

    @property
    def task_limits(self) -> tuple[np.ndarray, np.ndarray]:
        s = self.scene.joint_space
        return np.asarray(s.lower), np.asarray(s.upper)

    @property
    def max_velocity(self) -> np.ndarray:
        return self.scene.max_velocity

    def collision_flags(self, q: np.ndarray, clearance: float) -> dict[str, np.ndarray]:
        """[N] bool per collision flag (`COLLISION_FLAGS`) for the joint vectors `q` [N, dof]."""
        flags = {f: np.zeros(len(q), bool) for f in COLLISION_FLAGS.values()}
        for i, qi in enumerate(q):
            for hit in self.scene.collisions(qi, clearance):
                flags[COLLISION_FLAGS[hit]][i] = True
        return flags

    def render(self, q: np.ndarray, gripper: np.ndarray | None = None) -> Iterator[np.ndarray]:
        """RGB uint8 [S, S, 3] frames of the robot at each joint vector of `q` [N, dof], the gripper at `gripper`
        [N] (0 open .. 1 closed; None: open, as the robot frames are rendered)."""
        for rgb, _ in self.render_with_masks(q, gripper):
            yield rgb

    def render_with_masks(self, q: np.ndarray, gripper: np.ndarray | None = None
                          ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """(RGB uint8 [S, S, 3], robot mask [S, S] bool) at each joint vector of `q` [N, dof] (and `gripper`)."""
        try:
            for i, qi in enumerate(q):
                self.scene.set_joints(qi)
                if gripper is not None:
                    self.scene.set_gripper(gripper[i])
                yield self.snapshot()
        finally:
            if gripper is not None:
                self.scene.set_gripper(0.0)

    def snapshot(self) -> tuple[np.ndarray, np.ndarray]:
        """(RGB, robot mask) of the scene as it stands (the physics replay renders its own state)."""
        return self.scene.render(self.camera, self.light, self._view, self._proj)

    def render_empty(self) -> np.ndarray:
        """The scene with the robot out of it (and no block)."""
        c, robot = self.scene.client, self.scene.robot
        pos, orn = p.getBasePositionAndOrientation(robot, physicsClientId=c)
        p.resetBasePositionAndOrientation(robot, (pos[0], pos[1], pos[2] - 50), orn, physicsClientId=c)
        try:
            return self.scene.render(self.camera, self.light, self._view, self._proj)[0]
        finally:
            p.resetBasePositionAndOrientation(robot, pos, orn, physicsClientId=c)

    def base_pose(self) -> np.ndarray:
        return self.scene.base_pose_matrix()

    @property
    def tcp_offset(self) -> float:
        return self.scene.spec.gripper_length

    def close(self) -> None:
        self.scene.close()

    def __enter__(self) -> RobotStage:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
