"""Calibrate a camera for the pose route's metric mapping.

    python -m camera calibrate --images 'photos/*.jpg' --board 9x6 --square 0.025 --out camera.yaml \
        [--board-image table.jpg --board-origin 0.5,-0.3,0.72 --board-yaw 0] [--stand-position 0,0] [--fix-aspect]

`--images`: photos of a checkerboard from many angles (9x6: inner corners per row x per column; `--square` the side
of a square in metres) give the intrinsics and the lens distortion; the RMS reprojection error is printed.
`--board-image`: one photo, taken by the camera where it films the demonstrations, of the board lying flat on the
table with its first inner corner at `--board-origin` (robot frame, metres) and its first row along `--board-yaw`
degrees from the robot's +x: the camera's pose in the robot's frame (camera/calibrate.py gives the convention).
Without it, the file holds the intrinsics alone, and the metric route refuses it until a pose is added.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from h2r.camera import calibrate as cal
from h2r.datasets import format as fmt
from h2r.datasets.camera_file import CalibrationError, write_file


def _numbers(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != n or not all(np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"{what}: expected {n} numbers separated by commas, found {text!r}")
    return v


def _board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(x) for x in text.lower().split("x"))
    except ValueError:
        cols = rows = 0
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError(f"--board: expected the inner corners as COLSxROWS (e.g. 9x6), found {text!r}")
    return cols, rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m camera", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    c = sub.add_parser("calibrate", help="intrinsics from checkerboard photos, the pose from one photo on the table")
    c.add_argument("--images", required=True, help="a glob of checkerboard photos, quoted: 'photos/*.jpg'")
    c.add_argument("--board", type=_board, required=True, help="inner corners, COLSxROWS (e.g. 9x6)")
    c.add_argument("--square", type=float, required=True, help="the side of one square, metres")
    c.add_argument("--out", type=Path, required=True, help="the camera file to write (YAML)")
    c.add_argument("--board-image", type=Path, help="a photo of the board lying on the table, from the demo camera")
    c.add_argument("--board-origin", type=lambda s: _numbers(s, 3, "--board-origin"),
                   help="x,y,z of the board's first inner corner in the robot's frame (metres)")
    c.add_argument("--board-yaw", type=float, default=0.0, help="degrees from the robot's +x to the board's rows")
    c.add_argument("--board-square", type=float, help="the square of the board on the table, metres (default: "
                   "--square, the same board)")
    c.add_argument("--stand-position", type=lambda s: _numbers(s, 2, "--stand-position"), default=(0.0, 0.0),
                   help="x,y where the person stands (metres, robot frame)")
    c.add_argument("--fix-aspect", action="store_true", help="one focal length for x and y (square pixels)")
    args = p.parse_args(argv)
    if not (np.isfinite(args.square) and args.square > 0):
        p.error(f"--square must be the square's side in metres (above 0), found {args.square}")
    if args.board_square is not None and not (np.isfinite(args.board_square) and args.board_square > 0):
        p.error(f"--board-square must be the table board's square side in metres (above 0; leave it out for "
                f"--square's), found {args.board_square}")
    if not np.isfinite(args.board_yaw):
        p.error(f"--board-yaw must be an angle in degrees, found {args.board_yaw}")
    if (args.board_image is None) != (args.board_origin is None):
        p.error("--board-image and --board-origin go together (the photo, and where the board lies in it)")
    # Where the file goes, checked before any photo is read: a folder that exists, a path that is not one.
    if args.out.is_dir():
        p.error(f"--out {args.out}: is a folder; expected the camera file to write (e.g. {args.out / 'camera.yaml'})")
    if not args.out.parent.is_dir():
        p.error(f"--out {args.out}: its folder {args.out.parent} does not exist; create it first")
    try:
        fmt.check_writable(args.out.parent)
        intr = cal.intrinsics(args.images, args.board, args.square, args.fix_aspect)
        print(f"intrinsics from {len(intr.used)} of {len(intr.used) + len(intr.skipped)} photos "
              f"({intr.width}x{intr.height}): fx {intr.K[0, 0]:.2f}, fy {intr.K[1, 1]:.2f}, cx {intr.K[0, 2]:.2f}, "
              f"cy {intr.K[1, 2]:.2f}; RMS reprojection error {intr.rms_px:.3f} px (worst photo "
              f"{max(intr.per_view_px):.3f})", file=sys.stderr)
        for s in intr.skipped:
            print(f"  skipped {s}: the whole board is not found in it", file=sys.stderr)
        extra = {"reprojection_error_px": round(intr.rms_px, 4),
                 "board": {"inner_corners": list(args.board), "square_m": args.square, "photos": len(intr.used)}}
        if args.board_image is not None:
            shown = args.out.with_name(args.out.stem + ".board.png")
            T, err = cal.extrinsics(args.board_image, intr.K, intr.distortion, args.board,
                                    args.square if args.board_square is None else args.board_square,
                                    args.board_origin, args.board_yaw, annotated=shown)
            calib = cal.calibration(intr, T, args.stand_position, str(args.out))
            print(f"pose from {args.board_image}: camera at {np.round(calib.eye, 3).tolist()} m in the robot's frame; "
                  f"the board's corners reproject within {err:.3f} px (RMS). Check {shown}: the circled corner must be "
                  "at --board-origin and the arrow along --board-yaw", file=sys.stderr)
            extra["board"].update(origin=list(args.board_origin), yaw_deg=args.board_yaw,
                                  pose_photo=str(args.board_image))
            write_file(calib, args.out, extra)
        else:
            write_file(None, args.out, extra, intrinsics=(intr.K, intr.distortion, intr.width, intr.height))
        print(args.out)
        return 0
    except (CalibrationError, PermissionError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not fmt.out_of_space(exc):
            raise
        print(f"error: {fmt.no_space_message(args.out.parent, exc=exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
