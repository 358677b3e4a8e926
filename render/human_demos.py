"""Pick-and-place demonstrations by the synthetic human, with ground truth and the ideal robot translation.

A demonstration: the right hand goes from a ready pose above the table edge down onto the block (reach), pauses
while it closes (grasp), lifts the block and carries it above the goal (carry), puts it down and lets go
(place), and returns to the ready pose (withdraw). The hand follows minimum-jerk segments in Cartesian space
between those waypoints (the classic model of human point-to-point reaching), sampled at `human.fps`; the body
follows by inverse kinematics that leans the trunk in for far reaches (sim/human.py). The block is carried
with its centre at the hand's grasp point.

The reference robot configuration of every frame is the UR10 solution (closed form, robot/ur_ik.py) that puts
the gripper's TCP at the hand's grasp point, tool pointing down, continuous along the demo, within the task
joint limits and clear of the table. It is rendered in the same scene, camera and light, with the block where
it is in the human frame: the ideal translation of that frame. Frames with no valid solution are flagged and
counted (the last valid configuration is held), never dropped.

Random human motion (the paper's 500 frames of the human domain) uses the same body and scene, with the hand
moving between random targets in front of the person.

Determinism: demo d draws everything from `default_rng([seed, 0, d])`, random sequence r from
`default_rng([seed, 1, r])`, so content does not depend on the number of workers.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import time
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import pybullet as p
from h2r.datasets import format as fmt
from h2r.datasets.depth import DEPTH_DIR, write_depth_png
from h2r.datasets.depth import manifest_entry as depth_manifest
from h2r.datasets.images import write_png, write_png_atomic
from h2r.datasets.output_lock import output_lock
from h2r.datasets.video import write_video
from h2r.render.parallel import in_workers
from h2r.render.robot_dataset import check_workers, episode_settings, prepare_output
from h2r.robot.ur_ik import follow_path, tcp_position
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig
from h2r.sim.human import Appearance, HumanBody, random_appearance
from h2r.sim.robot_scene import RobotScene
from h2r.sim.scene import render_image
from h2r.sim.skeleton import KEYPOINTS
from h2r.typed_config import to_dict
from tqdm import tqdm

PHASES = fmt.PHASES


class DemoConfigError(ValueError):
    """Settings that cannot produce demonstrations (a goal out of reach, a camera that misses the table...)."""


# -- planning ----------------------------------------------------------------------------------------------------
@dataclass
class Segment:
    start: np.ndarray
    end: np.ndarray
    duration: float
    phase: int


def _move(a, b, cfg, phase, speed_factor: float = 1.0) -> Segment:
    a, b = np.asarray(a, float), np.asarray(b, float)
    h = cfg.human
    # A minimum-jerk segment peaks at 1.875 x its mean speed.
    duration = max(h.min_segment_s, 1.875 * float(np.linalg.norm(b - a)) / (h.hand_speed * speed_factor))
    return Segment(a, b, duration, phase)


def sample_path(segments: list[Segment], fps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions [N, 3], phase [N] and time [N] sampled at fps along minimum-jerk segments (end included)."""
    ends = np.cumsum([s.duration for s in segments])
    total = float(ends[-1])
    times = np.arange(0.0, total + 1e-9, 1.0 / fps)
    if total - times[-1] > 0.5 / fps:
        times = np.r_[times, total]  # end exactly at the last waypoint
    pos, phase = np.zeros((len(times), 3)), np.zeros(len(times), np.int64)
    for i, t in enumerate(times):
        k = min(int(np.searchsorted(ends, t - 1e-12)), len(segments) - 1)
        seg = segments[k]
        s = np.clip((t - (ends[k] - seg.duration)) / seg.duration, 0.0, 1.0)
        pos[i] = seg.start + (seg.end - seg.start) * (10 * s**3 - 15 * s**4 + 6 * s**5)
        phase[i] = seg.phase
    return pos, phase, times


