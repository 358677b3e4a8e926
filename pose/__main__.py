"""The pose route's own commands.

    python -m pose train --data data/demo/pose_train --out runs/pose_estimator/estimator.pt [--steps=3000 ...]
    python -m pose estimate --input data/demo/human --out runs/landmarks [--estimator mediapipe]

`train` fits the synthetic keypoint estimator (pose/keypoint_net.py) on a human-demos dataset of random motion
(`python -m render human-demos --random-frames N`); any KeypointNetConfig field can be overridden as
`--field=value`, the dialect of train.py. `estimate` runs an estimator on demos or videos and writes, per
sequence, the landmarks (NPZ) and, on a demos dataset, their error against the ground truth (JSON).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from h2r.checkpoints import CheckpointError
from h2r.datasets import camera_file as calibration
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import load_truth
from h2r.datasets.sequences import open_sequences
from h2r.datasets.video import VideoError
from h2r.pose.estimators import ESTIMATORS, EstimatorError, keypoint_errors, load_estimator
from h2r.pose.keypoint_net import KeypointNetConfig
from h2r.pose.keypoint_net import train as fit

from h2r import compute, typed_config


def parse(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    p = argparse.ArgumentParser(prog="python -m pose", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train the synthetic keypoint estimator on rendered random human motion")
    t.add_argument("--data", type=Path, required=True, help="a human-demos dataset (python -m render human-demos)")
    t.add_argument("--out", type=Path, required=True, help="the estimator checkpoint to write")
    t.add_argument("--quiet", action="store_true")
    e = sub.add_parser("estimate", help="run a pose estimator on demos or videos; score it where there is truth")
    e.add_argument("--input", type=Path, required=True, help="a human-demos dataset, a video or a folder")
    e.add_argument("--out", type=Path, required=True, help="output folder")
    e.add_argument("--estimator", default="synthetic", choices=ESTIMATORS)
    e.add_argument("--estimator-checkpoint", type=Path, default=Path("runs/pose_estimator/estimator.pt"))
    e.add_argument("--camera", type=Path, help="camera file (default: the demos dataset's manifest)")
    e.add_argument("--split", default="test", choices=["test", "train", "all"])
    e.add_argument("--min-side", type=int, default=512, help="mediapipe: frames are upscaled to this")
    return p.parse_known_args(argv)


def train(args: argparse.Namespace, overrides: list[str]) -> int:
    cfg = typed_config.from_dict(KeypointNetConfig, typed_config.apply_overrides({}, overrides, KeypointNetConfig),
                                 "command line")
    if not (args.data / fmt.MANIFEST).is_file():
        raise fmt.DatasetFormatError(f"{args.data}: expected a human-demos dataset (python -m render human-demos "
                                     "--random-frames N), found no manifest")
    # The output is checked before the training, not after it.
    if args.out.is_dir():
        raise fmt.DatasetFormatError(f"--out {args.out}: expected the path of the checkpoint file to write, found a "
                                     "folder")
    fmt.check_writable(args.out.parent)
    info = fit(args.data, args.out, cfg, progress=not args.quiet)
    last = info["curve"][-1]
    print(f"trained on {info['frames']} frames in {info['train_s']:.0f} s; last batch: palm-weighted 3D error "
          f"{100 * last['world_m']:.1f} cm", file=sys.stderr)
    print(args.out)
    return 0


def estimate(args: argparse.Namespace, overrides: list[str]) -> int:
    if overrides:
        raise typed_config.ConfigError(f"unrecognised arguments {overrides}")
    fmt.check_writable(args.out)  # a file where the output folder goes is refused before any frame is read
    is_demos = (args.input / fmt.MANIFEST).is_file()
    calib = calibration.from_file(args.camera) if args.camera else (
        calibration.from_manifest(args.input) if is_demos else None)
    if calib is None:
        raise calibration.CalibrationError(f"{args.input}: give --camera FILE (datasets/camera_file.py)")
    kwargs = {"min_side": args.min_side} if args.estimator == "mediapipe" else {}
    est = load_estimator(args.estimator, args.estimator_checkpoint, **kwargs)
    seqs = open_sequences(args.input, split=args.split, random_frames=False)
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for s in seqs:
        lm = est.estimate(s.frames(), calib)
        path = args.out / f"{s.name}.npz"
        fmt.write_npz_atomic(path, uv=lm.uv, world=lm.world, score=lm.score, found=lm.found)
        if is_demos:
            summary[s.name] = keypoint_errors(lm, load_truth(args.input, s.name))
    if summary:
        fmt.write_json_atomic(args.out / "errors.json", summary)
        found = sum(v["found"] for v in summary.values())
        frames = sum(v["frames"] for v in summary.values())
        med = np.median([v["hand_3d_cm_median"] for v in summary.values()])
        print(f"{args.estimator}: person found in {found} of {frames} frames; palm 3D error median of the "
              f"sequences' medians {med:.1f} cm ({args.out / 'errors.json'})", file=sys.stderr)
    print(args.out)
    return 0


def main(argv: list[str] | None = None) -> int:
    args, overrides = parse(sys.argv[1:] if argv is None else argv)
    try:
        compute.configure()  # torch's threads: H2R_THREADS, else the cores this process may use
        return train(args, overrides) if args.command == "train" else estimate(args, overrides)
    except (typed_config.ConfigError, fmt.DatasetFormatError, CheckpointError, EstimatorError,
            calibration.CalibrationError, PermissionError, VideoError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not fmt.out_of_space(exc):
            raise
        print(f"error: {fmt.no_space_message(args.out, exc=exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
