"""The three training modes, selected by `model.mode`: `cyclegan`, `joint_decoder`, `joint` (see `MODELS`).

Names map to the paper (unpaired demo translation with joint grounding) and the reference CycleGAN:
G (reference G_A): human X -> robot Y;  F (G_B): Y -> X;  D_Y (D_A) judges robot images, D_X (D_B) human ones;
J_E: human image -> normalised joints;  J_D: joints -> robot image;  J = J_D . J_E.

Where each gradient flows in `joint` mode (one training step):
- L_full = L_CYC + L_diff (Eq. 9) is back-propagated once. L_CYC (GAN terms with D frozen, cycle and identity
  terms) reaches G and F. L_diff = ||G(x) - J(x)|| (Eq. 6) reaches G through G(x) and J_E through J(x) = J_D(J_E(x));
  J_D is frozen at its pre-trained weights unless `model.finetune_decoder`, so it stays a faithful renderer.
- L_JE = L_real + L_seq (Eq. 10) is back-propagated separately; its graph holds only J_E, so it reaches J_E alone.
  J_E's Adam steps on the sum of what L_diff and L_JE gave it; G and F step on L_full's gradient.
- The discriminators then step on their own loss (Eq. 1-2) against pooled fakes, with the fakes detached.
- The renderer stage (`model.renderer_of`, configs/quick_renderer.yaml; `model_class` picks `RendererStage`) is
  joint mode started from a finished joint run: its training step is G's alone, on robot frames drawn from their own
  arm sketch (`robot_pairs`).
- Our additions, off by default: J_E may read the frame's silhouette instead of the frame (`model.encoder_input`;
  the batch's `*_enc` images), and learn the robot frames' own joints (`loss.lambda_robot_label`). They train J_E only.

A model's `train_step(batch)` returns its losses as a dict of floats; the trainer logs whatever comes back.
"""

from __future__ import annotations

import abc
import contextlib
import itertools
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from compute import precision
from translation import compiled
from translation import losses as L
from translation.discriminator import PatchDiscriminator
from translation.generator import GroundedGenerator, ResnetGenerator
from translation.image_pool import ImagePool
from translation.joint_branch import JointDecoder, JointEncoder
from translation.schedule import linear_decay
from translation.train_config import TrainConfig

GradSync = Callable[[list[nn.Parameter]], None]


def _requires_grad(nets: list[nn.Module], flag: bool) -> None:
    for net in nets:
        for p in net.parameters():
            p.requires_grad_(flag)


def _floats(terms: dict[str, torch.Tensor]) -> dict[str, float]:
    return {k: float(v.detach()) for k, v in terms.items()}


def _params(*nets: nn.Module) -> list[nn.Parameter]:
    return [p for p in itertools.chain(*(n.parameters() for n in nets)) if p.requires_grad]


def _jitter(x: torch.Tensor, shift: int = 2) -> torch.Tensor:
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
    if robot_side and m.mode == "joint" and (m.generator_condition != "none" or m.generator_composite):
        return GroundedGenerator(cfg.data.crop_size, m.ngf, m.n_blocks, m.norm, m.dropout,
                                 conditioned=m.generator_condition == "joints", composite=m.generator_composite,
                                 sketch=m.generator_condition == "sketch")
    return ResnetGenerator(ngf=m.ngf, n_blocks=m.n_blocks, norm=m.norm, dropout=m.dropout)


def build_discriminator(cfg: TrainConfig) -> PatchDiscriminator:
    m = cfg.model
    return PatchDiscriminator(ndf=m.ndf, n_layers=m.n_layers_d, norm=m.norm)


def build_encoder(cfg: TrainConfig, dof: int) -> JointEncoder:
    m = cfg.model
    return JointEncoder(dof, cfg.data.crop_size, ngf=m.joint_ngf, max_channels=m.joint_max_channels,
                        hidden=tuple(m.encoder_hidden))


def _label_l1(encoder: nn.Module, images: torch.Tensor, joints: torch.Tensor) -> torch.Tensor:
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
        if cfg.runtime.channels_last:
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
        return x.contiguous(memory_format=torch.channels_last) if self.cfg.runtime.channels_last else x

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


