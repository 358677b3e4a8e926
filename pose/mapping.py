"""From the person's keypoints to UR10 joints: two mappings.

- `retarget` (metric retargeting, the default): the right palm's world position becomes the gripper's TCP target,
  and the closed-form UR IK (robot/ur_ik.py's `follow_path`, the same that makes the demos' reference) gives the
  joints, tool pointing down, continuous along the video, within the task joint limits and clear of the table. A
  target below the block's centre over the table is raised to it (the palm is never lower when it holds the block;
  lower would drive the gripper into the table). A frame whose target has no collision-free solution holds the
  last one and is flagged `unreachable`.
- `body` (no camera): the right hand relative to the right shoulder in the person's own frame, its motion fitted
  into the robot's task workspace (`body_targets`: shape kept, lowest reach on the table, scaled down only to fit);
  a target the arm cannot reach is moved towards the workspace's centre until it can (`reach_into`). Frames moved
  are flagged `clamped`: the mapping gives the motion's shape in the robot's workspace, not the hand's place.
- `cycleae` (the CycleAutoencoder paper): the keypoints become the paper's human representation (unit vectors
  from the torso to both arms' shoulders, elbows and hands, pose_mapping/pairs.py) and a CycleAutoencoder
  trained on paired poses maps them to joint quaternions. The model is trained on the built-in pose pairs in
  seconds and cached (`builtin_cycleae`), or given as a checkpoint (`evaluate.py cycleae --save-model`).

Frames where the estimator found nobody are filled by linear interpolation of the keypoints between the nearest
frames with a person (held at the ends) and flagged `no_person`: never dropped.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch
from h2r.pose.estimators import EstimatorError, Landmarks
from h2r.pose_mapping.models import CycleAutoencoder
from h2r.pose_mapping.pairs import human_features, robot_angles
from h2r.pose_mapping.protocol import TrainSettings, train_batched
from h2r.render.pose_pairs import make_paired_dataset
from h2r.robot.assets import cache_root
from h2r.robot.ur_ik import follow_path
from h2r.sim.skeleton import KEYPOINTS

from h2r import checkpoints as ckpt_io

MAPPINGS = ("retarget", "cycleae", "body")
# --mapping body (`body_targets`): the person's right hand relative to their right shoulder, in their own frame
# (forward, left, up) and in metres (MediaPipe's world landmarks are metric), fitted into the robot's task workspace.
# BODY_PERCENTILES: the range of the video's hand motion, robust to a few wild frames.
BODY_PERCENTILES = (2.0, 98.0)
HAND = KEYPOINTS.index("right_hand")
# `implausible_track`: the fastest a demonstrating hand moves (m/s), what an estimate may be off by in any frame (m),
# and how many found frames back (in seconds of them) a point may join the track.
HAND_SPEED, HAND_SLACK, HAND_WINDOW = 1.5, 0.03, 1.0
CAE_MODE = "cycleae"


def fill_missing(lm: Landmarks, source: str, key: str = "world") -> tuple[np.ndarray, np.ndarray]:
    """Keypoints [N, K, 3] (`lm.world`, or `lm.body`) with the frames without a person interpolated, and those
    frames [N] bool."""
    points = getattr(lm, key)
    if points is None:
        raise EstimatorError(f"{source}: the {lm.estimator} estimator gives no body-centred keypoints; --mapping body "
                             "needs --estimator mediapipe")
    found = np.asarray(lm.found, bool) & np.isfinite(points).all(axis=(1, 2))
    if not found.any():
        raise EstimatorError(f"{source}: the {lm.estimator} estimator found no person in any of its {len(found)} "
                             "frames; expected a video of a person doing the task")
    world = np.array(points, float)
    t, known = np.arange(len(found)), np.flatnonzero(found)
    for k in range(world.shape[1]):
        for c in range(3):
            world[:, k, c] = np.interp(t, known, world[known, k, c])
    return world, ~found


def implausible_track(points: np.ndarray, found: np.ndarray, fps: float) -> np.ndarray:
    """The frames [N] bool whose point (`points` [N, 3], metres, in one fixed frame) a hand could not have reached
    from the rest of the track: of the `found` frames, the largest set in which each point lies within HAND_SLACK +
    HAND_SPEED x (time between them) of the one before it is kept, and the other found frames are returned. A point
    may follow any of the found frames of the HAND_WINDOW s of found frames before it (across a gap of missed frames
    too, where the time allows more). A longest chain, not a smoothing: it keeps every point a moving hand can join
    and drops runs that leap away and back (an estimator that puts the right hand on the left arm for a few frames)."""
    back = max(1, round(HAND_WINDOW * fps))
    f = np.flatnonzero(found)
    out = np.zeros(len(found), bool)
    if len(f) < 2:
        return out
    p, t = np.asarray(points, float)[f], f / float(fps)
    best, prev = np.ones(len(f), int), np.full(len(f), -1)
    for j in range(1, len(f)):
        i = np.arange(max(0, j - back), j)
        near = i[np.linalg.norm(p[i] - p[j], axis=1) <= HAND_SLACK + HAND_SPEED * (t[j] - t[i])]
        if len(near):
            k = near[np.argmax(best[near])]
            best[j], prev[j] = best[k] + 1, k
    keep = np.zeros(len(f), bool)
    j = int(np.argmax(best))
    while j >= 0:
        keep[j], j = True, prev[j]
    out[f[~keep]] = True
    return out


def above_table(tcp: np.ndarray, scene) -> np.ndarray:
    """TCP targets [N, 3] with those over the table raised to at least a block's centre above its top (`scene`:
    sim.config.SceneConfig): the lowest a grasp goes; lower, the fingers would meet the table."""
    tcp = np.array(tcp, float)
    lo = np.subtract(scene.table_center, np.divide(scene.table_size, 2))
    hi = np.add(scene.table_center, np.divide(scene.table_size, 2))
    over = np.all((tcp[:, :2] >= lo) & (tcp[:, :2] <= hi), axis=1)
    tcp[over, 2] = np.maximum(tcp[over, 2], scene.block_rest_height)
    return tcp


def retarget(world: np.ndarray, stage) -> tuple[np.ndarray, np.ndarray]:
    """Joints [N, dof] (radians) putting the TCP at the right palm of `world` [N, K, 3]; [N] bool unreachable."""

    hand = above_table(world[:, HAND], stage.cfg.scene)
    robot = stage.scene
    ik = follow_path(hand, robot.base_pose_matrix(), robot.joint_space, robot.spec.gripper_length,
                     robot.in_collision)
    return ik.joints, ~ik.reachable


def body_frame(body: np.ndarray) -> np.ndarray:
    """The right hand [N, 3] in the person's own frame (forward, left, up; metres) from keypoints in any metric,
    rigid frame [N, K, 3]: left is shoulder to shoulder, up chest to head, forward left x up (their medians over the
    first fifth of the video, where a demonstration starts at rest), and the origin their right shoulder's median.
    One frame for the whole video, not one per frame: a
    person leaning and turning into a reach moves the hand through the room, and a frame that turned with the trunk
    would take that motion out (a per-frame frame put the synthetic estimator's hands 20 cm from their path's shape,
    the video's own 2-3; bench/body_mapping.py). A right arm shorter than 0.2 m is refused (no person's)."""
    k = {n: body[:, KEYPOINTS.index(n)] for n in ("head", "left_shoulder", "right_shoulder", "torso", "right_elbow",
                                                   "right_hand")}
    left = k["left_shoulder"] - k["right_shoulder"]
    # up: chest to head (the chest sits level with the shoulders in the renderer's skeleton, a quarter of the way
    # down to the hips in MediaPipe's: shoulders minus chest points up in one and nowhere in the other)
    up = k["head"] - k["torso"]
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    left -= np.sum(left * up, axis=1, keepdims=True) * up
    left /= np.linalg.norm(left, axis=1, keepdims=True)
    arm = np.median(np.linalg.norm(k["right_elbow"] - k["right_shoulder"], axis=1)
                    + np.linalg.norm(k["right_hand"] - k["right_elbow"], axis=1))
    if not np.isfinite(arm) or arm < 0.2:
        raise EstimatorError(f"the person's right arm measures {arm:.2f} m (shoulder to elbow to palm); expected a "
                             "person's (0.5-0.8 m)")
    # The frame of the video's start, where a demonstration stands at rest: a person leaning into a reach tilts
    # the chest-to-head line by up to 45 degrees, and a median over the whole video tilts the frame with it.
    rest = slice(0, max(1, len(up) // 5))
    up_m = np.median(up[rest], axis=0)
    up_m /= np.linalg.norm(up_m)
    left_m = np.median(left[rest], axis=0)
    left_m -= left_m.dot(up_m) * up_m
    left_m /= np.linalg.norm(left_m)
    axes = np.stack([np.cross(left_m, up_m), left_m, up_m], axis=1)  # columns: forward, left, up
    return (k["right_hand"] - np.median(k["right_shoulder"], axis=0)) @ axes


def task_workspace(scene, motion) -> tuple[np.ndarray, np.ndarray]:
    """(lower [3], upper [3]) of the robot's task workspace: the box its workspace renders draw the TCP in
    (`motion.workspace_box`, sim/config.py), from a grasp's height over the table top (`above_table`'s floor) up."""
    box = np.asarray(motion.workspace_box, float)
    lo, hi = box[:, 0].copy(), box[:, 1].copy()
    lo[2] = scene.block_rest_height
    return lo, np.maximum(hi, lo + 0.05)


def body_targets(body: np.ndarray, scene, motion) -> tuple[np.ndarray, np.ndarray]:
    """(World TCP targets [N, 3], [N] bool clamped) from keypoints [N, K, 3] (`--mapping body`; `scene`, `motion`:
    the render config's). The hand's motion relative to the shoulder (`body_frame`), in metres, is fitted into the
    task workspace (`task_workspace`) without changing its shape: its range over the video (`BODY_PERCENTILES`) is
    centred on the workspace across the table, its lowest reach put on the grasp height over the table top, and the
    whole scaled down (never up) by the one factor that makes the range fit. The person's forward is the robot's +x
    (the table), their left +y, up +z. A frame outside the workspace (beyond the range) is moved onto its border
    and flagged `clamped`."""
    local = body_frame(body)
    lo, hi = task_workspace(scene, motion)
    a, b = np.percentile(local, BODY_PERCENTILES, axis=0)
    extent = np.maximum(b - a, 1e-3)
    s = float(min(1.0, *((hi - lo) / extent)))  # metres to metres: the motion's own size where it fits
    anchor = np.array([(lo[0] + hi[0]) / 2 - s * (a[0] + b[0]) / 2, (lo[1] + hi[1]) / 2 - s * (a[1] + b[1]) / 2,
                       lo[2] - s * a[2]])
    targets = anchor + s * local
    inside = np.clip(targets, lo, hi)
    return inside, np.any(np.abs(inside - targets) > 1e-3, axis=1)


def reach_into(targets: np.ndarray, stage, toward: np.ndarray, tries: int = 8) -> tuple[np.ndarray, np.ndarray,
                                                                                         np.ndarray]:
    """Joints [N, dof] for TCP targets [N, 3] through the IK (tool down, clear of the table); a target the arm
    cannot reach is moved towards `toward` (the workspace's centre) by eighths until it can. Returns (joints, [N]
    moved, [N] still unreachable after `tries`)."""
    robot = stage.scene
    targets = above_table(targets, stage.cfg.scene)
    start = targets.copy()
    moved = np.zeros(len(targets), bool)
    for k in range(tries + 1):
        ik = follow_path(targets, robot.base_pose_matrix(), robot.joint_space, robot.spec.gripper_length,
                         robot.in_collision)
        bad = ~ik.reachable
        if not bad.any() or k == tries:
            return ik.joints, moved, bad
        targets[bad] = start[bad] + (k + 1) / tries * (np.asarray(toward, float) - start[bad])
        moved |= bad
    return ik.joints, moved, bad


class CycleAEMapping:
    """A CycleAutoencoder (pose_mapping/models.py) for the UR10: 18 human values -> 24 (a quaternion per
    joint)."""

    def __init__(self, model, info: dict, path: Path | None = None):
        self.model, self.info, self.path = model.eval(), info, path

    def map(self, world: np.ndarray) -> np.ndarray:
        feats, _ = human_features(world)
        with torch.no_grad():
            pred = self.model.a_to_b(torch.as_tensor(feats, dtype=torch.float32)[None])[0].numpy()
        return np.unwrap(robot_angles(pred), axis=0)

    def save(self, path: Path) -> Path:
        dim_a, dim_b = self.info.get("dims", (18, 24))
        return ckpt_io.save(Path(path), {"mode": CAE_MODE, "step": self.info.get("epochs", 0),
                                          "config": {"dim_a": dim_a, "dim_b": dim_b}, "info": self.info,
                                          "networks": {"cycleae": self.model.state_dict()}}, ckpt_io.CYCLEAE)

    @classmethod
    def load(cls, path: str | Path) -> CycleAEMapping:
        path = Path(path)
        ckpt = ckpt_io.load(path, ckpt_io.CYCLEAE)
        c = ckpt["config"]
        if (c.get("dim_a"), c.get("dim_b")) != (18, 24):
            raise ckpt_io.CheckpointError(f"{path}: the CycleAutoencoder maps {c.get('dim_a')} human values to "
                                          f"{c.get('dim_b')} robot values; the pose route needs 18 -> 24 (the UR10)")
        model = CycleAutoencoder(18, 24)
        try:
            model.load_state_dict(ckpt["networks"]["cycleae"])
        except (KeyError, RuntimeError) as exc:
            raise ckpt_io.CheckpointError(f"{path}: the CycleAutoencoder does not match its config: "
                                          f"{ckpt_io.reason(exc)}") from exc
        return cls(model, ckpt.get("info", {}), path)

    @classmethod
    def fit(cls, data, seed: int = 0, epochs: int = 200, progress: str | None = None) -> CycleAEMapping:
        """One CycleAutoencoder on all pairs of `data` (pose_mapping.pairs.PairedPoses), the paper's settings."""

        idx = np.arange(len(data))[None]
        out = train_batched("cycleae", data.human, data.robot, idx, idx[:, : max(1, len(data) // 10)],
                            TrainSettings(epochs=epochs), seed, progress)
        return cls(out["model"], {"pairs": len(data), "seed": seed, "epochs": epochs, "data": data.source,
                                  "dims": [int(data.human.shape[1]), int(data.robot.shape[1])]})

    @classmethod
    def train(cls, pairs: int = 788, seed: int = 0, epochs: int = 200, progress: str | None = None
              ) -> CycleAEMapping:
        """One CycleAutoencoder on the built-in pairs (pose_mapping/pairs.py). It trains in fp32 on every device:
        its MLPs map 18 values to 24, where bf16 buys no time and costs precision."""

        return cls.fit(make_paired_dataset(pairs, seed=seed), seed, epochs, progress)


def _cache_dir() -> Path:
    return cache_root().parent / "models"  # beside the prepared robot assets: <cache>/h2r/models


def builtin_cycleae(seed: int = 0) -> CycleAEMapping:
    """The CycleAutoencoder trained on the built-in pairs, cached in the h2r cache folder (H2R_CACHE)."""
    path = _cache_dir() / f"cycleae_builtin_seed{seed}.pt"
    if path.is_file():
        try:
            return CycleAEMapping.load(path)
        except ckpt_io.CheckpointError:
            pass  # a stale or broken cache entry is rebuilt

    print(f"training the built-in CycleAutoencoder once (cached as {path})", file=sys.stderr)
    m = CycleAEMapping.train(seed=seed, progress="CycleAutoencoder (built-in pairs)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        m.save(path)
        m.path = path
    except OSError as exc:  # a read-only cache costs a retraining next time, nothing else
        print(f"warning: cannot cache the CycleAutoencoder in {path} ({exc.strerror or exc}); set H2R_CACHE to a "
              "writable folder", file=sys.stderr)
    return m
