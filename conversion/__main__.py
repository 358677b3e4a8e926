"""Commands on converted demos.

    python -m conversion lerobot CONVERTED_DIR --out DATASET_DIR [--task "pick up the block and place it"]
                                 [--images render|translated|both] [--fps N]

`lerobot`: every demo `convert.py` wrote under CONVERTED_DIR becomes one episode of a LeRobot dataset (format
v3.0, conversion/lerobot.py): the robot's joints as `observation.state`, the next frame's as `action`, the robot
re-rendered (render) and/or G(x) (translated) as videos.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from h2r.conversion import outputs
from h2r.conversion.lerobot import IMAGES, ExportError, export
from h2r.datasets.format import DatasetFormatError
from h2r.datasets.output_lock import OutputLocked, output_lock
from h2r.datasets.video import VideoError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m conversion", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    le = sub.add_parser("lerobot", help="converted demos -> a LeRobot dataset (v3.0)")
    le.add_argument("converted", type=Path, help="a convert.py output folder")
    le.add_argument("--out", type=Path, required=True, help="the dataset folder to write (must be new or empty)")
    le.add_argument("--task", default="pick up the block and place it", help="the episodes' task description")
    le.add_argument("--images", default="render", choices=list(IMAGES),
                    help="render: the robot executing the trajectory; translated: G(x); both")
    le.add_argument("--fps", type=float, help="the dataset's frame rate (default: the demos' own)")
    le.add_argument("--data-file-mb", type=float, default=100.0,
                    help="a data file takes no further episode once this large (LeRobot's default: 100)")
    le.add_argument("--video-file-mb", type=float, default=200.0,
                    help="a video file takes no further episode once this large (LeRobot's default: 200)")
    le.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    try:
        with output_lock(args.out, "python -m conversion lerobot"):
            info = export(args.converted, args.out, args.task, args.images, args.fps, progress=not args.quiet,
                          data_mb=args.data_file_mb, video_mb=args.video_file_mb)
    except (ExportError, outputs.TrajectoryError, DatasetFormatError, VideoError, OutputLocked, PermissionError,
            OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: LeRobot dataset {info['codebase_version']}, {info['total_episodes']} episodes, "
          f"{info['total_frames']} frames at {info['fps']:g} fps, cameras "
          f"{[k for k, v in info['features'].items() if v['dtype'] == 'video']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
