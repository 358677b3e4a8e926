"""What every training mode shares: the base class `TranslationModel` (networks, optimisers, schedulers, image
pools, precision, state), the network builders from a config, and the small helpers the modes' steps use.
The modes themselves: translation/cyclegan_model.py, decoder_pretrain.py, joint_model.py, renderer_stage.py; the
registry that picks one: translation/models.py.
"""

from __future__ import annotations

import abc
import contextlib
import itertools
from collections.abc import Callable

import torch
from h2r.compute import precision
from h2r.translation import compiled
from h2r.translation.discriminator import PatchDiscriminator
from h2r.translation.generator import GroundedGenerator, ResnetGenerator
from h2r.translation.image_pool import ImagePool
from h2r.translation.joint_branch import JointDecoder, JointEncoder
from h2r.translation.schedule import linear_decay
from h2r.translation.train_config import TrainConfig
from torch import nn

GradSync = Callable[[list[nn.Parameter]], None]


def set_requires_grad(nets: list[nn.Module], flag: bool) -> None:
    for net in nets:
        for p in net.parameters():
            p.requires_grad_(flag)


def floats(terms: dict[str, torch.Tensor]) -> dict[str, float]:
    return {k: float(v.detach()) for k, v in terms.items()}


def trainable_params(*nets: nn.Module) -> list[nn.Parameter]:
    return [p for p in itertools.chain(*(n.parameters() for n in nets)) if p.requires_grad]


def jitter(x: torch.Tensor, shift: int = 2) -> torch.Tensor:
    """A random shift of up to `shift` pixels (reflected borders) and a per-image gain in [0.8, 1.2], drawn from
    torch's CPU generator (whose state the checkpoints keep: a resumed run draws what an unbroken one would)."""
    dy, dx = (int(v) for v in torch.randint(-shift, shift + 1, (2,)))
    if dy or dx:
        x = torch.roll(nn.functional.pad(x, (shift,) * 4, mode="reflect"), (dy, dx), (2, 3))[..., shift:-shift,
                                                                                          shift:-shift]
    gain = torch.empty(len(x), 1, 1, 1).uniform_(0.8, 1.2).to(x.device, x.dtype)
    return (x * gain).clamp(-1, 1)


def build_generator(cfg: TrainConfig, robot_side: bool = False) -> ResnetGenerator | GroundedGenerator:
    """A generator of the config; `robot_side`: joint mode's G (human -> robot), with its levers when the config
    turns one on (`GroundedGenerator`), else the reference generator."""
    m = cfg.model
    ngf, blocks = m.ngf, m.n_blocks
    if robot_side and m.mode == "joint":
        ngf, blocks = m.g_size
        if m.generator_condition != "none" or m.generator_composite:
            return GroundedGenerator(cfg.data.crop_size, ngf, blocks, m.norm, m.dropout,
                                     conditioned=m.generator_condition == "joints", composite=m.generator_composite,
                                     sketch=m.generator_condition == "sketch")
    return ResnetGenerator(ngf=ngf, n_blocks=blocks, norm=m.norm, dropout=m.dropout)


def build_discriminator(cfg: TrainConfig) -> PatchDiscriminator:
    m = cfg.model
    return PatchDiscriminator(ndf=m.ndf, n_layers=m.n_layers_d, norm=m.norm)


def build_encoder(cfg: TrainConfig, dof: int) -> JointEncoder:
    m = cfg.model
    return JointEncoder(dof, cfg.data.crop_size, ngf=m.joint_ngf, max_channels=m.joint_max_channels,
                        hidden=tuple(m.encoder_hidden))


