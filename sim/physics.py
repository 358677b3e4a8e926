"""Physics replay: the UR10 with its gripper executes a trajectory in the task scene, and the block does what
contacts, friction and gravity make it do.

    with RobotStage(cfg) as stage:
        result = PhysicsReplay(stage).run(q, t, gripper, block_start=(0.55, -0.35, 0.745), goal=(0.8, 0.2))

The stage's own PyBullet client steps the simulation at `PhysicsSettings.hz`. The arm's joints are
position-controlled (PyBullet's PD motors, at the UR10's rated torques) towards the trajectory interpolated at
the simulator's time, the trajectory's own timing; the fingers are position-controlled towards the gripper
state (0 open .. 1 closed) with a bounded grip force. The block is a free body with mass and friction, placed at
its start before the first step and never moved by hand afterwards: it is picked only if the fingers squeeze it
hard enough for friction to carry it. After the last frame the robot holds still for `settle_s` and the block
settles. Success is the task done: the block at rest on the table within `success_radius` of the goal, and no
collision flag on the trajectory (checked kinematically beforehand by the stage, as conversion does).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pybullet as p
from h2r.robot.assets import GRIPPER_TRAVEL
from h2r.sim.stage import RobotStage

# The UR10's rated joint torques (N m), base to wrist 3 (Universal Robots' UR10 technical specification).
UR10_TORQUES = (330.0, 330.0, 150.0, 54.0, 54.0, 54.0)


@dataclass
class PhysicsSettings:
    hz: float = 240.0  # PyBullet's default step; contacts of a 5 cm block are stable at it
    block_mass: float = 0.1  # kg: a wooden 5 cm cube weighs about 0.08 kg
    block_friction: float = 0.8  # wood on rubber pads; Bullet multiplies the two bodies' coefficients
    finger_friction: float = 1.2
    grip_force: float = 40.0  # N per finger: a light industrial parallel gripper (Robotiq 2F-85: 20-235 N)
    finger_speed: float = 0.15  # m/s: closing from open to the block takes about 0.1 s
    settle_s: float = 1.0  # the robot holds its last pose this long before the block is measured
    success_radius: float = 0.03  # metres from the goal (the 3 cm)
    rest_height_tolerance: float = 0.01  # the block's centre within 1 cm of resting on the table top
    rest_speed: float = 0.02  # m/s: at rest


@dataclass
class ReplayResult:
    success: bool
    block_start: list[float]
    block_final: list[float]
    goal: list[float] | None
    placed_error_cm: float | None  # the block's final centre to the goal, horizontally, in cm
    resting: bool  # on the table top, upright enough, and still
    lifted_cm: float  # the highest the block rose above its start
    collision_frames: int  # trajectory frames with a collision flag
    why: str  # "" on success, else what went wrong first

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def interpolate(t: np.ndarray, q: np.ndarray, now: float) -> np.ndarray:
    """q at time `now` by linear interpolation between frames (held at the ends)."""
    i = int(np.searchsorted(t, now, side="right"))
    if i <= 0:
        return q[0]
    if i >= len(t):
        return q[-1]
    w = (now - t[i - 1]) / max(t[i] - t[i - 1], 1e-9)
    return q[i - 1] + w * (q[i] - q[i - 1])


def physics_of(stage: RobotStage, settings: PhysicsSettings | None = None) -> PhysicsReplay:
    """The stage's physics replay, made on first use (one free block per client, however many replays)."""
    if stage.physics is None or (settings is not None and stage.physics.s != settings):
        stage.physics = PhysicsReplay(stage, settings)
    return stage.physics


