"""The synthetic demonstrator: example-robot-data's 36-joint human model in the task scene.

The model is built Y-up, X forward, Z to the right, with the pelvis as its root; it is turned so that it
stands upright on the floor at the robot's place, facing +x (the table). Its right hand does the task.

Reaching uses damped least squares on the hand's grasp point over the right arm *and the trunk* (lumbar and
thoracic flexion, side bend and twist), with the trunk weighted as stiffer than the arm: near targets move
the arm alone, far ones make the person lean in, as people do. A posture term in the null space of the task
keeps the rest of the body near a relaxed pose. The solve is warm-started from the previous frame, so
consecutive frames of a demonstration move smoothly.
"""

from __future__ import annotations

import colorsys
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
from h2r.robot.assets import (
    RobotAssetError,
    build_cached,
    example_robot_data_share,
    parse_urdf,
    resolve_mesh_path,
    write_obj,
)
from h2r.sim.skeleton import KEYPOINTS

# Model height from the soles to the top of the head at scale 1 (measured on the unscaled URDF), and the
# height of the pelvis origin above the soles.
MODEL_HEIGHT = 1.61
PELVIS_HEIGHT = 1.007

HUMAN_URDF = "robots/human_description/robots/human.urdf"


def prepare_human_urdf(mesh_detail: float = 0.3) -> Path:
    """A PyBullet-ready copy of example-robot-data's human model: absolute mesh paths, STL meshes welded,
    decimated to `mesh_detail` of their triangles and smooth-shaded (OBJ), and no inertia warnings."""
    if not 0.0 < mesh_detail <= 1.0:
        raise RobotAssetError(f"mesh_detail must be in (0, 1], found {mesh_detail}")
    src = example_robot_data_share() / HUMAN_URDF
    if not src.is_file():
        raise RobotAssetError(f"the human model is missing from example-robot-data: expected {src}")
    text = src.read_bytes()
    root = parse_urdf(src, text)

    def build(work: Path, out_dir: Path) -> None:
        import fast_simplification  # asset preparation only, once per cache
        import trimesh  # asset preparation only, once per cache

        done: dict[Path, str] = {}
        for link in root.iter("link"):
            if link.find("inertial") is None:  # the model's virtual links: PyBullet warns and invents inertia
                link.append(ET.fromstring('<inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" '
                                          'iyy="1e-6" iyz="0" izz="1e-6"/></inertial>'))
            for mesh in link.iter("mesh"):
                mesh_file = resolve_mesh_path(mesh.get("filename", ""), src)
                if mesh_file not in done:
                    m = trimesh.load(mesh_file, force="mesh")
                    v, f = np.asarray(m.vertices), np.asarray(m.faces)
                    if mesh_detail < 1.0:
                        v, f = fast_simplification.simplify(v, f, target_reduction=1.0 - mesh_detail)
                    shaded = trimesh.Trimesh(v, f, process=True).smooth_shaded
                    obj = work / (mesh_file.stem + ".obj")
                    write_obj(obj, np.asarray(shaded.vertices), np.asarray(shaded.faces),
                               np.asarray(shaded.vertex_normals))
                    done[mesh_file] = str(out_dir / obj.name)
                mesh.set("filename", done[mesh_file])
        (work / "human.urdf").write_bytes(ET.tostring(root))

    return build_cached("human", text + f"|{mesh_detail}|{src}".encode(), build)

# keypoint -> (link whose frame it is fixed in, offset in that frame at scale 1)
_KEYPOINT_LINKS = {
    "head": ("middle_head", (0.0, 0.14, 0.0)),  # centre of the head, above the neck joint
    "torso": ("middle_thorax", (0.0, 0.10, 0.0)),  # middle of the chest, on the spine
    "left_shoulder": ("left_upperarm", (0.0, 0.0, 0.0)),
    "right_shoulder": ("right_upperarm", (0.0, 0.0, 0.0)),
    "left_elbow": ("left_lowerarm", (0.0, 0.0, 0.0)),
    "right_elbow": ("right_lowerarm", (0.0, 0.0, 0.0)),
    "left_wrist": ("left_hand", (0.0, 0.0, 0.0)),
    "right_wrist": ("right_hand", (0.0, 0.0, 0.0)),
    "left_hand": ("left_hand", (0.01, -0.085, 0.0)),  # grasp point: middle of the palm
    "right_hand": ("right_hand", (0.01, -0.085, 0.0)),
}