def label_l1(encoder: nn.Module, images: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
    """L1 between J_E's reading of `images` and their `joints` [N, dof]."""
    return nn.functional.l1_loss(encoder(images).float(), joints)


def build_decoder(cfg: TrainConfig, dof: int) -> JointDecoder:
    m = cfg.model
    return JointDecoder(dof, cfg.data.crop_size, ngf=m.joint_ngf, max_channels=m.joint_max_channels,
                        hidden=tuple(m.decoder_hidden))



class TranslationModel(abc.ABC):
    """Networks, optimisers, schedulers and image pools of one mode, and its training step."""

    mode = ""

    def __init__(self, cfg: TrainConfig, dof: int, device: torch.device, rank: int = 0):
        self.cfg, self.dof, self.device = cfg, dof, device
        self.precision = precision.resolve(cfg.runtime.bf16, device, "runtime.bf16", warn=rank == 0)
        self.nets = nn.ModuleDict(self.build_networks(cfg, dof))
        self.nets.to(device)
        self.channels_last = precision.channels_last(cfg.runtime.channels_last, self.precision)
        if self.channels_last:
            self.nets.to(memory_format=torch.channels_last)
        # Set by the subclass once its networks are final (`compile_now`): True when the training step is compiled.
        self.compiled = False
        self.optimizers: dict[str, torch.optim.Optimizer] = {}
        self.pools: dict[str, ImagePool] = {}
        self.grad_sync: GradSync | None = None  # set by the trainer under torchrun: averages gradients over ranks

    # -- construction ---------------------------------------------------------------------------------------
    @abc.abstractmethod
    def build_networks(self, cfg: TrainConfig, dof: int) -> dict[str, nn.Module]:
        """The named networks of this mode."""

    # -- held-out monitoring (the trainer logs what `monitor` returns every log.val_every steps) ---------------
    def monitor_data(self, data) -> object | None:
        """What this mode watches on held-out data, drawn once from the TrainingData `data`; None: nothing."""
        return None

    @torch.no_grad()
    def monitor(self, state) -> dict[str, float]:
        """`val/*` figures on the held-out `state` of `monitor_data`."""
        return {}

    def _generator(self) -> ResnetGenerator:
        return build_generator(self.cfg)

    def _discriminator(self) -> PatchDiscriminator:
        return build_discriminator(self.cfg)

    def _encoder(self) -> JointEncoder:
        return build_encoder(self.cfg, self.dof)

    def _decoder(self, dof: int) -> JointDecoder:
        return build_decoder(self.cfg, dof)

    def _adam(self, params, lr: float | None = None) -> torch.optim.Adam:
        o = self.cfg.optim
        return torch.optim.Adam(params, lr=lr or o.lr, betas=(o.beta1, o.beta2))

    def _finish_optimizers(self) -> None:
        o = self.cfg.optim
        self.schedulers = {k: linear_decay(opt, o.steps, o.decay_steps) for k, opt in self.optimizers.items()}
        if self.cfg.runtime.compile:
            self.compiled = compiled.compile_networks(self.nets, self.device)

    def eager(self):
        """A block in which the networks run eagerly even when the training step is compiled."""
        return compiled.eager() if self.compiled else contextlib.nullcontext()

    # -- one step -------------------------------------------------------------------------------------------
    def autocast(self):
        """The run's precision (`runtime.bf16`, resolved for this device: compute/precision.py)."""
        return precision.autocast(self.precision)

    def prepare_images(self, x: torch.Tensor) -> torch.Tensor:
        x = x.to(self.device, non_blocking=True)
        return x.contiguous(memory_format=torch.channels_last) if self.channels_last else x

    def _step(self, name: str, params: list[nn.Parameter]) -> None:
        if self.grad_sync is not None:
            self.grad_sync(params)
        self.optimizers[name].step()

    @abc.abstractmethod
    def train_step(self, batch: dict) -> dict[str, float]:
        """One optimisation step on `batch`; the losses as floats."""

    def end_step(self) -> None:
        for s in self.schedulers.values():
            s.step()

    @abc.abstractmethod
    def visuals(self, batch: dict) -> dict[str, torch.Tensor]:
        """Named image batches in [-1, 1] for the TensorBoard grid."""

    def learning_rates(self) -> dict[str, float]:
        return {k: opt.param_groups[0]["lr"] for k, opt in self.optimizers.items()}

    def untrained(self) -> list[str]:
        """The networks this run never steps and that start as drawn (recorded in the checkpoint as `untrained`)."""
        return []

    # -- state ----------------------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {"networks": {k: v.state_dict() for k, v in self.nets.items()},
                "optimizers": {k: v.state_dict() for k, v in self.optimizers.items()},
                "schedulers": {k: v.state_dict() for k, v in self.schedulers.items()},
                "pools": {k: v.state_dict() for k, v in self.pools.items()}}

    def load_state_dict(self, state: dict) -> None:
        for k, net in self.nets.items():
            net.load_state_dict(state["networks"][k])
        for k, opt in self.optimizers.items():
            opt.load_state_dict(state["optimizers"][k])
        o = self.cfg.optim
        for k, sched in self.schedulers.items():
            sched.load_state_dict(state["schedulers"][k])
            # The schedule is the current config's (a resumed run may be given more steps); the position in it
            # is the checkpoint's.
            for fn, group, base in zip(sched.lr_lambdas, sched.optimizer.param_groups, sched.base_lrs, strict=True):
                fn.steps, fn.decay_steps = o.steps, o.decay_steps
                group["lr"] = base * fn(sched.last_epoch)
        for k, pool in self.pools.items():
            pool.load_state_dict(state["pools"][k], self.device)


