"""One interface for both routes: a sequence of frames in, the robot's joints in radians out.

    out = route.joints(seq, images=True)   # RouteOutput(radians [N, dof], flags {name: [N] bool}, extras {...})

- `JointRoute` (the image route's joint branch): J_E reads each frame (or its silhouette against the empty scene)
  and its [0, 1] output is mapped to radians through the checkpoint's joint limits. With `images`, G(x) and J(x)
  come along in `extras`; `scene_mismatch` flags frames a silhouette J_E read against another camera's scene.
- `PoseRoute` (conversion/pose_route.py): a pose estimator and a mapping (metric retargeting or the
  CycleAutoencoder); flags `no_person` and `unreachable`; `extras["landmarks"]`.

Conversion (conversion/pipeline.py) and evaluation (evaluation/artifacts.py) call `joints` alike, and post-process
its radians the same way (conversion/postprocess.py). Each route also names itself: `robot`, `joint_names`,
`joint_limits` (the normalisation every trajectory records), `name`, `kind` and `identity()` (what made a
trajectory, recorded in trajectory.json).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from h2r.conversion.inference import SCENE_MISMATCH_FOREGROUND, Translator
from h2r.datasets.depth import DEPTH_AGREE, DEPTH_SURFACE, depth_at
from h2r.datasets.sequences import Sequence
from h2r.datasets.transforms import median_background
from h2r.robot.kinematics import forward_kinematics
from h2r.robot.ur_ik import ik_nearest
from tqdm import tqdm


@dataclass
class RouteOutput:
    """A route's reading of one sequence. `radians`: [N, dof] joints before post-processing (None when only
    images were asked for); `flags`: per-frame booleans the route raises; `extras`: what else it made (images,
    landmarks, the normalised joints it read, `meta`: keys it adds to trajectory.json)."""

    radians: np.ndarray | None
    flags: dict[str, np.ndarray] = field(default_factory=dict)
    extras: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        if self.radians is not None:
            return len(self.radians)
        return len(self.extras["G"])

    def normalised(self, limits: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """The joints in [0, 1] of `limits`: what J_E read, where it did, else the radians mapped."""
        if "joints_norm" in self.extras:
            return self.extras["joints_norm"]
        lo, hi = (np.asarray(a, float) for a in limits)
        return (self.radians - lo) / (hi - lo)


class Route(Protocol):
    kind: str  # "joint" or "pose": the key trajectory.json records its identity under
    robot: str
    joint_names: list[str]
    joint_limits: tuple[np.ndarray, np.ndarray]
    name: str

    def identity(self) -> dict: ...

    def joints(self, seq: Sequence, images: bool = False, progress: bool = False) -> RouteOutput: ...


def to_radians(z: np.ndarray, limits: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """[0, 1] joints -> radians through `limits` (the checkpoint's normalisation, robot/joint_space.py's map)."""
    lo, hi = (np.asarray(a, float) for a in limits)
    return lo + np.asarray(z, float) * (hi - lo)


# pixels of a 128 px frame: the window the depth at the TCP's pixel is read in (the nearer half of its values,
# datasets.depth.depth_at), scaled with the frame
RAY_WINDOW = 5
# metres: the hand is the centroid of the person's surface within this of the surface point nearest the TCP on its
# ray: a hand and wrist (make demo's J_E on the depth demos' train split, bench/score_joint.py: 6, 8, 10, 12 cm put
# the TCP 4.8, 4.3, 3.8, 4.2 cm from the hand, median; the ray alone 6.6)
HAND_RADIUS = 0.10


# metres: the hand as the arm's tip in the person's depth (`arm_tip`, the pose route with depth and a person mask):
# the person's surface within ARM_TIP_RADIUS of the estimated hand, and of it the part within ARM_TIP_LENGTH of its
# farthest point along the forearm (elbow to hand). Chosen on the train split of the seed-0 depth demos, never the
# test demos or the seed-1 set (bench/arm_tip_probe.py: MediaPipe's hand 18.3 cm from the truth, median; 0.15 / 0.20 /
# 0.25 m by 0.04-0.10 m gave 4.6-9.3 cm, 0.25 by 0.10 the least).
ARM_TIP_RADIUS = 0.25
ARM_TIP_LENGTH = 0.10


def surface_points(point: np.ndarray, radius: float, depth: np.ndarray, person: np.ndarray, calib) -> np.ndarray:
    """The person's surface around `point` (world [3]): the person's pixels (`person` [H, W] bool) with a depth
    (`depth` [H, W] metres, NaN holes) within the window `radius` spans at the point's depth, back through `calib`
    (plus DEPTH_SURFACE: a depth camera sees the near surface). World points [M, 3], M possibly 0."""
    h, w = depth.shape
    u, v = calib.project(point)
    z = float(calib.depth(point))
    r = int(np.ceil(radius * calib.K[0, 0] / max(z, 0.1))) + 1
    y0, y1, x0, x1 = max(0, int(v) - r), min(h, int(v) + r + 1), max(0, int(u) - r), min(w, int(u) + r + 1)
    if y0 >= y1 or x0 >= x1:
        return np.zeros((0, 3))
    d, m = depth[y0:y1, x0:x1], person[y0:y1, x0:x1]
    ys, xs = np.nonzero(m & np.isfinite(d))
    return calib.backproject(np.stack([xs + x0 + 0.5, ys + y0 + 0.5], -1), d[ys, xs] + DEPTH_SURFACE)


def hand_on_surface(point: np.ndarray, depth: np.ndarray, person: np.ndarray, calib) -> np.ndarray | None:
    """The hand near `point` (world [3]) on the person's surface (`surface_points`): the surface point nearest
    `point`, and the centroid of those within HAND_RADIUS of it. None where the person shows no surface within 3
    HAND_RADIUS."""
    pts = surface_points(point, 3 * HAND_RADIUS, depth, person, calib)
    if not len(pts):
        return None
    dist = np.linalg.norm(pts - point, axis=1)
    if dist.min() > 3 * HAND_RADIUS:
        return None
    near = pts[np.argmin(dist)]
    return pts[np.linalg.norm(pts - near, axis=1) < HAND_RADIUS].mean(0)


def arm_tip(hand: np.ndarray, elbow: np.ndarray, depth: np.ndarray, person: np.ndarray, calib) -> np.ndarray | None:
    """The hand as the tip of the arm on the person's surface: of the surface points (`surface_points`) within
    ARM_TIP_RADIUS of the estimated `hand` (world [3]), those within ARM_TIP_LENGTH of the farthest along the forearm
    (`elbow` to `hand`), their centroid. For an estimator whose hand lands on the forearm or beside the arm, as
    MediaPipe's does on the rendered person. None where fewer than 3 points lie near or the forearm has no length."""
    axis = hand - elbow
    length = float(np.linalg.norm(axis))
    if not np.isfinite(length) or length < 1e-3:
        return None
    pts = surface_points(hand, ARM_TIP_RADIUS, depth, person, calib)
    pts = pts[np.linalg.norm(pts - hand, axis=1) < ARM_TIP_RADIUS]
    if len(pts) < 3:
        return None
    along = pts @ (axis / length)
    return pts[along > along.max() - ARM_TIP_LENGTH].mean(0)


