"""`model.mode: cyclegan`: the reference CycleGAN (L_CYC, Eq. 1-4), the base of the joint model."""

from __future__ import annotations

import torch
from h2r.translation import losses as L
from h2r.translation.image_pool import ImagePool
from h2r.translation.model_base import TranslationModel, floats, set_requires_grad, trainable_params
from h2r.translation.train_config import TrainConfig
from torch import nn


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
        self.optimizers["G"] = self._adam(trainable_params(*self._generators()))
        self.optimizers["D"] = self._adam(trainable_params(self.nets["D_X"], self.nets["D_Y"]))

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
        set_requires_grad([n["D_X"], n["D_Y"]], True)
        self.optimizers["D"].zero_grad(set_to_none=True)
        with self.autocast():
            fake_y = self.pools["fake_robot"].query(out["fake_robot"])
            fake_x = self.pools["fake_human"].query(out["fake_human"])
            d_y = 0.5 * (L.gan_loss(n["D_Y"](y), True, c.gan_mode) + L.gan_loss(n["D_Y"](fake_y), False, c.gan_mode))
            d_x = 0.5 * (L.gan_loss(n["D_X"](x), True, c.gan_mode) + L.gan_loss(n["D_X"](fake_x), False, c.gan_mode))
        (d_y + d_x).backward()
        self._step("D", trainable_params(n["D_X"], n["D_Y"]))
        return {"D_Y": float(d_y.detach()), "D_X": float(d_x.detach())}

    def _generator_terms(self, batch, x, y, out) -> dict[str, torch.Tensor]:
        return self._cycle_losses(x, y, out)

    def train_step(self, batch: dict) -> dict[str, float]:
        x, y = self.prepare_images(batch["human"]), self.prepare_images(batch["robot"])
        n = self.nets
        set_requires_grad([n["D_X"], n["D_Y"]], False)  # the generators' step does not train the discriminators
        for name in self._generator_optimizers():
            self.optimizers[name].zero_grad(set_to_none=True)
        with self.autocast():
            out = self._translate(batch, x, y)
            terms = self._generator_terms(batch, x, y, out)
        sum(terms.values()).backward()
        logged = floats(terms)
        logged.update(self._monitor(batch, out))
        self._step("G", trainable_params(*self._generators()))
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
