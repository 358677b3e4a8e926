"""The built-in paired poses of the CycleAutoencoder protocol, made the paper's way with the project's simulator.

The UR10 follows a predefined path (a slow Lissajous curve through the workspace above the table, continuous IK,
tool pointing down), and the synthetic person imitates by reaching with the right hand to where the gripper is,
while the left arm idles. Data generation lives with the renderers; pose_mapping/ only learns from the pairs.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
from h2r.pose_mapping.pairs import PairedPoses, human_features, robot_features
from h2r.robot.ur_ik import follow_path
from h2r.sim.config import RenderConfig
from h2r.sim.human import HumanBody, random_appearance
from h2r.sim.robot_scene import RobotScene
from h2r.sim.skeleton import KEYPOINTS


def predefined_path(n: int) -> np.ndarray:
    """World TCP positions [n, 3]: a Lissajous curve through the space above the table (x 0.45-0.95 m,
    y -0.45-0.45 m, z 0.80-1.15 m), slow enough that consecutive pairs are close."""
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    x = 0.70 + 0.25 * np.sin(3 * t + 0.4)
    y = 0.00 + 0.45 * np.sin(2 * t)
    z = 0.975 + 0.175 * np.sin(5 * t + 1.0)
    return np.stack([x, y, z], axis=1)


def make_paired_dataset(n: int = 788, noise: float = 0.0, seed: int = 0) -> PairedPoses:
    """The built-in set: the UR10 follows `predefined_path(n)`, the person imitates (sim/human.py IK).

    `noise` is the typical size (metres) of Kinect-like keypoint noise: each keypoint moves by a Gaussian of
    per-axis std noise / sqrt(3), so its mean displacement is about `noise`."""

    if n < 2:
        raise ValueError(f"expected at least 2 pairs, found {n}")
    cfg = RenderConfig()
    rng = np.random.default_rng(seed)
    path = predefined_path(n)
    with RobotScene(cfg) as robot:
        ik = follow_path(path, robot.base_pose_matrix(), robot.joint_space, robot.spec.gripper_length,
                         robot.in_collision)
        body = HumanBody(robot.client, random_appearance(rng, randomize=False), cfg.human.stand_position,
                         mesh_detail=cfg.human.mesh_detail)
        relaxed = body.relaxed()
        idle = [body.joint_names.index(j) for j in ("left_shoulder_Z", "left_shoulder_X", "left_elbow_Z")]
        phase = rng.uniform(0, 2 * np.pi, len(idle))
        kp = np.zeros((n, len(KEYPOINTS), 3))
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        for i in range(n):
            q = body.q.copy()
            q[idle] = relaxed[idle] + 0.25 * np.sin(7 * t[i] + phase)  # the idle arm sways a little
            body.set_pose(np.clip(q, body.lower, body.upper))
            body.reach(path[i], iterations=80 if i == 0 else 30)
            kp[i] = body.keypoints()
        p.removeBody(body.body, physicsClientId=robot.client)
    if not ik.reachable.all():
        raise RuntimeError(f"the predefined path has {int((~ik.reachable).sum())} unreachable points")
    if noise > 0:
        kp = kp + rng.normal(0.0, noise / np.sqrt(3), kp.shape)
    human, reach = human_features(kp)
    return PairedPoses(human, robot_features(ik.joints), reach, f"built-in ({n} pairs, noise {noise} m)")