class CycleGAN(TranslationModel):
    """The baseline: L_CYC (Eq. 4) with the reference's LSGAN, identity loss and image pools."""

    mode = "cyclegan"

    def __init__(self, cfg: TrainConfig, dof: int, device: torch.device, rank: int = 0):
        super().__init__(cfg, dof, device, rank)
        seed = cfg.runtime.seed * 1000 + rank  # each rank's pools draw differently, like its data
        self.pools = {"fake_robot": ImagePool(cfg.loss.pool_size, seed),
                      "fake_human": ImagePool(cfg.loss.pool_size, seed + 500)}
        self._add_optimizers()
        self._finish_optimizers()

    def _add_optimizers(self) -> None:
        self.optimizers["G"] = self._adam(_params(*self._generators()))
        self.optimizers["D"] = self._adam(_params(self.nets["D_X"], self.nets["D_Y"]))

    def build_networks(self, cfg, dof):
        return {"G": self._generator(), "F": self._generator(), "D_X": self._discriminator(),
                "D_Y": self._discriminator()}

    def _generators(self) -> list[nn.Module]:
        return [self.nets["G"], self.nets["F"]]

    def _g(self, images: torch.Tensor, out: dict, side: str) -> torch.Tensor:
        """G of `images`: human frames (`side` "human") or images of the robot batch's frames ("robot": y itself, or
        F(y)); `out` holds what a joint model's G may read beside them."""
        return self.nets["G"](images)

    def _translate(self, batch: dict, x: torch.Tensor, y: torch.Tensor) -> dict[str, torch.Tensor]:
        F = self.nets["F"]
        out = self._before_translation(batch)
        out["fake_robot"] = fake_y = self._g(x, out, "human")
        out["fake_human"] = fake_x = F(y)
        out.update(rec_human=F(fake_y), rec_robot=self._g(fake_x, out, "robot"))
        return out

    def _before_translation(self, batch: dict) -> dict[str, torch.Tensor]:
        return {}

    def _cycle_losses(self, x, y, out) -> dict[str, torch.Tensor]:
        c, n = self.cfg.loss, self.nets
        terms = {
            "G_gan": L.gan_loss(n["D_Y"](out["fake_robot"]), True, c.gan_mode),  # Eq. 1, generator side
            "F_gan": L.gan_loss(n["D_X"](out["fake_human"]), True, c.gan_mode),  # Eq. 2
            "cycle_human": c.lambda_cycle * L.reconstruction_loss(out["rec_human"], x),  # Eq. 3, x -> G -> F
            "cycle_robot": c.lambda_cycle * L.reconstruction_loss(out["rec_robot"], y),  # y -> F -> G
        }
        if c.lambda_identity > 0:
            w = c.lambda_identity * c.lambda_cycle
            terms["idt_robot"] = w * L.reconstruction_loss(self._g(y, out, "robot"), y)
            terms["idt_human"] = w * L.reconstruction_loss(n["F"](x), x)
        return terms

    def _discriminator_step(self, x, y, out) -> dict[str, float]:
        c, n = self.cfg.loss, self.nets
        _requires_grad([n["D_X"], n["D_Y"]], True)
        self.optimizers["D"].zero_grad(set_to_none=True)
        with self.autocast():
            fake_y = self.pools["fake_robot"].query(out["fake_robot"])
            fake_x = self.pools["fake_human"].query(out["fake_human"])
            d_y = 0.5 * (L.gan_loss(n["D_Y"](y), True, c.gan_mode) + L.gan_loss(n["D_Y"](fake_y), False, c.gan_mode))
            d_x = 0.5 * (L.gan_loss(n["D_X"](x), True, c.gan_mode) + L.gan_loss(n["D_X"](fake_x), False, c.gan_mode))
        (d_y + d_x).backward()
        self._step("D", _params(n["D_X"], n["D_Y"]))
        return {"D_Y": float(d_y.detach()), "D_X": float(d_x.detach())}

    def _generator_terms(self, batch, x, y, out) -> dict[str, torch.Tensor]:
        return self._cycle_losses(x, y, out)

    def train_step(self, batch: dict) -> dict[str, float]:
        x, y = self.prepare_images(batch["human"]), self.prepare_images(batch["robot"])
        n = self.nets
        _requires_grad([n["D_X"], n["D_Y"]], False)  # the generators' step does not train the discriminators
        for name in self._generator_optimizers():
            self.optimizers[name].zero_grad(set_to_none=True)
        with self.autocast():
            out = self._translate(batch, x, y)
            terms = self._generator_terms(batch, x, y, out)
        sum(terms.values()).backward()
        logged = _floats(terms)
        logged.update(self._monitor(batch, out))
        self._step("G", _params(*self._generators()))
        self._extra_steps()
        logged.update(self._discriminator_step(x, y, out))
        return logged

    def _generator_optimizers(self) -> list[str]:
        return ["G"]

    def _extra_steps(self) -> None:
        pass

    def _monitor(self, batch: dict, out: dict) -> dict[str, float]:
        return {}

    @torch.no_grad()
    def visuals(self, batch: dict) -> dict[str, torch.Tensor]:
        x, y = self.prepare_images(batch["human"]), self.prepare_images(batch["robot"])
        with self.autocast():
            out = self._translate(batch, x, y)
            vis = {"human": x, "G(x)": out["fake_robot"]}
            vis.update(self._extra_visuals(batch, x))
            vis.update({"F(G(x))": out["rec_human"], "robot": y, "F(robot)": out["fake_human"]})
        return {k: v.float() for k, v in vis.items()}

    def _extra_visuals(self, batch: dict, x: torch.Tensor) -> dict[str, torch.Tensor]:
        return {}