def block_height(cfg: RenderConfig) -> float:
    return cfg.scene.block_rest_height


def pick_place_segments(cfg: RenderConfig, start_xy, goal_xy, rng: np.random.Generator | None = None
                        ) -> list[Segment]:
    h, z = cfg.human, block_height(cfg)
    ready = np.asarray(h.ready_position, float)
    speed = 1.0
    if rng is not None:  # this person's habits: where the hand waits, how fast it moves
        ready = ready + (rng.normal(0.0, h.ready_jitter, 3) if h.ready_jitter > 0 else 0.0)
        speed = float(rng.uniform(*h.speed_range))
    start, goal = np.array([*start_xy, z]), np.array([*goal_xy, z])
    up_a, up_c = np.array([0, 0, h.approach_height]), np.array([0, 0, h.carry_height])
    reach, grasp, carry, place, withdraw = range(5)
    return [
        _move(ready, start + up_a, cfg, reach, speed),
        _move(start + up_a, start, cfg, reach, speed),
        Segment(start, start, h.grasp_s, grasp),
        _move(start, start + up_c, cfg, carry, speed),
        _move(start + up_c, goal + up_c, cfg, carry, speed),
        _move(goal + up_c, goal, cfg, place, speed),
        Segment(goal, goal, h.release_s, place),
        _move(goal, goal + up_a, cfg, withdraw, speed),
        _move(goal + up_a, ready, cfg, withdraw, speed),
    ]


def sample_goal(cfg: RenderConfig, rng: np.random.Generator, start_xy) -> tuple[float, float]:
    h = cfg.human
    for _ in range(1000):
        g = (float(rng.uniform(*h.goal_x)), float(rng.uniform(*h.goal_y)))
        if math.dist(g, start_xy) >= h.min_goal_distance:
            return g
    raise DemoConfigError(
        f"human.goal_x/goal_y {h.goal_x}/{h.goal_y}: no goal at least human.min_goal_distance "
        f"{h.min_goal_distance} m from the block start {tuple(start_xy)}; widen the goal region"
    )


def block_track(cfg: RenderConfig, hand: np.ndarray, phase: np.ndarray, start_xy, goal_xy) -> np.ndarray:
    """Block centre per frame: at the start until the grasp ends, in the hand while carried, then at the goal."""
    z = block_height(cfg)
    block = np.empty_like(hand)
    grasp_end = int(np.flatnonzero(phase == PHASES.index("grasp"))[-1])
    place_end = int(np.flatnonzero(phase == PHASES.index("place"))[-1])
    block[:grasp_end + 1] = (*start_xy, z)
    block[grasp_end + 1:place_end + 1] = hand[grasp_end + 1:place_end + 1]
    block[place_end + 1:] = (*goal_xy, z)
    return block


def random_segments(cfg: RenderConfig, rng: np.random.Generator, n_frames: int) -> list[Segment]:
    box = np.asarray(cfg.human.random_box, float)
    pts = [np.asarray(cfg.human.ready_position, float) if rng.uniform() < 0.3 else rng.uniform(box[:, 0], box[:, 1])]
    segs, total = [], 0.0
    while total * cfg.human.fps < n_frames + 1:
        nxt = rng.uniform(box[:, 0], box[:, 1])
        segs.append(_move(pts[-1], nxt, cfg, 0))
        pts.append(nxt)
        total += segs[-1].duration
    return segs


