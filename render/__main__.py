"""Command line of the renderers.

    python -m render robot --out DIR --frames N --size PX --workers K --seed S [--shard I/N]
                           [--config configs/render/default.yaml] [--section.key=value ...]
    python -m render human-demos --out DIR --demos N --size PX --seed S [--random-frames M] [--workers K]
                                 [--reference=false] [--config ...] [--section.key=value ...]
    python -m render merge DIR
    python -m render check DIR          # read every frame and label; exit 2 naming the first bad one
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from h2r.datasets import camera_file
from h2r.datasets import format as fmt
from h2r.datasets.check import check_dataset
from h2r.datasets.format import DatasetFormatError
from h2r.datasets.output_lock import OutputLocked, output_lock
from h2r.datasets.video import VideoError
from h2r.render.human_demos import DemoConfigError, render_human_demos
from h2r.render.motion import UnsatisfiableMotionError
from h2r.render.robot_dataset import merge as merge_parts
from h2r.render.robot_dataset import render_dataset
from h2r.robot.assets import RobotAssetError
from h2r.sim.config import RenderConfig
from h2r.typed_config import ConfigError, load

from h2r import typed_config

DEFAULT_CONFIG = Path(__file__).resolve().parent.parent / "configs" / "render" / "default.yaml"


def _shard(text: str) -> tuple[int, int]:
    try:
        i, n = (int(v) for v in text.split("/"))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected I/N such as 0/4, found '{text}'") from exc
    if not 0 <= i < n:
        raise argparse.ArgumentTypeError(f"expected 0 <= I < N in I/N, found '{text}'")
    return i, n


def _summary(manifest: dict, out: Path) -> str:
    run = manifest.get("run", {})
    lines = [
        f"robot dataset: {out}",
        f"  {manifest['frames']} frames of {manifest['robot']} at {manifest['image_size'][0]}x"
        f"{manifest['image_size'][1]}, {manifest['frames'] // manifest['episode_frames']} episodes of "
        f"{manifest['episode_frames']} frames, {len(manifest['env_settings'])} environment settings",
        f"  joints: {', '.join(manifest['joints']['names'])}",
        f"  shards present: {len(manifest['shards'])}/{manifest['num_shards']}"
        + ("" if manifest["complete"] else "  (incomplete: render the other --shard parts, then `merge`)"),
    ]
    if run:
        fps = run["rendered_frames"] / run["seconds"] if run["seconds"] > 0 else 0.0
        lines.append(f"  this run: {run['rendered_frames']} frames in {run['seconds']:.1f} s ({fps:.1f} frames/s, "
                     f"{run['workers']} worker(s), peak {run['peak_rss_mb_per_worker']:.0f} MB per worker)")
    if manifest["complete"]:
        lines.append(f"  preview: {out / 'preview.png'}   format: datasets/FORMAT.md")
    return "\n".join(lines)


def _human_summary(manifest: dict, out: Path) -> str:
    run = manifest.get("run", {})
    demos = manifest["demos"]
    lines = [
        f"human demonstrations: {out}",
        f"  {len(demos)} pick-and-place demos ({manifest['demo_frames']} frames at {manifest['fps']:g} fps, "
        f"{manifest['image_size'][0]}x{manifest['image_size'][1]}): {len(manifest['splits']['train'])} train, "
        f"{len(manifest['splits']['test'])} test",
        f"  {manifest['random_frames']} frames of random human motion",
        f"  reference UR10: {manifest['unreachable_frames']} of {manifest['demo_frames']} frames unreachable; "
        f"largest joint step between frames {manifest['max_reference_step_rad']:.3f} rad; hand IK error at most "
        f"{manifest['max_human_reach_error_m'] * 1000:.1f} mm",
    ]
    if run and run["seconds"] > 0:
        lines.append(f"  this run: {run['sequences']} sequences, {run['frames']} frames in {run['seconds']:.1f} s "
                     f"({run['frames'] / run['seconds']:.1f} frames/s, {run['workers']} worker(s))")
    if manifest.get("reference_renders", True):
        lines.append(f"  preview: {out / 'preview.png'}   format: datasets/FORMAT.md")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m render", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    robot = sub.add_parser("robot", help="render joint-labelled UR10 random-motion frames")
    robot.add_argument("--out", required=True, type=Path, help="dataset folder (created; resumable)")
    robot.add_argument("--frames", type=int, default=12000, help="number of frames (the paper used 12,000)")
    robot.add_argument("--size", type=int, default=None, help="image side in pixels (default: the config's)")
    robot.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="render processes")
    robot.add_argument("--seed", type=int, default=0)
    robot.add_argument("--shard", type=_shard, default=(0, 1), metavar="I/N",
                       help="render only the I-th of N disjoint parts (merge them with `merge`)")
    robot.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="render config YAML")
    robot.add_argument("--camera", type=Path, help="film from this camera file (datasets/camera_file.py: a "
                       "calibration, OpenCV or ROS file with its pose, or a look-at file)")
    robot.add_argument("--depth", type=typed_config.parse_bool, default=False, metavar="true|false",
                       help="write each frame's depth too (a shard's depth/ beside its rgb/, 16-bit PNG millimetres)")
    robot.add_argument("--quiet", action="store_true", help="no progress bar")
    human = sub.add_parser("human-demos", help="render pick-and-place demos by a synthetic person, with ground truth")
    human.add_argument("--out", required=True, type=Path, help="dataset folder (created; resumable)")
    human.add_argument("--demos", type=int, default=20, help="pick-and-place demonstrations (the paper: 20)")
    human.add_argument("--random-frames", type=int, default=500,
                       help="frames of random human motion for the human image domain (the paper: 500)")
    human.add_argument("--size", type=int, default=None, help="image side in pixels (default: the config's)")
    human.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="render processes")
    human.add_argument("--seed", type=int, default=0)
    human.add_argument("--reference", type=typed_config.parse_bool, default=True, metavar="true|false",
                       help="render the reference UR10 at the person's poses (false: the reference joints are still "
                            "computed, not drawn)")
    human.add_argument("--depth", type=typed_config.parse_bool, default=False, metavar="true|false",
                       help="write each sequence's depth frames too (depth/, 16-bit PNG millimetres, aligned to rgb/: "
                            "what an RGB-D camera gives)")
    human.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="render config YAML")
    human.add_argument("--camera", type=Path, help="film from this camera file (as render robot's)")
    human.add_argument("--quiet", action="store_true", help="no progress bar")
    merge = sub.add_parser("merge", help="write the manifest of a folder assembled from --shard parts")
    merge.add_argument("dir", type=Path)
    check = sub.add_parser("check", help="read every frame and label of a dataset; report the first bad one")
    check.add_argument("dir", type=Path)
    check.add_argument("--quiet", action="store_true", help="no progress bar")
    # Render config settings are given as in every command, `--section.key=value` (configs/render/default.yaml).
    args, dotted = typed_config.parse_with_settings(parser, argv)
    if dotted and args.command not in ("robot", "human-demos"):
        parser.error(f"unrecognised arguments: {' '.join(dotted)} ({args.command} takes no config settings)")

    try:
        if args.command == "check":

            found = check_dataset(args.dir, progress=not args.quiet)
            print(f"{args.dir}: every frame and label read, none bad ({found})")
            return 0
        if args.command == "merge":

            with output_lock(args.dir, "render merge"):
                print(_summary(merge_parts(args.dir), args.dir))
            return 0
        camera = camera_file.render_settings(camera_file.from_file(args.camera)) if args.camera else []
        overrides = camera + dotted + ([f"size={args.size}"] if args.size is not None else [])
        cfg = load(RenderConfig, args.config, overrides)
        if args.command == "human-demos":

            manifest = render_human_demos(cfg, args.out, args.demos, args.random_frames, args.seed, args.workers,
                                          progress=not args.quiet, reference=args.reference, depth=args.depth)
            print(_human_summary(manifest, args.out))
            return 0

        manifest = render_dataset(cfg, args.out, args.frames, args.seed, args.workers, args.shard,
                                  progress=not args.quiet, depth=args.depth)
        print(_summary(manifest, args.out))
        return 0
    except (ConfigError, RobotAssetError, UnsatisfiableMotionError, DatasetFormatError, PermissionError,
            DemoConfigError, VideoError, ValueError, OutputLocked) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not fmt.out_of_space(exc):
            raise
        where = args.out if hasattr(args, 'out') else args.dir
        print(f"error: {fmt.no_space_message(where, exc=exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
