"""Writing the joint-labelled robot dataset: episodes -> shards -> worker processes -> a manifest.

Determinism: episode e draws everything (start pose, waypoints, randomisation, environment setting) from
`np.random.default_rng([seed, e])`, so a frame's content depends only on the seed and its index, never on the
number of workers, the shard split, or which machine rendered it. Shards are consecutive runs of episodes;
each is rendered into a hidden temporary folder and renamed into place when complete, so a killed run leaves
only whole shards, and a re-run skips them. `--shard I/N` renders the shards with index % N == I; copying the
parts into one folder and running `python -m render merge DIR` (or the same full command again) writes the
same manifest one run would have.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from h2r.datasets import format as fmt
from h2r.datasets.depth import DEPTH_DIR, write_depth_png
from h2r.datasets.depth import manifest_entry as depth_manifest
from h2r.datasets.images import write_png, write_png_atomic
from h2r.datasets.output_lock import output_lock
from h2r.render.motion import random_trajectory
from h2r.render.parallel import in_workers
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig
from h2r.sim.robot_scene import RobotScene, rotate_direction
from h2r.sim.scene import Light
from h2r.typed_config import from_dict, to_dict
from tqdm import tqdm


@dataclass(frozen=True)
class Plan:
    frames: int
    seed: int
    cfg: RenderConfig
    depth: bool = False  # depth frames beside the colour ones (depth/, datasets/depth.py)

    @property
    def episode_frames(self) -> int:
        return self.cfg.motion.episode_frames

    @property
    def num_shards(self) -> int:
        return -(-self.frames // self.cfg.shard_frames)

    def shard_range(self, shard: int) -> range:
        start = shard * self.cfg.shard_frames
        return range(start, min(self.frames, start + self.cfg.shard_frames))

    def config_hash(self) -> str:
        cfg = {k: v for k, v in to_dict(self.cfg).items() if k != "human"}  # robot frames do not use it
        blob = json.dumps({"cfg": cfg, "seed": self.seed, "frames": self.frames, "format_version": fmt.FORMAT_VERSION,
                           **({"depth": True} if self.depth else {})}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def episode_settings(cfg: RenderConfig, rng: np.random.Generator, episode: int) -> dict:
    """Per-episode environment setting, camera, light and colours (drawn in a fixed order)."""
    r = cfg.randomize
    n_env = len(cfg.scene.block_locations)
    camera = Camera.from_config(cfg.camera, cfg.size, rng, r.camera_position, r.camera_target)
    light_dir = rotate_direction(cfg.light.direction, rng, r.light_direction_deg) if r.light_direction_deg > 0 \
        else tuple(cfg.light.direction)
    gain = np.clip(1.0 + rng.normal(0.0, r.light_color, 3), 0.3, 1.5) if r.light_color > 0 else np.ones(3)
    light_color = tuple(float(v) for v in np.clip(np.asarray(cfg.light.color) * gain, 0, 1))

    def jitter(rgb, std):
        return tuple(float(v) for v in np.clip(np.asarray(rgb) + (rng.normal(0, std, 3) if std > 0 else 0), 0, 1))

    return {
        "env_setting": episode % n_env,  # balanced over the settings, as the paper's six
        "camera": camera,
        "light": Light(light_dir, light_color, cfg.light.distance, cfg.light.ambient, cfg.light.diffuse,
                       cfg.light.specular, cfg.light.shadow),
        "table_color": jitter(cfg.scene.table_color, r.table_color),
        "background_color": jitter(cfg.scene.background_color, r.background_color),
        "floor_color": jitter(cfg.scene.floor_color, r.background_color),
    }


def render_shard(scene: RobotScene, plan: Plan, shard: int, out_dir: Path) -> dict:
    """Render one shard into `out_dir/shards/shard_XXXXX` (via a temporary folder). Returns its metadata."""
    cfg = plan.cfg
    final = out_dir / fmt.SHARDS_DIR / fmt.shard_name(shard)
    tmp = out_dir / fmt.SHARDS_DIR / f".{fmt.shard_name(shard)}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / fmt.RGB_DIR).mkdir(parents=True)
    if plan.depth:
        (tmp / DEPTH_DIR).mkdir()

    indices = plan.shard_range(shard)
    n = len(indices)
    dof = scene.joint_space.dof
    labels = {
        "frame_index": np.zeros(n, np.int64),
        "episode": np.zeros(n, np.int64),
        "frame_in_episode": np.zeros(n, np.int64),
        "env_setting": np.zeros(n, np.int64),
        "joints_rad": np.zeros((n, dof)),
        "joints_norm": np.zeros((n, dof)),
        "ee_position": np.zeros((n, 3)),
        "ee_quaternion_xyzw": np.zeros((n, 4)),
        "tcp_position": np.zeros((n, 3)),
        "block_position": np.zeros((n, 3)),
        "camera_intrinsics": np.zeros((n, 3, 3)),
        "camera_extrinsics": np.zeros((n, 4, 4)),
        "light_direction": np.zeros((n, 3)),
        "light_color": np.zeros((n, 3)),
    }
    masks = np.zeros((n, cfg.size, cfg.size), bool)
    i = 0
    first_episode = indices.start // plan.episode_frames
    last_episode = (indices.stop - 1) // plan.episode_frames
    for episode in range(first_episode, last_episode + 1):
        rng = np.random.default_rng([plan.seed, episode])
        settings = episode_settings(cfg, rng, episode)
        ep_start = episode * plan.episode_frames
        ep_len = min(plan.episode_frames, plan.frames - ep_start)
        traj = random_trajectory(scene.joint_space, ep_len, cfg.motion, rng, scene.in_collision,
                                 (scene.base_pose_matrix(), scene.spec.gripper_length))
        block = scene.scene.place_block(settings["env_setting"])
        scene.scene.set_colors(settings["table_color"], settings["background_color"], settings["floor_color"])
        camera, light = settings["camera"], settings["light"]
        view, proj = camera.view_matrix(), camera.projection_matrix()
        K, E = camera.intrinsics(), camera.extrinsics()
        for k, q in enumerate(traj):
            index = ep_start + k
            if index not in indices:
                continue
            scene.set_joints(q)
            rgb, mask, *z = scene.render(camera, light, view, proj, depth=plan.depth)
            name = fmt.frame_name(index)
            write_png(tmp / fmt.RGB_DIR / name, rgb[:, :, ::-1])
            if plan.depth:
                write_depth_png(tmp / DEPTH_DIR / name, z[0])
            masks[i] = mask
            pos, quat = scene.link_pose(scene.flange)
            labels["frame_index"][i], labels["episode"][i], labels["frame_in_episode"][i] = index, episode, k
            labels["env_setting"][i] = settings["env_setting"]
            labels["joints_rad"][i] = q
            labels["joints_norm"][i] = scene.joint_space.normalize(q)
            labels["ee_position"][i], labels["ee_quaternion_xyzw"][i] = pos, quat
            labels["tcp_position"][i] = scene.link_pose(scene.tcp)[0]
            labels["block_position"][i] = block
            labels["camera_intrinsics"][i], labels["camera_extrinsics"][i] = K, E
            labels["light_direction"][i], labels["light_color"][i] = light.direction, light.color
            i += 1
    assert i == n, (i, n)
    np.savez(tmp / fmt.LABELS, **labels)
    np.savez(tmp / fmt.MASKS, **fmt.pack_masks(masks))
    meta = {"format_version": fmt.FORMAT_VERSION, "shard": shard, "frames": n, "first_frame": indices.start,
            "config_hash": plan.config_hash()}
    fmt.write_json_atomic(tmp / fmt.SHARD_META, meta)
    if final.exists():  # another process finished the same shard first; its copy is identical
        shutil.rmtree(tmp)
    else:
        os.replace(tmp, final)
    return meta


def _finished_shards(out_dir: Path, plan: Plan) -> set[int]:
    done = set()
    shards_dir = out_dir / fmt.SHARDS_DIR
    for d in sorted(shards_dir.glob("shard_*")) if shards_dir.is_dir() else []:
        meta = fmt.read_json(d / fmt.SHARD_META, "shard metadata")
        fmt.check_version(meta, d / fmt.SHARD_META)
        if meta.get("config_hash") != plan.config_hash():
            raise fmt.DatasetFormatError(
                f"{d}: this shard was rendered with other settings (config hash {meta.get('config_hash')}, "
                f"expected {plan.config_hash()} for these frames/seed/config); use another --out folder"
            )
        done.add(int(meta["shard"]))
    return done


def prepare_output(out_dir: Path) -> None:
    """Create the output folder, check it is writable, refuse another format version, drop stale temp shards."""
    manifest = out_dir / fmt.MANIFEST
    if manifest.exists():
        fmt.check_version(fmt.read_json(manifest, "manifest"), manifest)
    fmt.check_writable(out_dir / fmt.SHARDS_DIR)
    try:
        (out_dir / fmt.SHARDS_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PermissionError(f"output folder {out_dir} is not writable: {exc.strerror or exc}") from exc
    for stale in (out_dir / fmt.SHARDS_DIR).glob(".shard_*.tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)


def write_manifest(out_dir: Path, plan: Plan, joint_space_dict: dict) -> dict:
    done = _finished_shards(out_dir, plan)
    manifest = {
        "format_version": fmt.FORMAT_VERSION,
        "kind": fmt.KIND_ROBOT_FRAMES,
        "robot": plan.cfg.robot.name,
        "joints": joint_space_dict,
        "image_size": [plan.cfg.size, plan.cfg.size],
        "frames": plan.frames,
        "seed": plan.seed,
        "episode_frames": plan.episode_frames,
        "fps": plan.cfg.motion.fps,
        "num_shards": plan.num_shards,
        "shards": [fmt.shard_name(s) for s in sorted(done)],
        "complete": len(done) == plan.num_shards,
        "env_settings": [list(loc) for loc in plan.cfg.scene.block_locations],
        "depth": depth_manifest() if plan.depth else None,  # each shard's depth/ beside its rgb/ (`--depth=true`)
        "config_hash": plan.config_hash(),
        "config": to_dict(plan.cfg),
    }
    fmt.write_json_atomic(out_dir / fmt.MANIFEST, manifest)
    return manifest


def render_dataset(cfg: RenderConfig, out_dir: Path, frames: int, seed: int, workers: int = 1,
                   shard_part: tuple[int, int] = (0, 1), progress: bool = True, depth: bool = False) -> dict:
    """Render (or resume) a robot dataset; with `depth`, each frame's depth too (depth/, 16-bit PNG millimetres).
    Returns the manifest plus a `run` summary. One run per folder at a time (datasets/output_lock.py): a second is
    refused while the first is alive."""
    check_workers(workers)
    with output_lock(Path(out_dir), "render robot"), fmt.temporaries_removed_when_full(Path(out_dir)):
        return _render_dataset(cfg, Path(out_dir), frames, seed, workers, shard_part, progress, depth)


def check_workers(workers: int) -> None:
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"--workers must be a whole number of processes, at least 1; found {workers!r}")


def _render_dataset(cfg: RenderConfig, out_dir: Path, frames: int, seed: int, workers: int,
                    shard_part: tuple[int, int], progress: bool, depth: bool = False) -> dict:

    if frames < 1:
        raise ValueError(f"--frames must be at least 1, found {frames}")
    part, parts = shard_part
    if not 0 <= part < parts:
        raise ValueError(f"--shard {part}/{parts}: expected I/N with 0 <= I < N")
    out_dir = Path(out_dir)
    plan = Plan(frames, seed, cfg, depth)
    # The scene is built before anything is written, so a bad robot, URDF or joint limit fails first; a
    # single-worker run then renders with it, and a multi-worker run closes it before starting the pool.
    with RobotScene(cfg) as scene:
        joint_space = scene.joint_space.to_dict()
        random_trajectory(scene.joint_space, 2, cfg.motion, np.random.default_rng([seed, 0]), scene.in_collision,
                          (scene.base_pose_matrix(), scene.spec.gripper_length))
        prepare_output(out_dir)
        finished = _finished_shards(out_dir, plan)
        todo = [s for s in range(plan.num_shards) if s % parts == part and s not in finished]
        total = sum(len(plan.shard_range(s)) for s in todo)
        start = time.perf_counter()
        peak_mb = 0.0
        bar = tqdm(total=total, unit="frame", desc=f"render robot -> {out_dir}", disable=not progress)
        if workers <= 1:

            for s in todo:
                render_shard(scene, plan, s, out_dir)
                bar.update(len(plan.shard_range(s)))
            peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        scene.close()
    if workers > 1 and todo:
        jobs = {s: (plan, s, out_dir) for s in todo}
        for _, meta, worker_mb in in_workers(RobotScene, cfg, render_shard, jobs, workers):
            peak_mb = max(peak_mb, worker_mb)
            bar.update(meta["frames"])
    bar.close()
    elapsed = time.perf_counter() - start
    manifest = write_manifest(out_dir, plan, joint_space)
    if manifest["complete"]:
        _write_preview(out_dir, manifest)
    manifest["run"] = {"rendered_frames": total, "seconds": elapsed, "workers": workers,
                       "peak_rss_mb_per_worker": peak_mb}
    return manifest


def _write_preview(out_dir: Path, manifest: dict, count: int = 16) -> None:
    """A 4x4 contact sheet of evenly spaced frames, for a first look at what was rendered."""
    frames = manifest["frames"]
    shard_frames = manifest["config"]["shard_frames"]
    picks = np.linspace(0, frames - 1, min(count, frames)).astype(int)
    tiles = []
    for idx in picks:
        shard = fmt.shard_name(int(idx) // shard_frames)
        img = cv2.imread(str(out_dir / fmt.SHARDS_DIR / shard / fmt.RGB_DIR / fmt.frame_name(int(idx))))
        tiles.append(img)
    while len(tiles) % 4:
        tiles.append(np.zeros_like(tiles[0]))
    rows = [np.hstack(tiles[r:r + 4]) for r in range(0, len(tiles), 4)]
    write_png_atomic(out_dir / fmt.PREVIEW, np.vstack(rows))


def merge(out_dir: Path) -> dict:
    """Write the manifest of a folder assembled from `--shard I/N` parts; checks the parts agree."""

    out_dir = Path(out_dir)
    shards = sorted((out_dir / fmt.SHARDS_DIR).glob("shard_*"))
    if not shards:
        raise fmt.DatasetFormatError(f"{out_dir}: expected {fmt.SHARDS_DIR}/shard_* folders to merge, found none")
    manifest_path = out_dir / fmt.MANIFEST
    manifest = fmt.read_json(manifest_path, "manifest")
    fmt.check_version(manifest, manifest_path)
    cfg = from_dict(RenderConfig, manifest["config"], str(manifest_path))
    plan = Plan(manifest["frames"], manifest["seed"], cfg, bool(manifest.get("depth")))
    result = write_manifest(out_dir, plan, manifest["joints"])
    if result["complete"]:
        _write_preview(out_dir, result)
    return result