# Joints that move the right hand when reaching, and how stiff each is (higher = used less).
REACH_JOINTS = {
    "middle_lumbar_Z": 4.0,  # flexion: lean forward
    "middle_lumbar_X": 8.0,  # side bend
    "middle_thoracic_Z": 4.0,
    "middle_thoracic_Y": 4.0,  # twist
    "right_clavicle_joint_X": 6.0,
    "right_shoulder_Z": 1.0,  # flexion: arm forward
    "right_shoulder_X": 1.0,  # abduction
    "right_shoulder_Y": 1.5,  # rotation
    "right_elbow_Z": 1.0,
}

# A relaxed standing pose (radians): arms slightly bent, right forearm forward.
RELAXED = {
    "right_shoulder_Z": 0.25, "right_shoulder_X": 0.15, "right_elbow_Z": 1.2, "right_elbow_Y": 1.2,
    "left_shoulder_Z": 0.1, "left_shoulder_X": 0.1, "left_elbow_Z": 0.35, "left_elbow_Y": 1.2,
}

# Body parts by what covers them (for colouring).
_PART_LINKS = {
    "skin": ("middle_head", "left_hand", "right_hand"),
    "shirt": ("middle_thorax", "middle_abdomen", "left_upperarm", "right_upperarm", "left_clavicle",
              "right_clavicle"),
    "sleeve": ("left_lowerarm", "right_lowerarm"),
    "trousers": ("middle_pelvis", "left_upperleg", "right_upperleg", "left_lowerleg", "right_lowerleg"),
    "shoes": ("left_foot", "right_foot"),
}


@dataclass(frozen=True)
class Appearance:
    skin: tuple[float, float, float]
    shirt: tuple[float, float, float]
    trousers: tuple[float, float, float]
    shoes: tuple[float, float, float]
    long_sleeves: bool
    height: float  # metres, soles to crown

    def to_dict(self) -> dict:
        return {"skin": list(self.skin), "shirt": list(self.shirt), "trousers": list(self.trousers),
                "shoes": list(self.shoes), "long_sleeves": self.long_sleeves, "height": self.height}


class HumanReachError(ValueError):
    """A hand target the demonstrator cannot reach."""


