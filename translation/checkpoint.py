"""Checkpoints: one plain dict per file, written atomically, read without executing code.

A checkpoint describes itself: `format_version`, `mode`, `step`, the full config, the robot, its joint names and
limits (the [0, 1] normalisation), the preprocessing (and J_E's empty scene when it reads silhouettes), the joint
bank, and the complete training state (networks, optimisers, schedulers, image pools, RNG states), so that a resumed
run continues exactly. It is read with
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


def reason(exc: BaseException, limit: int = 300) -> str:
    """An exception's message for an error line: its first lines up to the first concrete one (a state dict's
    "Error(s) in loading state_dict for X:" is followed by what differs), or its type when it has no message."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    text = lines[0] if not lines[0].endswith(":") or len(lines) == 1 else f"{lines[0]} {lines[1]}"
    return text[:limit]


def load(path: str | Path, map_location: str | torch.device = "cpu", writer: str = "train.py") -> dict:
    """A checkpoint of this project; `writer` names the command that writes this kind, for the messages."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: expected a checkpoint file, found nothing")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path}: the file is empty (0 bytes); expected a checkpoint written by {writer}")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except (RuntimeError, pickle.UnpicklingError, zipfile.BadZipFile, EOFError, OSError, ValueError,
            struct.error, IndexError, KeyError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint (corrupt, truncated, or not written by {writer}): "
                              f"{reason(exc)}") from exc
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


class Checkpoint(dict):
    """A loaded checkpoint: the plain dict `save` wrote (still indexable as one), with typed readers for what the
    rest of the project asks of it, so that the schema is read here and nowhere else.

        ck = Checkpoint.read("runs/quick_joint/checkpoints/final.pt")
        ck.mode, ck.step, ck.robot, ck.joint_names, ck.joint_space, ck.preprocess, ck.joint_bank, ck.render_config
    """

    path: Path

    @classmethod
    def read(cls, path: str | Path, map_location: str | torch.device = "cpu") -> Checkpoint:
        ck = cls(load(path, map_location))
        ck.path = Path(path)
        return ck

    @property
    def mode(self) -> str:
        return self["mode"]

    @property
    def step(self) -> int:
        return int(self["step"])

    @property
    def config(self) -> dict:
        return self["config"]

    @property
    def robot(self) -> str:
        """The robot the checkpoint is for ('ur10' for checkpoints that predate the field)."""
        return self.get("robot") or "ur10"

    @property
    def joint_names(self) -> list[str]:
        return list(self.get("joints", {}).get("names", []))

    @property
    def joint_space(self):
        """robot.joint_space.JointSpace of the [0, 1] normalisation, or None (a cyclegan checkpoint)."""
        from robot.joint_space import JointSpace

        j = self.get("joints")
        if not j or not j.get("names"):
            return None
        return JointSpace(tuple(j["names"]), tuple(float(v) for v in j["lower"]), tuple(float(v) for v in j["upper"]))

    @property
    def preprocess(self) -> dict:
        return dict(self.get("preprocess") or {})

    @property
    def joint_bank(self):
        """The joint bank of L_real, [M, dof] float64 numpy, or None."""
        import numpy as np

        bank = self.get("joint_bank")
        return None if bank is None else np.asarray(bank, float)

    @property
    def encoder_silhouette(self):
        """(empty scene uint8 [H, W, 3], threshold) that J_E's silhouettes are computed against, or None (J_E reads
        the frames)."""
        import numpy as np

        enc = self.get("encoder_input") or {}
        if enc.get("kind") != "silhouette" or enc.get("background") is None:
            return None
        return np.asarray(enc["background"].numpy(), np.uint8), int(enc["threshold"])

    @property
    def render_config(self) -> dict | None:
        """The render config of the scene the robot frames were rendered in, when recorded."""
        rc = self.get("render_config")
        return rc if isinstance(rc, dict) else None

    @property
    def robot_dataset(self) -> str | None:
        """The robot dataset the run trained on (its config's data.robot), if any."""
        return (self.get("config") or {}).get("data", {}).get("robot") or None


def check_joints(ckpt: Checkpoint, names: list[str], path: Path | str, where: str) -> None:
    """The checkpoint's robot joints must be `names` (from the data at `where`)."""
    found = ckpt.joint_names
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
