"""Checkpoints: one plain dict per file, written atomically, read without executing code.

A checkpoint describes itself: `format_version`, `mode`, `step`, the full config, the robot, its joint names and
limits (the [0, 1] normalisation), the preprocessing, the joint bank, and the complete training state (networks,
optimisers, schedulers, image pools, RNG states), so that a resumed run continues exactly. It is read with
`torch.load(weights_only=True)`, which only rebuilds tensors and plain containers and never runs code.
"""

from __future__ import annotations

import os
import pickle
import struct
import zipfile
from pathlib import Path

import torch

FORMAT_VERSION = 1
KIND = "h2r_translation_checkpoint"
REQUIRED = ("format_version", "kind", "mode", "step", "config", "networks")


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: names the file and what is wrong."""


def save(path: Path, payload: dict) -> Path:
    """Write `payload` to `path` via a temporary file in the same folder and a rename: a crash mid-write leaves
    the previous checkpoint intact."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        torch.save({"format_version": FORMAT_VERSION, "kind": KIND, **payload}, tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: expected a checkpoint file, found nothing")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path}: the file is empty (0 bytes); expected a checkpoint written by train.py")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except (RuntimeError, pickle.UnpicklingError, zipfile.BadZipFile, EOFError, OSError, ValueError,
            struct.error, IndexError, KeyError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint (corrupt, truncated, or not written by train.py): "
                              f"{str(exc).splitlines()[0]}") from exc
    if not isinstance(ckpt, dict) or ckpt.get("kind") != KIND:
        raise CheckpointError(f"{path}: expected a train.py checkpoint (kind '{KIND}'), found "
                              f"{type(ckpt).__name__ if not isinstance(ckpt, dict) else repr(ckpt.get('kind'))}")
    if ckpt.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format_version {ckpt.get('format_version')!r}, this version "
                              f"reads {FORMAT_VERSION}")
    missing = [k for k in REQUIRED if k not in ckpt]
    if missing:
        raise CheckpointError(f"{path}: checkpoint lacks {missing}")
    return ckpt


def check_joints(ckpt: dict, names: list[str], path: Path | str, where: str) -> None:
    """The checkpoint's robot joints must be `names` (from the data at `where`)."""
    found = ckpt.get("joints", {}).get("names", [])
    if list(found) != list(names):
        raise CheckpointError(f"{path}: the checkpoint was trained for {len(found)} joints {list(found)}, "
                              f"{where} has {len(names)}: {list(names)}")


def step_path(folder: Path, step: int) -> Path:
    return Path(folder) / f"step_{step:07d}.pt"


def latest(folder: Path) -> Path | None:
    """The most recently written checkpoint in `folder` (a step checkpoint or final.pt) that loads, or None. A
    corrupt newest one (a disk error, a copy cut short) is reported on stderr and skipped for the one before."""
    import sys

    found = list(Path(folder).glob("step_*.pt")) + list(Path(folder).glob("final.pt"))
    for path in sorted(found, key=lambda p: p.stat().st_mtime_ns, reverse=True):
        try:
            load(path)
            return path
        except CheckpointError as exc:
            print(f"warning: skipping {path}: {exc}", file=sys.stderr)
    return None


def prune(folder: Path, keep: int) -> None:
    """Delete all but the newest `keep` step checkpoints."""
    for old in sorted(Path(folder).glob("step_*.pt"))[:-keep] if keep > 0 else []:
        old.unlink(missing_ok=True)
