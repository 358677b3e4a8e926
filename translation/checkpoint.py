"""Translation checkpoints (`train.py`'s kind, checkpoints/): what a checkpoint describes, and its typed reader.

A checkpoint describes itself: `format_version`, `mode`, `step`, the full config, the robot, its joint names and
limits (the [0, 1] normalisation), the preprocessing (and J_E's empty scene when it reads silhouettes), the joint
bank, and the complete training state (networks, optimisers, schedulers, image pools, RNG states), so that a resumed
run continues exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from h2r.checkpoints import CheckpointError
from h2r.robot.joint_space import JointSpace
from h2r.translation.train_config import without_retired

from h2r import checkpoints as envelope


def save(path: Path, payload: dict) -> Path:
    return envelope.save(path, payload, envelope.TRANSLATION)


def load(path: str | Path, map_location: str | torch.device = "cpu") -> dict:
    """The raw dict of a translation checkpoint (for the trainer's state; everything else reads `Checkpoint`)."""
    return envelope.load(path, envelope.TRANSLATION, map_location)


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
    def format_version(self) -> int:
        return int(self["format_version"])

    def network(self, name: str) -> dict:
        """The state dict of network `name` (G, F, J_E, J_D, D_X, D_Y)."""
        nets = self["networks"]
        if name not in nets:
            raise CheckpointError(f"{self.path}: the checkpoint holds no network {name} (it holds {sorted(nets)})")
        return nets[name]

    @property
    def step(self) -> int:
        return int(self["step"])

    @property
    def untrained(self) -> list[str]:
        """The networks the run never trained (as drawn): a renderer stage's or J_E's alone; [] for a full run and
        for checkpoints that predate the field."""
        return list(self.get("untrained") or [])

    @property
    def config(self) -> dict:
        """The run's config as recorded, less the keys this version retired (translation.train_config.RETIRED)."""
        return without_retired(self["config"], f"{getattr(self, 'path', 'the checkpoint')} (its config)")

    @property
    def robot(self) -> str:
        """The robot the checkpoint is for ('ur10' for checkpoints that predate the field)."""
        return self.get("robot") or "ur10"

    @property
    def robot_recorded(self) -> str | None:
        """The robot as recorded (None for checkpoints that predate the field)."""
        return self.get("robot") or None

    @property
    def joint_names(self) -> list[str]:
        return list(self.get("joints", {}).get("names", []))

    @property
    def joint_space(self):
        """robot.joint_space.JointSpace of the [0, 1] normalisation, or None (a cyclegan checkpoint)."""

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
        bank = self.get("joint_bank")
        return None if bank is None else np.asarray(bank, float)

    @property
    def encoder_silhouette(self):
        """(empty scene uint8 [H, W, 3], threshold, depth range (near, far) metres or None) that J_E's silhouettes
        are computed against (datasets.transforms.Silhouette), or None (J_E reads the frames)."""
        enc = self.get("encoder_input") or {}
        if enc.get("kind") != "silhouette" or enc.get("background") is None:
            return None
        span = enc.get("depth_range")
        return (np.asarray(enc["background"].numpy(), np.uint8), int(enc["threshold"]),
                None if span is None else (float(span[0]), float(span[1])))

    @property
    def render_config(self) -> dict | None:
        """The render config of the scene the robot frames were rendered in, when recorded."""
        rc = self.get("render_config")
        return rc if isinstance(rc, dict) else None

    @property
    def robot_dataset(self) -> str | None:
        """The robot dataset the run trained on (its config's data.robot), if any."""
        return (self.get("config") or {}).get("data", {}).get("robot") or None


def check_decoder(decoder: Checkpoint, path: Path | str, crop_size: int, box: list | None) -> None:
    """`decoder` (read from `path`) must be a pre-trained J_D (a `joint_decoder` run) at the joint model's crop size
    and box (`box`: its preprocessing's workspace box, None for full frames)."""
    if decoder.mode != "joint_decoder":
        raise CheckpointError(f"{path}: model.joint_decoder must be a joint_decoder checkpoint, found a "
                              f"'{decoder.mode}' one")
    size = decoder.config["data"]["crop_size"]
    if size != crop_size:
        raise CheckpointError(f"{path}: J_D was trained at {size} px, this run uses data.crop_size={crop_size}")
    theirs = decoder.preprocess.get("box")
    if theirs != box:
        def view(b):
            return f"the box {b}" if b else "full frames"

        raise CheckpointError(f"{path}: J_D was trained on {view(theirs)}, this run sees {view(box)} "
                              f"(data.workspace_crop must match)")


def check_joints(ckpt: Checkpoint, names: list[str], path: Path | str, where: str) -> None:
    """The checkpoint's robot joints must be `names` (from the data at `where`)."""
    found = ckpt.joint_names
    if list(found) != list(names):
        raise CheckpointError(f"{path}: the checkpoint was trained for {len(found)} joints {list(found)}, "
                              f"{where} has {len(names)}: {list(names)}")
