"""A trained checkpoint, loaded for inference: G (human -> robot image) and, in `joint` mode, J_E and J_D.

    model = Translator.load("runs/quick_renderer/checkpoints/final.pt")
    out = model.infer(frames)          # uint8 RGB [H, W, 3] frames of any size
    out["joints"]                      # [N, dof] normalised joints in [0, 1] (J_E(x)), when the model has them
    out["G"], out["J"]                 # uint8 [N, S, S, 3] robot images G(x) and J(x) = J_D(J_E(x))

Frames are preprocessed exactly as in training, from the checkpoint's own record of it (`preprocess`), with the
centred crop. A J_E trained on silhouettes (`model.encoder_input: silhouette`) reads each frame's silhouette
against the empty scene stored in the checkpoint (`encoder_input`). Checks that the checkpoint fits the job fail
before anything is written: a checkpoint without a joint branch cannot give joints (only images), and one trained
for another robot is refused.
"""

from __future__ import annotations

import functools
import hashlib
import sys
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from h2r.compute import precision
from h2r.compute.precision import Precision
from h2r.datasets.images import read_image
from h2r.datasets.transforms import Preprocess, Silhouette, to_uint8
from h2r.robot.assets import robot_spec
from h2r.translation import checkpoint as ckpt_io
from h2r.translation.model_base import build_decoder, build_encoder, build_generator
from h2r.translation.train_config import TrainConfig

from h2r import checkpoints as envelope
from h2r import typed_config

# A silhouette J_E's frame is flagged `scene_mismatch` when more than this share of what J_E reads stands out of the
# empty scene: a person covers a few percent of the workspace crop, a wrong empty scene most of it.
SCENE_MISMATCH_FOREGROUND = 0.5

_SUPPORTED_PREPROCESS = {"square": ("center_crop", "box"), "interpolation": ("area",), "range": ([-1, 1],)}


class NoJointBranch(ckpt_io.CheckpointError):
    """The checkpoint translates images but has no J_E, so it cannot give a joint trajectory."""