class PhysicsReplay:
    """Executes trajectories in the stage's client (which it takes over: gravity on, a free block). Get it with
    `physics_of(stage)`, so that a stage holds one."""

    def __init__(self, stage: RobotStage, settings: PhysicsSettings | None = None):
        self.stage, self.s = stage, settings or PhysicsSettings()
        scene = stage.scene
        self.client, self.robot = scene.client, scene.robot
        cfg = stage.cfg.scene
        self.rest_z = cfg.block_rest_height
        half = cfg.block_size / 2
        c = self.client
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[half] * 3, physicsClientId=c)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[half] * 3, rgbaColor=[*cfg.block_color, 1.0],
                                  physicsClientId=c)
        self.block = p.createMultiBody(self.s.block_mass, col, vis, basePosition=(0, 0, -40), physicsClientId=c)
        p.changeDynamics(self.block, -1, lateralFriction=self.s.block_friction, spinningFriction=0.001,
                         rollingFriction=0.0001, physicsClientId=c)
        for f in scene.finger_ids:
            p.changeDynamics(self.robot, f, lateralFriction=self.s.finger_friction, physicsClientId=c)
        p.changeDynamics(scene.scene.table, -1, lateralFriction=0.5, physicsClientId=c)

    def _reset(self, q0: np.ndarray, block_start) -> None:
        c, scene = self.client, self.stage.scene
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setTimeStep(1.0 / self.s.hz, physicsClientId=c)
        scene.set_joints(q0)
        scene.set_gripper(0.0)
        for j in (*scene.joint_ids, *scene.finger_ids):
            p.resetJointState(self.robot, j, p.getJointState(self.robot, j, physicsClientId=c)[0], 0.0,
                              physicsClientId=c)
        p.resetBasePositionAndOrientation(self.block, block_start, (0, 0, 0, 1), physicsClientId=c)
        p.resetBaseVelocity(self.block, (0, 0, 0), (0, 0, 0), physicsClientId=c)

    def _command(self, q: np.ndarray, gripper: float) -> None:
        c, scene = self.client, self.stage.scene
        torques = UR10_TORQUES if len(q) == len(UR10_TORQUES) else [200.0] * len(q)
        p.setJointMotorControlArray(self.robot, scene.joint_ids, p.POSITION_CONTROL, targetPositions=list(q),
                                    forces=list(torques), positionGains=[0.3] * len(q), physicsClientId=c)
        target = float(np.clip(gripper, 0.0, 1.0)) * GRIPPER_TRAVEL
        for f in scene.finger_ids:
            p.setJointMotorControl2(self.robot, f, p.POSITION_CONTROL, targetPosition=target,
                                    force=self.s.grip_force, maxVelocity=self.s.finger_speed, physicsClientId=c)

    def _put_away(self) -> None:
        """The stage as the kinematic re-render expects it: no block in view, the fingers open."""
        p.resetBasePositionAndOrientation(self.block, (0, 0, -40), (0, 0, 0, 1), physicsClientId=self.client)
        p.resetBaseVelocity(self.block, (0, 0, 0), (0, 0, 0), physicsClientId=self.client)
        self.stage.scene.set_gripper(0.0)

    def block_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = p.getBasePositionAndOrientation(self.block, physicsClientId=self.client)
        return np.array(pos), np.array(orn)

    def run(self, q: np.ndarray, t: np.ndarray, gripper: np.ndarray, block_start, goal=None,
            on_frame: Callable[[int], None] | None = None, clearance: float = 0.0) -> ReplayResult:
        """Execute joints `q` [N, dof] (radians) at times `t` [N] (s) with the gripper state `gripper` [N] (0..1),
        the block's centre starting at `block_start` (x, y, z; z None or absent: resting on the table). `goal`
        (x, y[, z]): where the block should end. `on_frame(i)` is called when the simulation reaches frame i's
        time (the replay video renders there)."""
        q, t, gripper = np.asarray(q, float), np.asarray(t, float), np.asarray(gripper, float)
        if not (len(q) == len(t) == len(gripper)) or len(q) == 0:
            raise ValueError(f"physics replay: expected as many joint vectors, times and gripper states, found "
                             f"{len(q)}, {len(t)} and {len(gripper)}")
        rest_z = self.rest_z
        start = [float(block_start[0]), float(block_start[1]),
                 float(block_start[2]) if len(block_start) > 2 and block_start[2] is not None else rest_z]
        flags = self.stage.collision_flags(q, clearance)  # kinematic, before the physics (it moves the joints)
        collided = np.zeros(len(q), bool)
        for f in flags.values():
            collided |= f
        self._reset(q[0], start)
        dt = 1.0 / self.s.hz
        steps = int(math.ceil((t[-1] - t[0] + self.s.settle_s) / dt))
        spacing = float(np.median(np.diff(t))) if len(t) > 1 else 1.0 / 15
        shots = np.r_[t, t[-1] + spacing * np.arange(1, int(self.s.settle_s / spacing) + 1)]
        frame, lifted = 0, 0.0
        for k in range(steps + 1):
            now = t[0] + k * dt
            while frame < len(shots) and shots[frame] <= now + 1e-9:
                if on_frame is not None:
                    on_frame(frame)
                frame += 1
            g_now = gripper[max(0, min(len(gripper) - 1, int(np.searchsorted(t, now, side="right")) - 1))]
            self._command(interpolate(t, q, now), g_now)
            p.stepSimulation(physicsClientId=self.client)
            lifted = max(lifted, float(self.block_pose()[0][2] - start[2]))
        pos, orn = self.block_pose()
        lin, _ = p.getBaseVelocity(self.block, physicsClientId=self.client)
        self._put_away()
        # A cube rests flat on any face: one of its axes within 10 degrees of vertical.
        flat = max(abs(np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)[2])) > math.cos(math.radians(10))
        resting = bool(abs(pos[2] - rest_z) <= self.s.rest_height_tolerance and flat
                       and np.linalg.norm(lin) <= self.s.rest_speed)
        err = None
        if goal is not None:
            err = float(np.linalg.norm(pos[:2] - np.asarray(goal[:2], float)) * 100)
        why = ""
        if collided.any():
            why = f"{int(collided.sum())} frames flagged for collision"
        elif lifted < 0.02:
            why = "the block was never lifted"
        elif not resting:
            why = "the block did not come to rest on the table"
        elif err is not None and err > self.s.success_radius * 100:
            why = f"the block ended {err:.1f} cm from the goal"
        success = why == "" and goal is not None
        if goal is None and not why:
            why = "no goal known: success cannot be judged"
        return ReplayResult(success, [round(v, 5) for v in start], [round(float(v), 5) for v in pos],
                            None if goal is None else [round(float(v), 5) for v in goal],
                            None if err is None else round(err, 3), resting, round(lifted * 100, 2),
                            int(collided.sum()), why)
