"""The renderer stage (`model.renderer_of`): a finished joint run's G trained again on robot pairs."""

from __future__ import annotations

from translation import losses as L
from translation.joint_model import JointCycleGAN
from translation.model_base import floats, set_requires_grad, trainable_params


class RendererStage(JointCycleGAN):
    """The renderer stage (`model.renderer_of`, configs/quick_renderer.yaml): a joint model, started from a finished
    joint run, whose training step is G's alone, on robot frames drawn from their own condition (`robot_pairs`); with
    loss.renderer_gan, D_Y also judges the drawings and learns beside G, as in pix2pix. The other networks are never
    stepped, so its checkpoint is the joint run with another G."""

    def train_step(self, batch: dict) -> dict[str, float]:
        d_y, gan = self.nets["D_Y"], self.cfg.loss.renderer_gan
        set_requires_grad([d_y], False)
        self.optimizers["G"].zero_grad(set_to_none=True)
        with self.autocast():
            drawn, target = self.robot_pairs(batch, self.prepare_images(batch["human"]))
            terms = {"robot_pair": self.pair_l1(drawn, target)}
            if gan > 0:
                terms["renderer_gan"] = gan * L.gan_loss(d_y(drawn), True, self.cfg.loss.gan_mode)
        sum(terms.values()).backward()
        self._step("G", trainable_params(self.nets["G"]))
        logged = floats(terms)
        if gan > 0:
            set_requires_grad([d_y], True)
            self.optimizers["D"].zero_grad(set_to_none=True)
            mode = self.cfg.loss.gan_mode
            with self.autocast():
                d = 0.5 * (L.gan_loss(d_y(target), True, mode) + L.gan_loss(d_y(drawn.detach()), False, mode))
            d.backward()
            self._step("D", trainable_params(d_y))
            logged["D_Y"] = float(d.detach())
        return logged

    def _stepped(self) -> list[str]:
        return ["G", "D"] if self.cfg.loss.renderer_gan > 0 else ["G"]

    def end_step(self) -> None:
        for name in self._stepped():  # the optimisers this stage steps, alone
            self.schedulers[name].step()

    def learning_rates(self) -> dict[str, float]:
        return {k: self.optimizers[k].param_groups[0]["lr"] for k in self._stepped()}
