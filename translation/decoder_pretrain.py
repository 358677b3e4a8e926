"""`model.mode: joint_decoder`: J_D pre-trained from the robot renders (Eq. 5)."""

from __future__ import annotations

import numpy as np
import torch
from h2r.translation import losses as L
from h2r.translation.model_base import TranslationModel, floats, set_requires_grad, trainable_params
from h2r.translation.train_config import TrainConfig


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
        self.optimizers["J_D"] = self._adam(trainable_params(self.nets["J_D"]))
        if "D_Y" in self.nets:
            self.optimizers["D"] = self._adam(trainable_params(self.nets["D_Y"]))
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
            set_requires_grad([n["D_Y"]], False)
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
        self._step("J_D", trainable_params(n["J_D"]))
        logged = floats(terms)
        if gan:
            set_requires_grad([n["D_Y"]], True)
            self.optimizers["D"].zero_grad(set_to_none=True)
            with self.autocast():
                d = 0.5 * (L.gan_loss(n["D_Y"](y), True, c.gan_mode)
                           + L.gan_loss(n["D_Y"](fake.detach()), False, c.gan_mode))
            d.backward()
            self._step("D", trainable_params(n["D_Y"]))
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