# -- the scene with both the person and the robot ----------------------------------------------------------------
class DemoScene:
    """One PyBullet client with the table scene, the UR10 (for reference renders) and the person."""

    def __init__(self, cfg: RenderConfig):
        self.cfg = cfg
        self.robot = RobotScene(cfg)
        self.client = self.robot.client
        self.human: HumanBody | None = None
        self._height = None

    def person(self, appearance: Appearance) -> HumanBody:
        """The person with this appearance (reloaded when the body height changes)."""
        if self.human is None or self._height != appearance.height:
            if self.human is not None:
                p.removeBody(self.human.body, physicsClientId=self.client)
            self.human = HumanBody(self.client, appearance, self.cfg.human.stand_position,
                                   mesh_detail=self.cfg.human.mesh_detail)
            self._height = appearance.height
        else:
            self.human.set_appearance(appearance)
        self.human.set_pose(self.human.relaxed())
        return self.human

    def show_robot(self, visible: bool) -> None:
        """Robot and pedestal in place (IK collision checks, reference renders), or the robot out of the client and
        the pedestal far below the floor (human frames: the same pixels as a robot moved away, without its mesh's
        cost, `RobotScene.unload_robot`). A robot loaded again has its joints at zero: its users set them."""
        c, scene = self.client, self.robot.scene
        if visible and self.robot.robot is None:
            self.robot.load_robot()
        elif not visible:
            self.robot.unload_robot()
        if scene.pedestal is not None:
            ped = self.cfg.robot.base_position[2] / 2
            p.resetBasePositionAndOrientation(scene.pedestal, (0, 0, ped if visible else ped - 50), (0, 0, 0, 1),
                                              physicsClientId=c)

    def close(self) -> None:
        self.robot.close()


def check_setup(scene: DemoScene, cfg: RenderConfig) -> None:
    """Fail early, with the reason, on settings that cannot give valid demonstrations."""
    h = cfg.human
    camera = Camera.from_config(cfg.camera, cfg.size)
    z = block_height(cfg)
    sx, sy = cfg.scene.table_size
    cx, cy = cfg.scene.table_center
    corners = [(gx, gy) for gx in h.goal_x for gy in h.goal_y]
    places = [(f"block location {tuple(loc)}", tuple(loc)) for loc in cfg.scene.block_locations]
    places += [(f"goal region corner {c} (human.goal_x/goal_y)", c) for c in corners]
    body = scene.person(random_appearance(np.random.default_rng(0), (h.height_range[0],) * 2, randomize=False))
    for name, (x, y) in places:
        if not (abs(x - cx) <= sx / 2 and abs(y - cy) <= sy / 2):
            raise DemoConfigError(f"{name} is off the table (centre {cfg.scene.table_center}, size "
                                  f"{cfg.scene.table_size})")
        if not camera.sees((x, y, z)):
            raise DemoConfigError(
                f"the camera (eye {tuple(cfg.camera.eye)}, target {tuple(cfg.camera.target)}, fov "
                f"{cfg.camera.fov_deg} deg) does not see the table: {name} projects outside the image; "
                "point camera.target at the table"
            )
        for height in (0.0, h.carry_height):
            target = (x, y, z + height)
            body.set_pose(body.relaxed())
            miss = body.reach(target, iterations=300)
            if miss > 0.01:
                raise DemoConfigError(
                    f"{name} is out of reach of the demonstrator (height {h.height_range[0]:.2f} m standing at "
                    f"{tuple(h.stand_position)}): the hand stops {miss * 100:.0f} cm short of {target}"
                )
        ik = follow_path(np.array([[x, y, z], [x, y, z + h.carry_height]]), scene.robot.base_pose_matrix(),
                         scene.robot.joint_space, scene.robot.spec.gripper_length, scene.robot.in_collision)
        if not ik.reachable.all():
            why = next(r for r in ik.reason if r)
            raise DemoConfigError(f"{name} is out of reach of the {cfg.robot.name}: {why}")


# -- rendering one sequence ------------------------------------------------------------------------------------
def _sequence_rng(seed: int, kind: int, index: int) -> np.random.Generator:
    return np.random.default_rng([seed, kind, index])


