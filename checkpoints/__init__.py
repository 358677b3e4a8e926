"""Checkpoints of every kind: one plain dict per file, written atomically, read without executing code.

Four kinds, each with its own tag (`kind`) and its own reader:

| kind | written by | reader |
|---|---|---|
| `h2r_translation_checkpoint` | `train.py` (cyclegan, joint_decoder, joint) | `translation.checkpoint.Checkpoint` |
| `h2r_judge` | `evaluate.py judge` | `evaluation.judge.Judge.load` |
| `h2r_pose_estimator` | `python -m pose train` | `pose.keypoint_net.load` |
| `h2r_cycleae` | `evaluate.py cycleae --save-model` | `pose.mapping.CycleAEMapping.load` |

Every file holds `format_version`, `kind`, `mode`, `step`, `config` and `networks`, and is read with
`torch.load(weights_only=True)`, which only rebuilds tensors and plain containers and never runs code. Files written
before the kinds had their own tags carry `h2r_translation_checkpoint` with their kind's `mode`; they still load.
"""

from __future__ import annotations

import errno
import os
import pickle
import resource
import struct
import sys
import zipfile
from pathlib import Path

import torch

FORMAT_VERSION = 1
TRANSLATION, JUDGE, POSE_ESTIMATOR, CYCLEAE = ("h2r_translation_checkpoint", "h2r_judge", "h2r_pose_estimator",
                                              "h2r_cycleae")
# kind -> (the command that writes it, the mode files of that kind carried before it had its own tag)
KINDS = {TRANSLATION: ("train.py", None), JUDGE: ("evaluate.py judge", "judge"),
         POSE_ESTIMATOR: ("python -m pose train", "pose_estimator"),
         CYCLEAE: ("evaluate.py cycleae --save-model", "cycleae")}
REQUIRED = ("format_version", "kind", "mode", "step", "config", "networks")


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: names the file and what is wrong."""


def save(path: Path, payload: dict, kind: str) -> Path:
    """Write `payload` as a checkpoint of `kind` to `path` via a temporary file in the same folder and a rename: a
    crash mid-write leaves the previous checkpoint intact."""
    if kind not in KINDS:
        raise ValueError(f"checkpoint kind must be one of {list(KINDS)}, found {kind!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        torch.save({"format_version": FORMAT_VERSION, "kind": kind, **payload}, tmp)
        os.replace(tmp, path)
    except RuntimeError as exc:
        tmp.unlink(missing_ok=True)
        # torch's zip writer reports a short write (a full disk) only as "enforce fail ... unexpected pos"
        if "unexpected pos" in str(exc) or "file write failed" in str(exc):
            # torch says neither which: a file-size limit set on this process (`ulimit -f`) is taken to be the cause
            limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
            if limit != resource.RLIM_INFINITY:
                raise OSError(errno.EFBIG, f"the checkpoint could not be written whole (this process may write files "
                                           f"of at most {limit:,} bytes)", str(path)) from exc
            raise OSError(errno.ENOSPC, "the checkpoint could not be written whole (no space left)", str(path)) \
                from exc
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def reason(exc: BaseException, limit: int = 300) -> str:
    """An exception's message for an error line: its first lines up to the first concrete one (a state dict's
    "Error(s) in loading state_dict for X:" is followed by what differs), or its type when it has no message."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    text = lines[0] if not lines[0].endswith(":") or len(lines) == 1 else f"{lines[0]} {lines[1]}"
    return text[:limit]


def load(path: str | Path, kind: str, map_location: str | torch.device = "cpu") -> dict:
    """A checkpoint of `kind`, checked for its tag, format version and required keys."""
    writer, legacy_mode = KINDS[kind]
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: expected a checkpoint file, found nothing")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path}: the file is empty (0 bytes); expected a checkpoint written by {writer}")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as exc:
        if "weights only" not in str(exc).lower():  # not a pickle at all
            raise CheckpointError(f"{path}: not a readable checkpoint (corrupt, truncated, or not written by "
                                  f"{writer}): {reason(exc)}") from exc
        # torch's safe load refused it: said whole, without torch's advice to load it unsafely
        raise CheckpointError(f"{path}: not a readable checkpoint: it holds Python objects that a safe load refuses "
                              f"(torch.load with weights_only=True), so it was not written by {writer}, and it is "
                              "not loaded") from exc
    except (RuntimeError, zipfile.BadZipFile, EOFError, OSError, ValueError,
            struct.error, IndexError, KeyError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint (corrupt, truncated, or not written by {writer}): "
                              f"{reason(exc)}") from exc
    if not isinstance(ckpt, dict):
        raise CheckpointError(f"{path}: expected a {writer} checkpoint (kind '{kind}'), found {type(ckpt).__name__}")
    found = ckpt.get("kind")
    legacy = legacy_mode is not None and found == TRANSLATION and ckpt.get("mode") == legacy_mode
    if found != kind and not legacy:
        what = f"kind {found!r}" + (f" (mode {ckpt.get('mode')!r})" if found in KINDS else "")
        raise CheckpointError(f"{path}: expected a {writer} checkpoint (kind '{kind}'), found {what}")
    if ckpt.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format_version {ckpt.get('format_version')!r}, this version "
                              f"reads {FORMAT_VERSION}")
    missing = [k for k in REQUIRED if k not in ckpt]
    if missing:
        raise CheckpointError(f"{path}: checkpoint lacks {missing}")
    return ckpt


def step_path(folder: Path, step: int) -> Path:
    return Path(folder) / f"step_{step:07d}.pt"


def latest(folder: Path, kind: str = TRANSLATION) -> Path | None:
    """The most recently written checkpoint in `folder` (a step checkpoint or final.pt) that loads, or None. A
    corrupt newest one (a disk error, a copy cut short) is reported on stderr and skipped for the one before."""
    found = list(Path(folder).glob("step_*.pt")) + list(Path(folder).glob("final.pt"))
    for path in sorted(found, key=lambda p: p.stat().st_mtime_ns, reverse=True):
        try:
            load(path, kind)
            return path
        except CheckpointError as exc:
            print(f"warning: skipping {path}: {exc}", file=sys.stderr)
    return None


def prune(folder: Path, keep: int) -> None:
    """Delete all but the newest `keep` step checkpoints."""
    for old in sorted(Path(folder).glob("step_*.pt"))[:-keep] if keep > 0 else []:
        old.unlink(missing_ok=True)
