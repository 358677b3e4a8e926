"""Train a translation model from a YAML config.

    python train.py --config configs/quick_joint_decoder.yaml --out runs/quick_joint_decoder
    python train.py --config configs/quick_joint.yaml --out runs/quick_joint [--loss.lambda_seq=0 ...]
    python train.py --resume runs/quick_joint/checkpoints/step_0001000.pt --out runs/quick_joint
    torchrun --nproc_per_node 2 train.py --config ...        # data-parallel (gloo on CPU, NCCL on GPU)

Modes (`model.mode`): `cyclegan` (the baseline), `joint_decoder` (J_D pre-training), `joint` (the full method).
Prints the path of the last checkpoint at the end.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from h2r.datasets import format as fmt
from h2r.datasets.format import DatasetFormatError
from h2r.datasets.output_lock import OutputLocked, output_lock
from h2r.datasets.video import VideoError
from h2r.translation import distributed
from h2r.translation.checkpoint import Checkpoint
from h2r.translation.train_config import TrainConfig
from h2r.translation.train_data import DataError
from h2r.translation.trainer import Trainer, changed_keys, clear_run

from h2r import checkpoints as envelope
from h2r import typed_config


def parse(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, help="YAML config (configs/*.yaml); defaults to the resumed run's config")
    p.add_argument("--out", type=Path, help="run folder (default: runs/<config name>)")
    p.add_argument("--resume", help="checkpoint to continue from, or 'auto' for the newest one in --out")
    p.add_argument("--overwrite", action="store_true",
                   help="train anew into an --out that holds a run's checkpoints (they and its logs are removed)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p.parse_known_args(argv)


class RunExists(RuntimeError):
    """--out holds a run's checkpoints, and neither --resume nor --overwrite says what to do with them."""


def _check_not_trained(out: Path, resume, overwrite: bool) -> None:
    """A run folder with checkpoints is continued (--resume) or replaced (--overwrite), never trained into anew with
    its old step checkpoints and metrics left mixed with the new ones."""
    found = sorted((out / "checkpoints").glob("*.pt")) if (out / "checkpoints").is_dir() else []
    if resume is not None or not found:
        return
    if not overwrite:
        final = out / "checkpoints" / "final.pt"
        what = f"a finished run ({final})" if final.is_file() else f"an unfinished run (last: {found[-1]})"
        raise RunExists(f"{out}: holds {what}; continue it with --resume auto, train it anew with --overwrite "
                        "(its checkpoints and logs are removed), or choose another --out")
    clear_run(out)


def main(argv: list[str] | None = None) -> int:
    args, overrides = parse(sys.argv[1:] if argv is None else argv)
    ctx = None
    try:
        bad = [o for o in overrides if "=" not in o]
        if bad:
            raise typed_config.ConfigError(f"unrecognised argument {bad[0]!r}: overrides are --section.key=value")
        out = args.out or Path("runs") / (args.config.stem if args.config else "run")
        resume = args.resume
        if resume == "auto":
            resume = envelope.latest(out / "checkpoints")
            found = sorted((out / "checkpoints").glob("*.pt")) if (out / "checkpoints").is_dir() else []
            if resume is None and found and not args.overwrite:
                raise envelope.CheckpointError(
                    f"{out}: --resume auto found {len(found)} checkpoint(s) and none loads (each is named above); "
                    "restore a good copy, or train the run anew with --overwrite (its checkpoints and logs are "
                    "removed)")
        if args.config is None and resume is None:
            raise typed_config.ConfigError("give --config FILE (or --resume CHECKPOINT)")
        if args.config is not None:
            cfg = typed_config.load(TrainConfig, args.config, overrides)
        else:
            saved = Checkpoint.read(resume).config
            cfg = typed_config.from_dict(TrainConfig, typed_config.apply_overrides(saved, overrides, TrainConfig),
                                         f"{resume} (its config)")
        ctx = distributed.setup(cfg.runtime.device)
        if ctx.main:
            print(f"mode {cfg.model.mode} on {ctx.device} x{ctx.world}; changed from the defaults: "
                  f"{', '.join(changed_keys(cfg)) or 'nothing'}", file=sys.stderr)
            if resume:
                print(f"resuming from {resume}", file=sys.stderr)
        with output_lock(out, "train") if ctx.main else contextlib.nullcontext():
            if ctx.main:
                fmt.check_writable(out)
                _check_not_trained(out, resume, args.overwrite)
            trainer = Trainer(cfg, out, resume=resume, ctx=ctx)
            path = trainer.run(progress=not args.quiet)
            trainer.close()
    except (typed_config.ConfigError, DataError, DatasetFormatError, VideoError, envelope.CheckpointError,
            OutputLocked, PermissionError, RunExists) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not fmt.out_of_space(exc):
            raise
        where = args.out or Path("runs") / (args.config.stem if args.config else "run")
        print(f"error: {fmt.no_space_message(where, exc=exc)}", file=sys.stderr)
        return 2
    finally:
        distributed.shutdown()
    if ctx is None or ctx.main:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