class JointDecoderPretrain(TranslationModel):
    """J_D pre-training (Eq. 5): render joints to the robot image, supervised by the robot frames' labels,
    optionally with D_Y's adversarial loss (Eq. 1) as the paper did."""

    mode = "joint_decoder"

    def __init__(self, cfg: TrainConfig, dof: int, device: torch.device, rank: int = 0,
                 background: torch.Tensor | None = None):
        super().__init__(cfg, dof, device, rank)
        self.background = None
        if cfg.loss.decoder_arm_weight > 0:
            if background is None:
                raise ValueError("loss.decoder_arm_weight needs the robot domain's empty scene (background [3, S, S])")
            self.background = background[None].float().to(device)
        self.optimizers["J_D"] = self._adam(_params(self.nets["J_D"]))
        if "D_Y" in self.nets:
            self.optimizers["D"] = self._adam(_params(self.nets["D_Y"]))
        self._finish_optimizers()

    def build_networks(self, cfg, dof):
        nets = {"J_D": self._decoder(dof)}
        if cfg.loss.decoder_gan > 0:
            nets["D_Y"] = self._discriminator()
        return nets

    def train_step(self, batch: dict) -> dict[str, float]:
        y, j = self.prepare_images(batch["robot"]), batch["joints"].to(self.device)
        c, n = self.cfg.loss, self.nets
        gan = "D_Y" in n
        if gan:
            _requires_grad([n["D_Y"]], False)
        self.optimizers["J_D"].zero_grad(set_to_none=True)
        with self.autocast():
            fake = n["J_D"](j)
            if self.background is not None:  # Eq. 5 weighted where the arm is (loss.decoder_arm_weight)
                terms = {"l2": L.arm_weighted_l2(fake, y, self.background, c.decoder_arm_weight)}
            else:
                terms = {"l2": L.image_l2(fake, y)}
            if gan:
                terms["gan"] = c.decoder_gan * L.gan_loss(n["D_Y"](fake), True, c.gan_mode)
        sum(terms.values()).backward()
        self._step("J_D", _params(n["J_D"]))
        logged = _floats(terms)
        if gan:
            _requires_grad([n["D_Y"]], True)
            self.optimizers["D"].zero_grad(set_to_none=True)
            with self.autocast():
                d = 0.5 * (L.gan_loss(n["D_Y"](y), True, c.gan_mode)
                           + L.gan_loss(n["D_Y"](fake.detach()), False, c.gan_mode))
            d.backward()
            self._step("D", _params(n["D_Y"]))
            logged["D_Y"] = float(d.detach())
        return logged

    @torch.no_grad()
    def validate(self, batch: dict) -> dict[str, float]:
        with self.autocast():
            fake = self.nets["J_D"](batch["joints"].to(self.device))
            return {"l2": float(L.image_l2(fake.float(), self.prepare_images(batch["robot"])))}

    def monitor_data(self, data) -> list[dict]:
        """Held-out robot frames (J_D's L2 on them)."""
        return data.validation_batches(self.cfg.log.val_batches, 8)

    @torch.no_grad()
    def monitor(self, state) -> dict[str, float]:
        if not state:
            return {}
        return {"val/l2": float(np.mean([self.validate(b)["l2"] for b in state]))}

    @torch.no_grad()
    def visuals(self, batch: dict) -> dict[str, torch.Tensor]:
        with self.autocast():
            fake = self.nets["J_D"](batch["joints"].to(self.device))
        return {"robot": self.prepare_images(batch["robot"]).float(), "J_D(j)": fake.float()}


