"""The robot in the task scene: one PyBullet DIRECT client, a loaded URDF, collision checks, and rendering.

A RobotScene owns its client (one per process, as TinyRenderer needs) and closes it in `close()` or at the
end of a `with` block.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
from h2r.robot.assets import GRIPPER_JOINTS, GRIPPER_TRAVEL, RobotAssetError, prepare_urdf, robot_spec, source_urdf
from h2r.robot.joint_space import JointSpace
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig
from h2r.sim.scene import Light, TableScene, render_image


class RobotScene:
    def __init__(self, cfg: RenderConfig):
        self.cfg = cfg
        self.spec = robot_spec(cfg.robot.name)
        urdf = prepare_urdf(self.spec, cfg.robot.mesh_detail, cfg.robot.urdf)
        self.client = p.connect(p.DIRECT)
        try:
            self._load(urdf)
        except Exception:
            p.disconnect(self.client)
            raise

    def _load(self, urdf) -> None:
        c = self.client
        self.scene = TableScene(c, self.cfg.scene, pedestal_height=self.cfg.robot.base_position[2])
        self._urdf = urdf
        self.load_robot()
        n_joints = p.getNumJoints(self.robot, physicsClientId=c)
        info = [p.getJointInfo(self.robot, j, physicsClientId=c) for j in range(n_joints)]
        by_joint = {i[1].decode(): i[0] for i in info}
        self.links = {i[12].decode(): i[0] for i in info}
        self.joint_ids = [by_joint[n] for n in self.spec.joint_names]
        urdf_limits = [(info[j][8], info[j][9]) for j in self.joint_ids]
        # The robot's own limits, from its URDF: positions (hardware, wider than the task ranges) and speeds.
        self.hardware_space = JointSpace.from_limits(self.spec.joint_names, urdf_limits)
        self.max_velocity = np.array([info[j][11] for j in self.joint_ids], float)
        self.joint_space = JointSpace.from_limits(self.spec.joint_names, self.cfg.robot.joint_limits)
        for n, (lo, hi), ulo, uhi in zip(self.spec.joint_names, zip(self.joint_space.lower, self.joint_space.upper,
                                         strict=True), *zip(*urdf_limits, strict=True), strict=True):
            if lo < ulo - 1e-6 or hi > uhi + 1e-6:
                raise ValueError(
                    f"robot.joint_limits: joint '{n}' range [{lo:.3f}, {hi:.3f}] lies outside the URDF's "
                    f"limits [{ulo:.3f}, {uhi:.3f}] ({source_urdf(self.spec, self.cfg.robot.urdf)})"
                )
        self.flange = self.links[self.spec.flange_link]
        self.tcp = self.links["tcp"]
        self.finger_ids = [by_joint[n] for n in GRIPPER_JOINTS]
        self._self_pairs = self._collision_pairs()

    def load_robot(self) -> None:
        """Load the robot's body at its base pose (joints at zero, the gripper open): at the start, and again after
        `unload_robot`. Its link and joint indices are the URDF's, so only its unique id can change."""
        orn = p.getQuaternionFromEuler([0, 0, self.cfg.robot.base_yaw])
        try:
            self.robot = p.loadURDF(str(self._urdf), basePosition=self.cfg.robot.base_position,
                                    baseOrientation=orn, useFixedBase=True, physicsClientId=self.client)
        except p.error as exc:
            raise RobotAssetError(f"PyBullet could not load {self._urdf}: {exc}") from exc

    def unload_robot(self) -> None:
        """Take the robot's body out of the client, for frames without it: TinyRenderer processes every loaded
        body's triangles wherever it stands, so a robot moved out of view still costs its mesh in every frame (about
        a third of a 128 px frame of the person). `load_robot` brings it back; until then `robot` is None."""
        if self.robot is not None:
            p.removeBody(self.robot, physicsClientId=self.client)
            self.robot = None

    # -- state -----------------------------------------------------------------------------------------------
    def set_joints(self, q: np.ndarray) -> None:
        for j, v in zip(self.joint_ids, q, strict=True):
            p.resetJointState(self.robot, j, float(v), physicsClientId=self.client)

    def set_gripper(self, closed: float) -> None:
        """Both fingers at `closed` (0 open, the pose every robot frame is rendered in, .. 1 closed)."""
        for j in self.finger_ids:
            p.resetJointState(self.robot, j, float(np.clip(closed, 0.0, 1.0)) * GRIPPER_TRAVEL,
                              physicsClientId=self.client)

    def link_pose(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        s = p.getLinkState(self.robot, link, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(s[4]), np.array(s[5])

    def base_pose_matrix(self) -> np.ndarray:
        pos, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        T = np.eye(4)
        T[:3, :3] = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        T[:3, 3] = pos
        return T

    # -- collisions ------------------------------------------------------------------------------------------
    def _links_with_collision(self) -> list[int]:
        c = self.client
        return [j for j in range(-1, p.getNumJoints(self.robot, physicsClientId=c))
                if p.getCollisionShapeData(self.robot, j, physicsClientId=c)]

    def _rigid_group(self) -> dict[int, int]:
        """Link -> the first link of the rigid body it belongs to (links joined by fixed joints move as one). The
        fingers count as part of the hand: they slide a few centimetres, and the self-collision check is about the
        arm folding onto itself."""
        c = self.client
        group = {-1: -1}
        for j in range(p.getNumJoints(self.robot, physicsClientId=c)):
            info = p.getJointInfo(self.robot, j, physicsClientId=c)
            rigid = info[2] == p.JOINT_FIXED or j in self.finger_ids
            group[j] = group[info[16]] if rigid else j
        return group

    def _collision_pairs(self) -> list[tuple[int, int]]:
        """Link pairs that can collide: on different rigid bodies, not neighbours across one joint, and not
        touching in the zero pose (their convex hulls overlap there by construction)."""
        links = self._links_with_collision()
        group = self._rigid_group()
        parent_group = {g: group[p.getJointInfo(self.robot, g, physicsClientId=self.client)[16]]
                        for g in set(group.values()) if g >= 0}
        self.set_joints(np.zeros(len(self.joint_ids)))
        pairs = []
        for a_i, a in enumerate(links):
            for b in links[a_i + 1:]:
                ga, gb = group[a], group[b]
                if ga == gb or parent_group.get(ga) == gb or parent_group.get(gb) == ga:
                    continue
                if p.getClosestPoints(self.robot, self.robot, 0.0, a, b, physicsClientId=self.client):
                    continue
                pairs.append((a, b))
        return pairs

    def in_collision(self, q: np.ndarray) -> bool:
        """Self-collision, or closer than motion.clearance to the table, floor or pedestal."""
        return bool(self.collisions(q, self.cfg.motion.clearance, first_only=True))

    def collisions(self, q: np.ndarray, margin: float, first_only: bool = False) -> list[str]:
        """What the robot at `q` touches or comes closer than `margin` (metres) to: any of "table" (top and legs),
        "floor", "pedestal", "self". `first_only` stops at the first hit."""
        self.set_joints(q)
        c, r, sc = self.client, self.robot, self.scene
        names = {sc.floor: "floor", sc.table: "table", sc.pedestal: "pedestal", **{leg: "table" for leg in sc.legs}}
        found: list[str] = []
        for body in sc.obstacles:
            if names[body] in found:
                continue
            hits = p.getClosestPoints(r, body, margin, physicsClientId=c)
            if body == sc.pedestal:
                # The base stands on the pedestal: only the links from the upper arm on can hit it.
                hits = [h for h in hits if h[3] >= self.joint_ids[1]]
            if hits:
                found.append(names[body])
                if first_only:
                    return found
        for a, b in self._self_pairs:
            if p.getClosestPoints(r, r, 0.0, a, b, physicsClientId=c):
                found.append("self")
                break
        return found

    # -- rendering -------------------------------------------------------------------------------------------
    def render(self, camera: Camera, light: Light, view=None, proj=None, depth: bool = False
               ) -> tuple[np.ndarray, ...]:
        """RGB [H, W, 3] uint8 and the robot mask [H, W] bool; with `depth`, also the depth [H, W] float32 in metres
        along the optical axis (sim.scene.render_image)."""
        rgb, seg, *z = render_image(self.client, camera, light, view, proj, depth=depth)
        # With the default flags seg holds the body unique id (no link bits), so equality is the robot mask.
        return (rgb, seg == self.robot, *z)

    def close(self) -> None:
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    def __enter__(self) -> RobotScene:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def rotate_direction(direction, rng: np.random.Generator, std_deg: float) -> tuple[float, float, float]:
    """A light direction turned by a random small rotation (std in degrees)."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    axis = rng.normal(size=3)
    axis -= axis.dot(d) * d
    axis /= np.linalg.norm(axis) + 1e-12
    angle = math.radians(rng.normal(0.0, std_deg))
    rotated = d * math.cos(angle) + np.cross(axis, d) * math.sin(angle)
    return tuple(float(v) for v in rotated * np.linalg.norm(direction))