def file_digest(path: Path, chunk: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def pick_device(name: str = "auto") -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


@dataclass
class Translator:
    path: Path
    ckpt: ckpt_io.Checkpoint
    cfg: TrainConfig
    preprocess: Preprocess
    nets: dict[str, torch.nn.Module]
    device: torch.device
    precision: Precision  # what inference computes in (compute/precision.py)
    silhouette: Silhouette | None = None  # what J_E reads, when it reads silhouettes
    empty_scene: str = "the checkpoint's render"  # where the silhouettes' empty scene comes from (use_background)

    @classmethod
    def load(cls, path: str | Path, device: str = "auto", bf16: bool | None = None, robot: str | None = None,
             need_joints: bool = True, check: bool = True) -> Translator:
        """`robot`: the robot the output is for (default: the checkpoint's); `need_joints`: refuse a checkpoint
        without a joint branch (NoJointBranch says what it can do instead); `check`: check the robot here
        (`check_robot`; a caller comparing several checkpoints first does it itself)."""
        path = Path(path)
        ckpt = ckpt_io.Checkpoint.read(path)
        mode = ckpt.mode
        if mode == "joint_decoder":
            raise ckpt_io.CheckpointError(
                f"{path}: a 'joint_decoder' checkpoint (J_D pre-training) maps joints to images; conversion needs "
                "a 'joint' checkpoint (or a 'cyclegan' one for images only), trained with configs/*_joint.yaml")
        if need_joints and mode != "joint":
            raise NoJointBranch(
                f"{path}: a '{mode}' checkpoint has no joint branch (J_E), so it can translate frames into robot "
                "images G(x) but cannot give a joint trajectory. Run again with --images_only=true to write the G(x) "
                "videos, or convert with a 'joint' checkpoint (configs/quick_joint.yaml)")
        cfg = typed_config.from_dict(TrainConfig, ckpt.config, f"{path} (its config)")
        if cfg.model.renderer_alone:
            raise ckpt_io.CheckpointError(
                f"{path}: a renderer stage trained alone (model.renderer without model.renderer_of) holds G but an "
                "untrained J_E; put its G into the finished joint run first: python -m translation join --renderer "
                f"{path} --joint-run JOINT_RUN/checkpoints/final.pt --out MODEL.pt")
        if check:
            check_robot(ckpt, path, robot)
        pre = ckpt.preprocess
        for k, v in _SUPPORTED_PREPROCESS.items():
            if pre.get(k, v[0]) not in v:
                raise ckpt_io.CheckpointError(f"{path}: preprocessing {k}={pre.get(k)!r} is not one this version "
                                              f"applies (expected one of {v!r})")
        preprocess = Preprocess.from_dict(pre, cfg.data.load_size, cfg.data.crop_size)
        dev = pick_device(device)
        dof = len(ckpt.joint_names)
        builders = {"G": lambda: build_generator(cfg, robot_side=True)}
        if mode == "joint":
            builders["J_E"] = lambda: build_encoder(cfg, dof)
            builders["J_D"] = lambda: build_decoder(cfg, dof)
        unread = [name for name in builders if name in ckpt.untrained]
        if unread:  # J_E alone (model.encoder_alone) before the join: its G draws noise
            print(f"warning: {path}: its {', '.join(unread)} never trained ({ckpt.mode} run of "
                  f"{'J_E alone' if 'G' in unread else 'G alone'}); what {' and '.join(unread)} give is noise. The "
                  f"route's model is the joined checkpoint (python -m translation join; make demo's: "
                  f"runs/quick_renderer/checkpoints/final.pt)", file=sys.stderr)
        nets = {}
        for name, build in builders.items():
            net = build()
            try:
                net.load_state_dict(ckpt.network(name))
            except (KeyError, RuntimeError) as exc:
                raise ckpt_io.CheckpointError(f"{path}: network {name} does not match its config: "
                                              f"{envelope.reason(exc)}") from exc
            nets[name] = net.to(dev).eval()
        # bf16=None is `auto`: native bf16 where this device has it, whatever the checkpoint was trained with.
        prec = precision.resolve("auto" if bf16 is None else bf16, dev, "--precision")
        sil = None
        if mode == "joint" and cfg.model.encoder_input == "silhouette":
            if ckpt.encoder_silhouette is None:
                raise ckpt_io.CheckpointError(f"{path}: its J_E reads silhouettes (model.encoder_input: silhouette) "
                                              "but the checkpoint holds no empty scene to compute them against")
            sil = Silhouette(*ckpt.encoder_silhouette)
        return cls(path, ckpt, cfg, preprocess, nets, dev, prec, sil)

    # -- what the checkpoint says ---------------------------------------------------------------------------
    @property
    def mode(self) -> str:
        return self.ckpt.mode

    @property
    def has_joints(self) -> bool:
        return "J_E" in self.nets

    @property
    def robot(self) -> str:
        return self.ckpt.robot

    @property
    def joint_names(self) -> list[str]:
        return self.ckpt.joint_names

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The [0, 1] normalisation of each joint (radians): 0 is `lower`, 1 is `upper`."""
        s = self.ckpt.joint_space
        return np.asarray(s.lower, float), np.asarray(s.upper, float)

    @functools.cached_property
    def sha256(self) -> str:
        return file_digest(self.path)

    def identity(self) -> dict:
        """What a trajectory records about the checkpoint that made it."""
        return {"path": str(self.path), "sha256": self.sha256, "mode": self.mode,
                "step": self.ckpt.step, "format_version": self.ckpt.format_version,
                "preprocess": self.preprocess.to_dict(), "config": self.ckpt.config}

    def need_silhouettes(self, where: str) -> None:
        """Refuse an empty scene (named `where`) for a J_E that reads the frames themselves."""
        if self.silhouette is None:
            raise ckpt_io.CheckpointError(f"{where}: a background is for a J_E that reads silhouettes; the J_E of "
                                          f"{self.path} reads the frames (model.encoder_input: "
                                          f"{self.cfg.model.encoder_input})")

    def use_background(self, background: Path | np.ndarray, source: str | None = None) -> None:
        """Compute J_E's silhouettes against another empty scene instead of the render stored in the checkpoint: the
        image at `background` (the user's own camera, without the person), or an image already in memory (uint8
        [H, W, 3]; `source` names it in messages), e.g. `datasets.transforms.median_background` of the video."""

        where = source or (str(background) if isinstance(background, Path) else "the empty scene")
        self.need_silhouettes(where)
        image = read_image(background) if isinstance(background, Path) else np.asarray(background)
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(f"{where}: an empty scene is a uint8 RGB image [H, W, 3], found {image.dtype} "
                             f"{list(image.shape)}")
        self.silhouette = Silhouette(image, self.silhouette.threshold, self.silhouette.depth_range)
        self.empty_scene = where

    def person_masks(self, frames: Iterable[np.ndarray], source: str = "the frame") -> Iterator[np.ndarray] | None:
        """Per frame, the person's pixels (bool [H, W] at the frame's size): what the silhouette J_E reads holds
        (what differs from the empty scene); None for a J_E that reads the frames themselves."""
        if self.silhouette is None:
            return None
        plain = Silhouette(self.silhouette.background, self.silhouette.threshold)  # its mask, without the depth code
        return (plain(f, source)[..., 0] > 127 for f in frames)

    # -- inference ------------------------------------------------------------------------------------------
    @property
    def bf16(self) -> bool:
        return self.precision.bf16

    def autocast(self):
        """The precision inference runs in: `load(bf16=)`, by default bf16 where the device runs it natively."""
        return precision.autocast(self.precision)

    @property
    def reads_depth(self) -> bool:
        """Whether J_E reads each frame's depth beside its silhouette (model.encoder_depth): `infer` needs `depth`."""
        return self.silhouette is not None and self.silhouette.depth_range is not None

    def prepare(self, frames: Sequence[np.ndarray], silhouettes: bool = False,
                depth: Sequence[np.ndarray] | None = None) -> torch.Tensor:
        """Frames as the networks saw them in training; `silhouettes`: as J_E saw them (its silhouettes, with the
        frames' `depth` where it reads depth)."""
        if silhouettes:
            if self.reads_depth and (depth is None or len(depth) != len(frames)):
                raise ValueError(f"the J_E of {self.path} reads each frame's depth beside its silhouette "
                                 f"(model.encoder_depth), found {'no' if depth is None else len(depth)} depth frames "
                                 f"for {len(frames)}: give the video's depth (convert.py --depth, or a demo's depth/)")
            frames = [self.silhouette(f, f"frame {i}", depth[i] if self.reads_depth else None)
                      for i, f in enumerate(frames)]
        x = torch.stack([self.preprocess(f) for f in frames]).to(self.device)
        layout = precision.channels_last(self.cfg.runtime.channels_last, self.precision)
        return x.contiguous(memory_format=torch.channels_last) if layout else x

    @torch.inference_mode()
    def infer(self, frames: Sequence[np.ndarray], images: bool = True, joints: bool = True,
              depth: Sequence[np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """`images`: G(x) (and J(x) when there is a joint branch; for a J_E that reads silhouettes, `J_E_input`,
        the silhouettes it read); `joints`: J_E(x), and for a J_E that reads silhouettes `foreground`, the share of
        each frame's J_E input that stands out of the empty scene. `depth`: the frames' depth (float [H, W] metres
        each, aligned to them), for a J_E that reads it (`reads_depth`)."""
        x = self.prepare(frames)
        out: dict[str, np.ndarray] = {}
        conditioned = self.conditioned
        with self.autocast():
            if (joints or (images and conditioned)) and self.has_joints:
                x_enc = x
                if self.silhouette is not None:
                    x_enc = self.prepare(frames, silhouettes=True, depth=depth)
                    out["foreground"] = (x_enc[:, :1] > 0).float().mean((1, 2, 3)).cpu().numpy()
                z = self.nets["J_E"](x_enc, fp32_head=True)
                out["joints"] = z.float().cpu().numpy().astype(np.float64)
                if images:
                    j_img = self.nets["J_D"](z)
                    out["J"] = to_uint8(j_img)
                    if self.silhouette is not None:  # what J_E read, for the side-by-side video
                        out["J_E_input"] = to_uint8(x_enc)
            if images:
                condition = z if self.cfg.model.generator_condition == "sketch" else j_img if conditioned else None
                out["G"] = to_uint8(self.nets["G"](x, condition) if conditioned else self.nets["G"](x))
        if not joints:
            for key in ("joints", "foreground"):
                out.pop(key, None)
        return out

    @property
    def conditioned(self) -> bool:
        """G reads J(x), or the arm sketch at J_E(x), beside x (model.generator_condition)."""
        return self.cfg.model.generator_condition != "none"


def check_robot(ckpt: ckpt_io.Checkpoint, path: Path, robot: str | None) -> None:
    """The checkpoint's robot and joints must be the target robot's (default: the checkpoint's own robot)."""
    trained = ckpt.robot_recorded or ""
    names = ckpt.joint_names
    target = robot or trained or "ur10"
    if trained and robot and trained != robot:
        raise ckpt_io.CheckpointError(f"{path}: the checkpoint was trained for the robot '{trained}' "
                                      f"({len(names)} joints), not for '{robot}'")
    spec = robot_spec(target)
    if names and names != list(spec.joint_names):
        raise ckpt_io.CheckpointError(
            f"{path}: the checkpoint's {len(names)} joints {names} are not those of the robot '{target}' "
            f"({len(spec.joint_names)} joints {list(spec.joint_names)}): it was trained for a different robot")