class JointCycleGAN(CycleGAN):
    """The full method: CycleGAN plus J = J_D . J_E with L_diff, L_real and L_seq (Eq. 6-10).

    `background` is the robot domain's empty scene [3, S, S] in [-1, 1], for G's levers (`set_background`).
    `bank` is the set J_Ag of recorded normalised robot joint vectors [M, dof] (Eq. 7), `bank_groups` the
    episode of each. `real_tolerance` is in units of the bank's resolution (`losses.bank_spacing`: the median
    distance between vectors of different episodes), so that L_real is zero for encodings as close to the bank
    as its own trajectories are to each other, and penalises only those farther out.
    """

    mode = "joint"

    def __init__(self, cfg: TrainConfig, dof: int, device: torch.device, rank: int = 0,
                 bank: torch.Tensor | None = None, bank_groups: torch.Tensor | None = None,
                 background: torch.Tensor | None = None):
        if bank is None or bank.ndim != 2 or bank.shape[1] != dof:
            raise ValueError(f"joint mode needs a joint bank [M, {dof}], found "
                             f"{None if bank is None else list(bank.shape)}")
        self.bank = bank.float().to(device)
        self.bank_sq = self.bank.pow(2).sum(1)  # ||j||^2 of every bank vector, for the nearest-vector search
        c = cfg.loss
        self.spacing = L.bank_spacing(bank.float().cpu(), c.squared_joint_distance, bank_groups)
        self.tolerance = c.real_tolerance * self.spacing
        # How far the robot moves per frame (90th percentile): a demo frame step up to that is not penalised.
        self.step_scale = L.bank_step(bank.float().cpu(), bank_groups, c.squared_joint_distance) \
            if bank_groups is not None else 0.0
        self.seq_tolerance = c.seq_tolerance * self.step_scale
        super().__init__(cfg, dof, device, rank)
        self.background = None
        if cfg.model.generator_composite or c.diff_arm_weight > 0:
            if background is None:
                raise ValueError("model.generator_composite and loss.diff_arm_weight need the robot domain's empty "
                                 "scene (background [3, S, S])")
            self.set_background(background)

    def _add_optimizers(self) -> None:
        _requires_grad([self.nets["J_D"]], self.cfg.model.finetune_decoder)
        super()._add_optimizers()
        self.optimizers["J_E"] = self._adam(_params(self.nets["J_E"]), self.cfg.optim.encoder_lr)

    def build_networks(self, cfg, dof):
        nets = super().build_networks(cfg, dof)
        m = cfg.model
        if m.generator_condition != "none" or m.generator_composite or cfg.loss.diff_arm_weight > 0:
            # With any of G's levers, G is drawn again after the reference networks (the runs behind
            # docs/results.md drew it so); without them the draws are the paper form's, as before the levers.
            nets["G"] = build_generator(cfg, robot_side=True)
        nets["J_E"] = self._encoder()
        nets["J_D"] = self._decoder(dof)
        return nets

    def _generators(self) -> list[nn.Module]:
        nets = [self.nets["G"], self.nets["F"]]
        return nets + ([self.nets["J_D"]] if self.cfg.model.finetune_decoder else [])

    def encoder_view(self, batch: dict, key: str = "human") -> torch.Tensor:
        """What J_E reads of batch[key]: the frames, or their silhouettes (batch[key + '_enc'])."""
        return self.prepare_images(batch[key + "_enc"] if self.cfg.model.encoder_input == "silhouette" else batch[key])

    def _before_translation(self, batch):
        out = {"joints": self.nets["J_E"](self.encoder_view(batch))}  # J_E(x)
        out["J(x)"] = self.nets["J_D"](out["joints"])  # J(x) = J_D(J_E(x))
        if self.cfg.model.generator_condition != "none":
            out["y_joints"] = batch["joints"].to(self.device)  # a robot-batch frame's own joints
        if self.cfg.model.generator_condition == "joints":
            with torch.no_grad():  # what G reads beside a robot-batch image: J_D of that frame's own joints
                out["J(y)"] = self.nets["J_D"](out["y_joints"])
        return out

    def set_sketch(self, camera, base_pose, tcp_offset: float, limits, preprocess) -> None:
        """The geometry of G's arm sketch (model.generator_condition: sketch; translation/arm_sketch.py): the robot
        camera at the frames' size, world_T_base_link, the TCP offset, the joints' (lower, upper) and the frames'
        preprocessing. Lines are a 32nd of the frame wide (4 px at 128), about the UR10's forearm."""
        self.nets["G"].sketch.set_geometry(camera, base_pose, tcp_offset, *limits, preprocess,
                                           line_px=camera.width / 32)

    def _g(self, images, out, side):
        how = self.cfg.model.generator_condition
        if how == "none":
            return self.nets["G"](images)
        if how == "sketch":  # the joints themselves: G draws their arm sketch
            condition = out["joints"].detach() if side == "human" else out["y_joints"]
        else:
            condition = out["J(x)"].detach() if side == "human" else out["J(y)"]
        return self.nets["G"](images, condition)

    def set_background(self, image: torch.Tensor) -> None:
        """The robot domain's empty scene [3, S, S] in [-1, 1]: what a composite G draws over, and where
        loss.diff_arm_weight finds the arm."""
        self.background = image[None].float().to(self.device)
        if self.cfg.model.generator_composite:
            self.nets["G"].set_background(image.to(self.device))

    def _generator_terms(self, batch, x, y, out):
        """L_full (Eq. 9) and L_JE (Eq. 10) as one dict; they are back-propagated in one call. L_JE's graph holds
        only J_E, so G and F get exactly L_full's gradient and J_E the sum of L_diff's and L_JE's: the same as two
        separate backward passes, at the cost of one."""
        c = self.cfg.loss
        terms = self._cycle_losses(x, y, out)
        if c.lambda_diff > 0:
            g = out["fake_robot"] if c.diff_into != "encoder" else out["fake_robot"].detach()
            j = out["J(x)"] if c.diff_into != "generator" else out["J(x)"].detach()
            if c.diff_arm_weight > 0:  # Eq. 6, weighted where the arm is
                terms["diff"] = c.lambda_diff * L.arm_weighted_l2(g, j, self.background, c.diff_arm_weight)
            else:
                terms["diff"] = c.lambda_diff * L.image_l2(g, j)  # Eq. 6
        if c.lambda_robot_pair > 0:
            terms["robot_pair"] = c.lambda_robot_pair * self.robot_pair_loss(batch, x, y, out)
        if c.lambda_joint_cycle > 0:
            # x -> J -> F should come back to x. J(x) can only carry the 6 joint values J_E chose (J_D renders
            # nothing else), so this cannot be met by a constant encoding: it keeps J_E from collapsing.
            terms["cycle_joint"] = c.lambda_joint_cycle * L.reconstruction_loss(self.nets["F"](out["J(x)"]), x)
        z = out["joints"].float()
        out["joints_next"] = z_next = self.nets["J_E"](self.encoder_view(batch, "human_next")).float()
        if c.lambda_real > 0:  # Eq. 7, on both frames of the pair
            sq, tol = c.squared_joint_distance, self.tolerance
            terms["real"] = c.lambda_real * 0.5 * (L.l_real(z, self.bank, sq, tol, self.bank_sq)
                                                   + L.l_real(z_next, self.bank, sq, tol, self.bank_sq))
        if c.lambda_seq > 0:  # Eq. 8
            terms["seq"] = c.lambda_seq * L.l_seq(z, z_next, c.squared_joint_distance, self.seq_tolerance)
        if c.lambda_robot_label > 0:  # the robot frames' own joints, read directly (the reader R's loss)
            terms["robot_label"] = self.robot_label_loss(batch)
        return terms

    def robot_label_loss(self, batch: dict) -> torch.Tensor:
        """loss.lambda_robot_label times the L1 between J_E's reading of the batch's labelled robot frames (the
        person prior's among them) and their joints."""
        y_label = self.prepare_images(batch["label_robot"])
        if self.cfg.model.encoder_input == "rgb":
            y_label = _jitter(y_label)
        return self.cfg.loss.lambda_robot_label * _label_l1(self.nets["J_E"], y_label,
                                                            batch["label_joints"].to(self.device))

    def robot_pair_loss(self, batch: dict, x: torch.Tensor, y: torch.Tensor | None = None,
                        out: dict | None = None) -> torch.Tensor:
        """|G(x, c(y)) - y| (loss.lambda_robot_pair), L1 weighted where the arm is by 1 + loss.diff_arm_weight, of
        the robot pairs (`robot_pairs`)."""
        return self.pair_l1(*self.robot_pairs(batch, x, y, out))

    def pair_l1(self, drawn: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        w = self.cfg.loss.diff_arm_weight
        return L.arm_weighted_l1(drawn, target, self.background, w) if w > 0 else L.reconstruction_loss(drawn, target)

    def robot_pairs(self, batch: dict, x: torch.Tensor, y: torch.Tensor | None = None,
                    out: dict | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """(G(x, c(y)), y): G draws robot frames from the human frames x and the robot frames' own condition. x does
        not show y's pose, so only the condition can say it. The frames are the batch's y (with `out`'s y_joints)
        unless y is None, and batch['pair_robot'] where the batch has them (loss.robot_pair_batch), each beside one
        of x, repeated."""
        drawn, target = [], []
        if y is not None:
            drawn.append(self._g(x, out, "robot"))
            target.append(y)
        if "pair_robot" in batch:
            joints = batch["pair_joints"].to(self.device)
            more = {"y_joints": joints}
            if self.cfg.model.generator_condition == "joints":
                with torch.no_grad():
                    more["J(y)"] = self.nets["J_D"](joints)
            drawn.append(self._g(x[torch.arange(len(joints), device=x.device) % len(x)], more, "robot"))
            target.append(self.prepare_images(batch["pair_robot"]))
        if not drawn:
            raise ValueError("robot_pair_loss: no robot frames (pass y, or a batch with pair_robot)")
        return torch.cat(drawn), torch.cat(target)

    def _generator_optimizers(self) -> list[str]:
        return ["G", "J_E"]

    def _extra_steps(self) -> None:
        self._step("J_E", _params(self.nets["J_E"]))

    @torch.no_grad()
    def _monitor(self, batch: dict, out: dict) -> dict[str, float]:
        return self.plain_losses(out["joints"], out["joints_next"])

    def monitor_data(self, data) -> dict | None:
        """Held-out demo pairs with their reference joints, and the normalisation to read errors in radians."""
        pairs = data.held_out_pairs()
        if pairs is None:  # human frames without test demos (image folders, a dataset with no test split): no monitor
            return None
        return {**pairs, "limits": [torch.tensor(v) for v in data.joint_limits]}

    @torch.no_grad()
    def monitor(self, state) -> dict[str, float]:
        """J_E on held-out demo pairs: is it tracking the person (spread, error against the reference joints) while
        L_real and L_seq stay low? A collapsed encoder would have both losses near zero and no spread."""
        enc = self.nets["J_E"]
        enc.eval()
        with self.autocast():
            z = enc(self.encoder_view(state)).float().cpu()
            z_next = enc(self.encoder_view(state, "human_next")).float().cpu()
        enc.train()
        lower, upper = state["limits"]
        err = (z - state["reference"]) * (upper - lower)
        plain = self.plain_losses(z, z_next)
        return {**{f"val/{k}": v for k, v in plain.items()},
                "val/spread": float(z.std(0).mean()),
                "val/joint_rmse_rad": float(err.pow(2).mean().sqrt())}

    @torch.no_grad()
    def plain_losses(self, z: torch.Tensor, z_next: torch.Tensor) -> dict[str, float]:
        """The paper's plain L_real and L_seq (L2 norms, unweighted, no tolerance), for watching convergence."""
        z, z_next = z.detach().float().to(self.device), z_next.detach().float().to(self.device)
        nearest = self.bank[L.nearest_in_bank(z, self.bank, bank_sq=self.bank_sq)]
        return {"plain_real": float(L.joint_distance(z, nearest, False).mean()),
                "plain_seq": float(L.joint_distance(z, z_next, False).mean())}

    def _extra_visuals(self, batch, x):
        return {"J(x)": self._before_translation(batch)["J(x)"]}

    def load_decoder(self, state: dict) -> None:
        self.nets["J_D"].load_state_dict(state)


class RendererStage(JointCycleGAN):
    """The renderer stage (`model.renderer_of`, configs/quick_renderer.yaml): a joint model, started from a finished
    joint run, whose training step is G's alone, on robot frames drawn from their own condition (`robot_pairs`); with
    loss.renderer_gan, D_Y also judges the drawings and learns beside G, as in pix2pix. The other networks are never
    stepped, so its checkpoint is the joint run with another G."""

    def train_step(self, batch: dict) -> dict[str, float]:
        d_y, gan = self.nets["D_Y"], self.cfg.loss.renderer_gan
        _requires_grad([d_y], False)
        self.optimizers["G"].zero_grad(set_to_none=True)
        with self.autocast():
            drawn, target = self.robot_pairs(batch, self.prepare_images(batch["human"]))
            terms = {"robot_pair": self.pair_l1(drawn, target)}
            if gan > 0:
                terms["renderer_gan"] = gan * L.gan_loss(d_y(drawn), True, self.cfg.loss.gan_mode)
        sum(terms.values()).backward()
        self._step("G", _params(self.nets["G"]))
        logged = _floats(terms)
        if gan > 0:
            _requires_grad([d_y], True)
            self.optimizers["D"].zero_grad(set_to_none=True)
            mode = self.cfg.loss.gan_mode
            with self.autocast():
                d = 0.5 * (L.gan_loss(d_y(target), True, mode) + L.gan_loss(d_y(drawn.detach()), False, mode))
            d.backward()
            self._step("D", _params(d_y))
            logged["D_Y"] = float(d.detach())
        return logged

    def _stepped(self) -> list[str]:
        return ["G", "D"] if self.cfg.loss.renderer_gan > 0 else ["G"]

    def end_step(self) -> None:
        for name in self._stepped():  # the optimisers this stage steps, alone
            self.schedulers[name].step()

    def learning_rates(self) -> dict[str, float]:
        return {k: self.optimizers[k].param_groups[0]["lr"] for k in self._stepped()}


MODELS: dict[str, type[TranslationModel]] = {
    "cyclegan": CycleGAN,
    "joint_decoder": JointDecoderPretrain,
    "joint": JointCycleGAN,
}


def model_class(cfg: TrainConfig) -> type[TranslationModel]:
    """The class that trains `cfg`: its mode's (`MODELS`), or the renderer stage's for a joint run's `renderer_of`."""
    return RendererStage if cfg.model.mode == "joint" and cfg.model.renderer_of else MODELS[cfg.model.mode]