class HumanBody:
    """The human model in an existing PyBullet client (the caller owns the client)."""

    def __init__(self, client: int, appearance: Appearance, stand_xy=(0.0, 0.0), yaw: float = 0.0,
                 mesh_detail: float = 0.3):
        self.client = client
        self.scale = appearance.height / MODEL_HEIGHT
        self.stand = (float(stand_xy[0]), float(stand_xy[1]), PELVIS_HEIGHT * self.scale + 0.003)
        # Model Y-up/X-forward/Z-right -> world Z-up/X-forward: turn +90 deg about x, then by yaw about z.
        self.orientation = p.getQuaternionFromEuler([math.pi / 2, 0.0, yaw])
        self.body = p.loadURDF(str(prepare_human_urdf(mesh_detail)), basePosition=self.stand,
                               baseOrientation=self.orientation, useFixedBase=True, globalScaling=self.scale,
                               flags=p.URDF_IGNORE_COLLISION_SHAPES, physicsClientId=client)
        n = p.getNumJoints(self.body, physicsClientId=client)
        info = [p.getJointInfo(self.body, j, physicsClientId=client) for j in range(n)]
        self.joint_names = tuple(i[1].decode() for i in info if i[2] == p.JOINT_REVOLUTE)
        self.joint_index = {i[1].decode(): i[0] for i in info}
        self.link_index = {i[12].decode(): i[0] for i in info}
        self.link_index["middle_pelvis"] = -1
        self._axes = [np.asarray(info[self.joint_index[j]][13], float) for j in self.joint_names]
        self.lower = np.array([info[self.joint_index[j]][8] for j in self.joint_names])
        self.upper = np.array([info[self.joint_index[j]][9] for j in self.joint_names])
        self._reach = [self.joint_names.index(j) for j in REACH_JOINTS]
        self._stiff = np.array(list(REACH_JOINTS.values()))
        self.q = self.relaxed()
        self.set_pose(self.q)
        self.set_appearance(appearance)

    # -- pose ------------------------------------------------------------------------------------------------
    def relaxed(self) -> np.ndarray:
        q = np.zeros(len(self.joint_names))
        for name, v in RELAXED.items():
            q[self.joint_names.index(name)] = v
        return np.clip(q, self.lower, self.upper)

    def set_pose(self, q: np.ndarray) -> None:
        self.q = np.asarray(q, float).copy()
        self._reset(range(len(self.joint_names)))

    def _set_reach(self, qa: np.ndarray) -> None:
        """REACH_JOINTS to `qa`; the other joints keep their state (set_pose's result, at a quarter of its calls)."""
        q = self.q.copy()  # a new array, as set_pose makes: a caller may hold the last one
        q[self._reach] = qa
        self.q = q
        self._reset(self._reach)

    def _reset(self, joints) -> None:
        """PyBullet's joints (indices into joint_names) to self.q."""
        for j in joints:
            p.resetJointState(self.body, self.joint_index[self.joint_names[j]], float(self.q[j]),
                              physicsClientId=self.client)

    def point(self, link: str, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World position of a point fixed in a link (offset at scale 1, in the link's frame)."""
        idx = self.link_index[link]
        if idx == -1:
            pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        else:
            s = p.getLinkState(self.body, idx, computeForwardKinematics=True, physicsClientId=self.client)
            pos, orn = s[4], s[5]
        R = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return np.asarray(pos) + R @ (np.asarray(offset) * self.scale)

    def keypoints(self) -> np.ndarray:
        """World positions [len(KEYPOINTS), 3] of the keypoints, in KEYPOINTS order."""
        return np.stack([self.point(*_KEYPOINT_LINKS[k]) for k in KEYPOINTS])

    def hand(self) -> np.ndarray:
        return self.point(*_KEYPOINT_LINKS["right_hand"])

    # -- reaching --------------------------------------------------------------------------------------------
    def _jacobian(self) -> np.ndarray:
        """Linear Jacobian [3, len(REACH_JOINTS)] of the right hand's grasp point, from the joint axes.

        (PyBullet's calculateJacobian ignores globalScaling and the base orientation here, so it is not used.)
        A revolute joint turning about unit axis a through o moves the point x at a x (x - o); the URDF axis is
        given in the child link's frame, whose origin is the joint."""
        x = self.hand()
        cols = np.empty((3, len(self._reach)))
        for k, j in enumerate(self._reach):
            s = p.getLinkState(self.body, self.joint_index[self.joint_names[j]], computeForwardKinematics=True,
                               physicsClientId=self.client)
            R = np.array(p.getMatrixFromQuaternion(s[5])).reshape(3, 3)
            a, d = (R @ self._axes[j]).tolist(), (x - np.asarray(s[4])).tolist()
            # a x d, written out: np.cross's own products and differences (the same floats), without its overhead
            # on 3-vectors (a third of the reach's time)
            cols[:, k] = (a[1] * d[2] - a[2] * d[1], a[2] * d[0] - a[0] * d[2], a[0] * d[1] - a[1] * d[0])
        return cols

    def reach(self, target, iterations: int = 60, tol: float = 1e-4, posture: np.ndarray | None = None,
              posture_gain: float = 0.05) -> float:
        """Move the right hand's grasp point to `target` (world); returns the remaining distance in metres.

        Weighted damped least squares on REACH_JOINTS, posture (default: relaxed) in the null space."""
        target = np.asarray(target, float)
        rest = (self.relaxed() if posture is None else posture)[self._reach]
        w_inv = 1.0 / self._stiff
        lo, hi = self.lower[self._reach], self.upper[self._reach]
        err = target - self.hand()
        for _ in range(iterations):
            if np.linalg.norm(err) < tol:
                break
            J = self._jacobian()
            JW = J * w_inv  # J W^-1
            lam2 = 1e-4
            A = JW @ J.T + lam2 * np.eye(3)
            J_pinv = JW.T @ np.linalg.solve(A, np.eye(3))  # W^-1 J^T (J W^-1 J^T + lam^2)^-1
            step = J_pinv @ err
            qa = self.q[self._reach]
            null = (np.eye(len(qa)) - J_pinv @ J) @ (posture_gain * (rest - qa))
            step = step + null
            scale = min(1.0, 0.25 / (np.max(np.abs(step)) + 1e-12))  # at most 0.25 rad per iteration
            self._set_reach(np.clip(qa + scale * step, lo, hi))
            err = target - self.hand()
        return float(np.linalg.norm(err))

    # -- appearance and visibility ---------------------------------------------------------------------------
    def set_appearance(self, a: Appearance) -> None:
        colors = {"skin": a.skin, "shirt": a.shirt, "sleeve": a.shirt if a.long_sleeves else a.skin,
                  "trousers": a.trousers, "shoes": a.shoes}
        for part, links in _PART_LINKS.items():
            for link in links:
                p.changeVisualShape(self.body, self.link_index[link], rgbaColor=[*colors[part], 1.0],
                                    physicsClientId=self.client)
        # Neck, joints' caps and other small parts: skin above the shirt, shirt otherwise.
        coloured = {self.link_index[link] for links in _PART_LINKS.values() for link in links}
        for shape in p.getVisualShapeData(self.body, physicsClientId=self.client):
            link = shape[1]
            if link not in coloured:
                p.changeVisualShape(self.body, link, rgbaColor=[*a.shirt, 1.0], physicsClientId=self.client)

    def hide(self) -> None:
        """Move the body far below the floor (out of every view) without losing its pose."""
        p.resetBasePositionAndOrientation(self.body, [0, 0, -50], self.orientation, physicsClientId=self.client)

    def show(self) -> None:
        p.resetBasePositionAndOrientation(self.body, self.stand, self.orientation, physicsClientId=self.client)


SKIN_TONES = ((0.96, 0.80, 0.69), (0.92, 0.72, 0.58), (0.80, 0.60, 0.45), (0.63, 0.45, 0.32),
              (0.45, 0.31, 0.22), (0.33, 0.22, 0.15))


def random_appearance(rng: np.random.Generator, height_range=(1.60, 1.88), randomize: bool = True) -> Appearance:
    """Skin from a range of real tones, a shirt of any hue, dark-ish trousers and shoes, and a body height."""
    if not randomize:
        return Appearance(SKIN_TONES[1], (0.20, 0.35, 0.65), (0.18, 0.18, 0.22), (0.1, 0.1, 0.1), True,
                          float(np.mean(height_range)))

    base = np.asarray(SKIN_TONES[rng.integers(len(SKIN_TONES))])
    skin = tuple(float(v) for v in np.clip(base + rng.normal(0, 0.02, 3), 0, 1))
    shirt = colorsys.hsv_to_rgb(rng.uniform(), rng.uniform(0.2, 0.8), rng.uniform(0.35, 0.9))
    trousers = colorsys.hsv_to_rgb(rng.uniform(0.55, 0.7), rng.uniform(0.1, 0.5), rng.uniform(0.12, 0.45))
    shoes = tuple(float(v) for v in np.full(3, rng.uniform(0.05, 0.3)))
    return Appearance(skin, tuple(map(float, shirt)), tuple(map(float, trousers)), shoes,
                      bool(rng.uniform() < 0.5), float(rng.uniform(*height_range)))