def along_ray(q: np.ndarray, depth: np.ndarray, camera, stage,
              person: Iterable[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The joints `q` [N, dof] with each frame's TCP put where the depth frames [N, H, W] (metres, NaN holes) aligned
    to the frames of `camera` (datasets.camera_file.Calibration; the robot in its world: `stage`) show the hand: what
    one image cannot show J_E. First along the camera's ray through the TCP's pixel to the depth there, plus
    DEPTH_SURFACE (a depth camera sees the hand's near surface); then, given `person` (per frame the person's pixels,
    [H, W] bool: the silhouette J_E reads), onto the person's surface there (`hand_on_surface`). The flange keeps
    J_E's orientation; the IK takes the solution nearest J_E's joints. Where the depth at the TCP's pixel is a hole
    or lies more than DEPTH_AGREE from J_E's own (the pixel is on something else), the surface is looked for from J_E's
    own TCP; a frame keeps J_E's joints where neither finds the hand, or the moved TCP is out of the joint limits.
    Returns the joints and [N] bool: moved."""
    q = np.asarray(q, float)
    n, h, w = depth.shape
    if len(q) != n:
        raise ValueError(f"{n} depth frames for {len(q)} joint vectors")
    calib = camera.for_image(w, h)
    window = max(3, int(round(RAY_WINDOW * w / 128)) | 1)
    base, offset, space = stage.base_pose(), stage.tcp_offset, stage.scene.joint_space
    flange = forward_kinematics(q, base)  # [N, 4, 4] world
    tcp = flange[:, :3, 3] + offset * flange[:, :3, 2]
    uv = calib.project(tcp)
    own = calib.depth(tcp)
    out, moved = q.copy(), np.zeros(n, bool)
    masks = iter(person) if person is not None else None
    for i in range(n):
        mask = next(masks) if masks is not None else None
        z = depth_at(depth[i], uv[i:i + 1], window)[0]
        target = calib.backproject(uv[i], z + DEPTH_SURFACE) if np.isfinite(z) and abs(z - own[i]) < DEPTH_AGREE \
            else None
        if mask is not None:  # from the ray's point, else (its pixel on something else) from J_E's own TCP
            on = hand_on_surface(tcp[i] if target is None else target, depth[i], mask, calib)
            target = target if on is None else on
        if target is None:
            continue
        T = flange[i].copy()
        T[:3, 3] += target - tcp[i]
        qi = ik_nearest(T, base, space, q[i])
        if qi is not None:
            out[i], moved[i] = qi, True
    return out, moved


def _batches(frames: Iterator[np.ndarray], size: int) -> Iterator[list[np.ndarray]]:
    batch: list[np.ndarray] = []
    for f in frames:
        batch.append(f)
        if len(batch) == size:
            yield batch
            batch = []
    if batch:
        yield batch


class JointRoute:
    """The joint route: a translation checkpoint's J_E (and, for pictures, G and J_D) on every frame.
    `median_background`: a silhouette J_E reads each sequence against the per-pixel median of its own frames
    (`convert.py --background median`); that empty scene comes back as `extras["background"]`. `camera`: the
    camera the video is taken to be filmed from (the robot renders' own, where no other scene is given), for
    seeing the object (conversion/demonstration.py); None where it is not known. `depth_camera`: the camera J_E
    learned the robot through (its robot renders'), and `stage` (sim.stage.RobotStage) the robot in its world: where
    a sequence has depth frames and both are given, each frame's TCP is moved along that camera's ray to the depth at
    its pixel and onto the person's surface there (`along_ray`)."""

    kind = "joint"

    def __init__(self, model: Translator, batch_size: int = 16, median_background: bool = False, camera=None,
                 stage=None, depth_camera=None):
        self.model, self.batch_size, self.median_background = model, batch_size, median_background
        self.camera, self.stage, self.depth_camera = camera, stage, depth_camera

    @property
    def robot(self) -> str:
        return self.model.robot

    @property
    def joint_names(self) -> list[str]:
        return self.model.joint_names

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.model.joint_limits

    @property
    def name(self) -> str:
        return self.model.path.stem

    def identity(self) -> dict:
        return self.model.identity()

    def infer(self, seq: Sequence, images: bool, joints: bool, progress: bool = False) -> dict[str, np.ndarray]:
        """J_E(x) [N, dof] in [0, 1] and/or G(x), J(x) [N, S, S, 3] for every frame of `seq`, in batches."""
        parts: dict[str, list[np.ndarray]] = {}
        depth = None
        if self.model.reads_depth and (joints or (images and self.model.conditioned)):
            depth = seq.depth()  # the J_E reads depth: the sequence's own (a demo's depth/, convert.py --depth)
        with tqdm(total=len(seq) or None, desc=seq.name, unit="frame", disable=not progress, leave=False) as bar:
            done = 0
            for batch in _batches(seq.frames(), self.batch_size):
                try:
                    out = self.model.infer(batch, images=images, joints=joints,
                                           depth=None if depth is None else depth[done:done + len(batch)])
                except ValueError as exc:  # a frame the model cannot read: say which video, and where in it
                    raise ValueError(f"{seq.source} (frames from {done}): {exc}") from exc
                for k, v in out.items():
                    parts.setdefault(k, []).append(v)
                done += len(batch)
                bar.update(len(batch))
        return {k: np.concatenate(v) for k, v in parts.items()}

    def _background(self, seq: Sequence) -> np.ndarray | None:
        if not self.median_background:
            return None
        count = len(seq) or sum(1 for _ in seq.frames())  # a video whose header lists no frame count: count them
        empty = median_background(seq.frames(), count, str(seq.source))
        self.model.use_background(empty, f"{seq.source} (the median of its frames)")
        return empty

    def joints(self, seq: Sequence, images: bool = False, progress: bool = False) -> RouteOutput:
        t0 = time.perf_counter()
        empty = self._background(seq)
        timings = {"empty_scene_s": time.perf_counter() - t0} if empty is not None else {}
        res = self.infer(seq, images=images, joints=True, progress=progress)
        z = res.pop("joints")
        flags = {}
        if "foreground" in res:  # a silhouette J_E read against an empty scene that is not this camera's
            flags["scene_mismatch"] = res["foreground"] > SCENE_MISMATCH_FOREGROUND
        q, meta = to_radians(z, self.joint_limits), {}
        if self.model.silhouette is not None:
            meta["empty_scene"] = self.model.empty_scene
        if seq.depth_source is not None:
            if self.depth_camera is None or self.stage is None:
                meta["depth"] = {"used": False, "why": "the route was built without its camera and robot stage"}
            else:
                person = self.model.person_masks(seq.frames(), str(seq.source))
                q, moved = along_ray(q, seq.depth(), self.depth_camera, self.stage, person)
                lo, hi = (np.asarray(a, float) for a in self.joint_limits)
                z = (q - lo) / (hi - lo)
                meta["depth"] = {"used": True, "source": str(seq.depth_source),
                                 "frames_moved_along_ray": float(moved.mean()) if len(moved) else 0.0}
        extras: dict[str, Any] = {**res, "joints_norm": z, "timings": timings}
        if empty is not None:
            extras["background"] = empty
        if meta:
            extras["meta"] = meta
        return RouteOutput(q, flags, extras)

    def images(self, seq: Sequence, progress: bool = False) -> RouteOutput:
        """G(x) and J(x) only (`convert.py --images_only=true`): no joints, no trajectory."""
        return RouteOutput(None, {}, self.infer(seq, images=True, joints=False, progress=progress))
