"""Benchmark of the robot renderer (a script, not a test): prints a table and writes JSON.

    python bench/render_speed.py [--out bench/results/render_speed.json] [--frames 12000]

Measures, at 128x128 on this machine:
  raw        getCameraImage alone on the same scene (joints set outside the timer), frames/s
  pipeline   `render_dataset` with 1 worker (motion, collision checks, PNG writes, labels), frames/s and / raw
  2 workers  the same with 2 worker processes, and the speed-up over 1
  full set   the paper's 12,000 frames with 2 workers, seconds; peak memory per worker
  meshes     raw frames/s and mean pixel difference of mesh_detail 1.0 vs the default
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from h2r.render.robot_dataset import render_dataset
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig
from h2r.sim.robot_scene import RobotScene
from h2r.sim.scene import Light, render_image
from h2r.typed_config import load

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "render" / "default.yaml"


def free_poses(scene: RobotScene, n: int, seed: int = 0) -> list[np.ndarray]:
    rng, poses = np.random.default_rng(seed), []
    while len(poses) < n:
        q = scene.joint_space.sample(rng)
        if not scene.in_collision(q):
            poses.append(q)
    return poses


def raw_rate(cfg: RenderConfig, poses: list[np.ndarray]) -> tuple[float, list[np.ndarray]]:
    with RobotScene(cfg) as scene:
        cam, light = Camera.from_config(cfg.camera, cfg.size), Light.from_config(cfg.light)
        view, proj = cam.view_matrix(), cam.projection_matrix()
        images, elapsed = [], 0.0
        for q in poses:
            scene.set_joints(q)
            t = time.perf_counter()
            rgb, _ = render_image(scene.client, cam, light, view, proj)
            elapsed += time.perf_counter() - t
            images.append(rgb)
    return len(poses) / elapsed, images


def pipeline(cfg: RenderConfig, frames: int, workers: int) -> dict:
    out = Path(tempfile.mkdtemp(prefix="h2r-bench-"))
    try:
        run = render_dataset(cfg, out / "ds", frames, seed=0, workers=workers, progress=False)["run"]
    finally:
        shutil.rmtree(out, ignore_errors=True)
    return {"frames": frames, "seconds": run["seconds"], "fps": frames / run["seconds"],
            "peak_rss_mb_per_worker": run["peak_rss_mb_per_worker"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("bench/results/render_speed.json"))
    ap.add_argument("--frames", type=int, default=12000, help="size of the full-set run")
    ap.add_argument("--pipeline-frames", type=int, default=2400)
    ap.add_argument("--raw-frames", type=int, default=400)
    args = ap.parse_args()

    cfg = load(RenderConfig, CONFIG, ["size=128"])
    with RobotScene(cfg) as scene:
        poses = free_poses(scene, args.raw_frames)
    raw, default_imgs = raw_rate(cfg, poses)
    full_cfg = load(RenderConfig, CONFIG, ["size=128", "robot.mesh_detail=1.0"])
    raw_full, full_imgs = raw_rate(full_cfg, poses[:100])
    pairs = zip(default_imgs[:100], full_imgs, strict=True)
    pixel_diff = float(np.mean([np.abs(a.astype(int) - b.astype(int)).mean() for a, b in pairs]))

    one = pipeline(cfg, args.pipeline_frames, 1)
    two = pipeline(cfg, args.pipeline_frames, 2)
    full = pipeline(cfg, args.frames, 2)

    result = {
        "machine": {"cpus": __import__("os").cpu_count(), "platform": platform.platform(),
                    "python": platform.python_version()},
        "size": 128,
        "mesh_detail": cfg.robot.mesh_detail,
        "raw_getCameraImage_fps": raw,
        "pipeline_1_worker": one,
        "pipeline_over_raw": one["fps"] / raw,
        "pipeline_2_workers": two,
        "speedup_2_over_1": two["fps"] / one["fps"],
        "full_set_2_workers": full,
        "raw_fps_mesh_detail_1.0": raw_full,
        "mean_abs_pixel_diff_detail_vs_full_0_255": pixel_diff,
    }
    rows = [
        ("raw getCameraImage (1 process)", f"{raw:.1f} frames/s"),
        ("pipeline, 1 worker", f"{one['fps']:.1f} frames/s  ({one['fps'] / raw:.2f} of raw; target >= 0.85)"),
        ("pipeline, 2 workers", f"{two['fps']:.1f} frames/s  ({two['fps'] / one['fps']:.2f}x one; target >= 1.7)"),
        (f"{args.frames} frames, 2 workers", f"{full['seconds']:.1f} s  (target <= 360 s)"),
        ("peak memory per worker", f"{full['peak_rss_mb_per_worker']:.0f} MB"),
        ("raw, full-detail meshes", f"{raw_full:.1f} frames/s ({raw / raw_full:.1f}x slower than default)"),
        ("default vs full-detail image", f"mean |diff| {pixel_diff:.2f} / 255 per channel"),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"\nrenderer benchmark at 128x128, mesh_detail {cfg.robot.mesh_detail}, {result['machine']['cpus']} CPUs")
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_suffix(".tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    tmp.replace(args.out)
    print(f"\nwritten: {args.out}")


if __name__ == "__main__":
    main()