def _body_truth(body: HumanBody, camera: Camera, hand_path: np.ndarray):
    """Drive the body along the hand path; per-frame joints, keypoints and reach error."""
    n = len(hand_path)
    joints = np.zeros((n, len(body.joint_names)))
    kp3 = np.zeros((n, len(KEYPOINTS), 3))
    miss = np.zeros(n)
    for i, target in enumerate(hand_path):
        miss[i] = body.reach(target, iterations=60 if i == 0 else 25)
        joints[i], kp3[i] = body.q, body.keypoints()
    kp2 = camera.project(kp3.reshape(-1, 3)).reshape(n, len(KEYPOINTS), 2)
    return joints, kp3, kp2, miss


def render_sequence(scene: DemoScene, cfg: RenderConfig, seed: int, kind: str, index: int, out_dir: Path,
                    config_hash: str, split: str | None = None, reference: bool = True,
                    length: int | None = None, depth: bool = False) -> dict:
    """Render demo `index` (kind "demo") or random-motion sequence `index` (kind "random") into its folder; with
    `depth`, its depth frames too (`depth/`, 16-bit PNG millimetres: datasets/depth.py)."""
    h = cfg.human
    rng = _sequence_rng(seed, 0 if kind == "demo" else 1, index)
    settings = episode_settings(cfg, rng, index)
    appearance = random_appearance(rng, tuple(h.height_range), h.randomize_appearance)
    for part in ("shirt", "trousers"):
        colour = getattr(h, part)
        if colour is not None:
            appearance = replace(appearance, **{part: tuple(float(v) for v in colour)})
    env = settings["env_setting"]
    start_xy = tuple(cfg.scene.block_locations[env])
    if kind == "demo":
        goal_xy = sample_goal(cfg, rng, start_xy)
        hand, phase, times = sample_path(pick_place_segments(cfg, start_xy, goal_xy, rng), h.fps)
        block = block_track(cfg, hand, phase, start_xy, goal_xy)
    else:
        goal_xy = None
        n = length or h.random_episode_frames
        hand, _, times = sample_path(random_segments(cfg, rng, n), h.fps)
        hand, times = hand[:n], times[:n]
        phase = np.full(len(hand), -1)
        block = np.tile([*start_xy, block_height(cfg)], (len(hand), 1))
    n = len(hand)
    name = f"{kind}_{index:05d}"
    parent = out_dir / (fmt.DEMOS_DIR if kind == "demo" else fmt.RANDOM_DIR)
    final, tmp = parent / name, parent / f".{name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / fmt.RGB_DIR).mkdir(parents=True)
    if depth:
        (tmp / DEPTH_DIR).mkdir()

    camera, light = settings["camera"], settings["light"]
    view, proj = camera.view_matrix(), camera.projection_matrix()
    sc = scene.robot.scene
    sc.set_colors(settings["table_color"], settings["background_color"], settings["floor_color"])
    body = scene.person(appearance)
    joints, kp3, kp2, miss = _body_truth(body, camera, hand)

    truth = {
        "frame_in_sequence": np.arange(n), "time_s": times, "phase": phase, "hand_position": hand,
        "human_reach_error": miss, "keypoints_3d": kp3, "keypoints_2d": kp2,
        "keypoints_visible": np.zeros((n, len(KEYPOINTS)), bool), "human_joints": joints,
        "block_position": block, "block_quaternion_xyzw": np.tile([0.0, 0, 0, 1], (n, 1)),
        "camera_intrinsics": np.tile(camera.intrinsics(), (n, 1, 1)),
        "camera_extrinsics": np.tile(camera.extrinsics(), (n, 1, 1)),
    }
    robot = scene.robot
    if kind == "demo":
        # The robot must be in place for its IK collision checks: the previous sequence's human frames moved it
        # away, and without reference renders nothing brings it back.
        scene.show_robot(True)
        ik = follow_path(hand, robot.base_pose_matrix(), robot.joint_space, robot.spec.gripper_length,
                         robot.in_collision)
        truth["robot_joints_rad"] = ik.joints
        truth["robot_joints_norm"] = robot.joint_space.normalize(ik.joints)
        truth["reachable"] = ik.reachable
        truth["robot_tcp_position"] = tcp_position(ik.joints, robot.base_pose_matrix(), robot.spec.gripper_length)

    # Human frames: the robot and its pedestal are out of the scene.
    scene.show_robot(False)
    masks = np.zeros((n, cfg.size, cfg.size), bool)
    frames = []
    kernel = np.ones((3, 3), np.uint8)
    for i in range(n):
        body.set_pose(joints[i])
        p.resetBasePositionAndOrientation(sc.block, block[i], [0, 0, 0, 1], physicsClientId=scene.client)
        rgb, seg, *z = render_image(scene.client, camera, light, view, proj, depth=depth)
        if depth:
            write_depth_png(tmp / DEPTH_DIR / fmt.frame_name(i), z[0])
        masks[i] = seg == body.body
        grown = cv2.dilate(masks[i].astype(np.uint8), kernel).astype(bool)
        uv = np.floor(kp2[i]).astype(int)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < cfg.size) & (uv[:, 1] >= 0) & (uv[:, 1] < cfg.size)
        truth["keypoints_visible"][i] = inside & grown[np.clip(uv[:, 1], 0, cfg.size - 1),
                                                       np.clip(uv[:, 0], 0, cfg.size - 1)]
        write_png(tmp / fmt.RGB_DIR / fmt.frame_name(i), rgb[:, :, ::-1])
        frames.append(rgb)
    np.savez(tmp / fmt.MASKS, **fmt.pack_masks(masks))
    write_video(tmp / fmt.VIDEO, frames, h.fps)

    if kind == "demo" and reference:
        body.hide()
        scene.show_robot(True)
        (tmp / fmt.REFERENCE_DIR / fmt.RGB_DIR).mkdir(parents=True)
        ref_masks = np.zeros_like(masks)
        ref_frames = []
        for i in range(n):
            robot.set_joints(truth["robot_joints_rad"][i])
            p.resetBasePositionAndOrientation(sc.block, block[i], [0, 0, 0, 1], physicsClientId=scene.client)
            rgb, mask = robot.render(camera, light, view, proj)
            ref_masks[i] = mask
            write_png(tmp / fmt.REFERENCE_DIR / fmt.RGB_DIR / fmt.frame_name(i), rgb[:, :, ::-1])
            ref_frames.append(rgb)
        np.savez(tmp / fmt.REFERENCE_DIR / fmt.MASKS, **fmt.pack_masks(ref_masks))
        write_video(tmp / fmt.REFERENCE_VIDEO, ref_frames, h.fps)
        body.show()
    np.savez(tmp / fmt.TRUTH, **truth)
    steps = np.abs(np.diff(truth["robot_joints_rad"], axis=0)).max() if kind == "demo" and n > 1 else 0.0
    meta = {
        "format_version": fmt.FORMAT_VERSION, "name": name, "kind": kind, "index": index, "frames": n,
        "split": split, "env_setting": env, "block_start": list(start_xy),
        "goal": list(goal_xy) if goal_xy else None, "appearance": appearance.to_dict(),
        "duration_s": float(times[-1]), "config_hash": config_hash,
        "max_human_reach_error_m": float(miss.max()),
    }
    if kind == "demo":
        meta["unreachable_frames"] = int((~truth["reachable"]).sum())
        meta["max_reference_step_rad"] = float(steps)
    fmt.write_json_atomic(tmp / fmt.SEQUENCE_META, meta)
    if final.exists():
        shutil.rmtree(tmp)
    else:
        os.replace(tmp, final)
    return meta


# -- the whole dataset -------------------------------------------------------------------------------------------
def split_of(index: int, cfg: RenderConfig) -> str:
    k = cfg.human.test_every
    return "test" if k > 0 and index % k == k - 1 else "train"


# Human settings added after datasets were rendered, whose unset value (None) renders what was rendered before: left
# out of the hash while unset, so that those datasets still resume.
LATER_HUMAN_KEYS = ("shirt", "trousers")


def config_hash(cfg: RenderConfig, seed: int) -> str:
    d = to_dict(cfg)
    d["human"] = {k: v for k, v in d["human"].items() if not (k in LATER_HUMAN_KEYS and v is None)}
    blob = json.dumps({"cfg": d, "seed": seed, "format_version": fmt.FORMAT_VERSION,
                       "kind": fmt.KIND_HUMAN_DEMOS}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _existing(out_dir: Path, kind: str, index: int, chash: str, length: int | None) -> dict | None:
    folder = out_dir / (fmt.DEMOS_DIR if kind == "demo" else fmt.RANDOM_DIR) / f"{kind}_{index:05d}"
    meta_path = folder / fmt.SEQUENCE_META
    if not meta_path.is_file():
        return None
    meta = fmt.read_json(meta_path, "sequence metadata")
    fmt.check_version(meta, meta_path)
    if meta.get("config_hash") != chash:
        raise fmt.DatasetFormatError(
            f"{meta_path.parent}: rendered with other settings (config hash {meta.get('config_hash')}, expected "
            f"{chash} for this seed/config); use another --out folder"
        )
    if length is not None and meta.get("frames") != length:  # the last random sequence, for another count
        shutil.rmtree(meta_path.parent)
        return None
    return meta


def render_human_demos(cfg: RenderConfig, out_dir: Path, demos: int, random_frames: int, seed: int,
                       workers: int = 1, progress: bool = True, reference: bool = True, depth: bool = False) -> dict:
    """Render (or resume) the demonstrations and random human frames. Returns the manifest plus a run summary.
    One run per folder at a time (datasets/output_lock.py)."""

    check_workers(workers)
    with output_lock(Path(out_dir), "render human-demos"), fmt.temporaries_removed_when_full(Path(out_dir)):
        return _render_human_demos(cfg, Path(out_dir), demos, random_frames, seed, workers, progress, reference,
                                   depth)


def _render_human_demos(cfg: RenderConfig, out_dir: Path, demos: int, random_frames: int, seed: int,
                        workers: int, progress: bool, reference: bool, depth: bool = False) -> dict:

    if demos < 1:
        raise ValueError(f"--demos must be at least 1, found {demos}")
    if random_frames < 0:
        raise ValueError(f"--random-frames must be 0 or more, found {random_frames}")
    out_dir = Path(out_dir)
    ep = cfg.human.random_episode_frames
    n_random = -(-random_frames // ep) if random_frames else 0
    chash = config_hash(cfg, seed) + ("" if reference else "-noref") + ("-depth" if depth else "")

    def job_args(kind: str, i: int) -> tuple:
        """(split, reference, length, depth): the last random sequence is cut to give exactly random_frames."""
        if kind == "demo":
            return split_of(i, cfg), reference, None, depth
        return None, reference, min(ep, random_frames - i * ep), depth

    scene = DemoScene(cfg)
    try:
        check_setup(scene, cfg)
        prepare_output(out_dir)
        for sub in (fmt.DEMOS_DIR, fmt.RANDOM_DIR):
            (out_dir / sub).mkdir(exist_ok=True)
            for stale in (out_dir / sub).glob(".*.tmp-*"):
                shutil.rmtree(stale, ignore_errors=True)
        jobs = [("demo", d) for d in range(demos)] + [("random", r) for r in range(n_random)]
        metas = {job: _existing(out_dir, *job, chash, job_args(*job)[2]) for job in jobs}
        todo = [job for job in jobs if metas[job] is None]
        start = time.perf_counter()
        bar = tqdm(total=len(todo), unit="seq", desc=f"render human demos -> {out_dir}", disable=not progress)
        if workers <= 1:
            for kind, i in todo:
                metas[(kind, i)] = render_sequence(scene, cfg, seed, kind, i, out_dir, chash, *job_args(kind, i))
                bar.update(1)
    finally:
        scene.close()
    if workers > 1 and todo:
        jobs = {(kind, i): (cfg, seed, kind, i, out_dir, chash, *job_args(kind, i)) for kind, i in todo}
        for job, meta, _ in in_workers(DemoScene, cfg, render_sequence, jobs, workers):
            metas[job] = meta
            bar.update(1)
    bar.close()
    elapsed = time.perf_counter() - start
    demo_metas = [metas[("demo", d)] for d in range(demos)]
    random_metas = [metas[("random", r)] for r in range(n_random)]
    manifest = {
        "format_version": fmt.FORMAT_VERSION,
        "kind": fmt.KIND_HUMAN_DEMOS,
        "robot": cfg.robot.name,
        "joints": scene.robot.joint_space.to_dict(),
        "image_size": [cfg.size, cfg.size],
        "fps": cfg.human.fps,
        "seed": seed,
        "task": "pick_and_place",
        "phases": list(PHASES),
        "keypoints": list(KEYPOINTS),
        "human_joints": list(scene.human.joint_names) if scene.human else [],
        "demos": [{k: m[k] for k in ("name", "split", "frames", "env_setting", "block_start", "goal",
                                     "unreachable_frames", "max_reference_step_rad")} for m in demo_metas],
        "random": [{"name": m["name"], "frames": m["frames"]} for m in random_metas],
        "splits": {s: [m["name"] for m in demo_metas if m["split"] == s] for s in ("train", "test")},
        "demo_frames": int(sum(m["frames"] for m in demo_metas)),
        "random_frames": int(sum(m["frames"] for m in random_metas)),
        "unreachable_frames": int(sum(m["unreachable_frames"] for m in demo_metas)),
        "max_reference_step_rad": float(max(m["max_reference_step_rad"] for m in demo_metas)),
        "max_human_reach_error_m": float(max(m["max_human_reach_error_m"] for m in demo_metas + random_metas)),
        "env_settings": [list(loc) for loc in cfg.scene.block_locations],
        "reference_renders": reference,
        # depth frames beside the colour ones (`--depth=true`): folder, units, what the values are
        "depth": depth_manifest() if depth else None,
        "config_hash": chash,
        "config": to_dict(cfg),
    }
    fmt.write_json_atomic(out_dir / fmt.MANIFEST, manifest)
    if reference:
        write_preview(out_dir, manifest)
    rendered = sum(metas[j]["frames"] for j in todo)
    manifest["run"] = {"sequences": len(todo), "frames": rendered, "seconds": elapsed, "workers": workers}
    return manifest


def write_preview(out_dir: Path, manifest: dict, columns: int = 6) -> None:
    """Human frames (keypoints drawn) over their reference robot renders, for the first demo."""
    demo = out_dir / fmt.DEMOS_DIR / manifest["demos"][0]["name"]
    truth = np.load(demo / fmt.TRUTH)
    n = len(truth["phase"])
    picks = np.linspace(0, n - 1, min(columns, n)).astype(int)
    size = manifest["image_size"][0]
    zoom = max(1, 256 // size)
    top, bottom = [], []
    for i in picks:
        img = cv2.imread(str(demo / fmt.RGB_DIR / fmt.frame_name(int(i))))
        img = cv2.resize(img, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)
        for (u, v), vis in zip(truth["keypoints_2d"][i] * zoom, truth["keypoints_visible"][i], strict=True):
            cv2.circle(img, (int(u), int(v)), max(2, zoom), (0, 220, 255) if vis else (0, 0, 255), -1)
        cv2.putText(img, PHASES[int(truth["phase"][i])], (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1)
        top.append(img)
        ref = cv2.imread(str(demo / fmt.REFERENCE_DIR / fmt.RGB_DIR / fmt.frame_name(int(i))))
        bottom.append(cv2.resize(ref, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST))
    sheet = np.vstack([np.hstack(top), np.hstack(bottom)])
    write_png_atomic(out_dir / fmt.PREVIEW, sheet)
