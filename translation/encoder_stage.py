"""J_E alone (`model.encoder_alone`): a joint run whose training step is J_E's, on the robot frames' own joints.

Where J_E's one teacher is the robot labels (configs/quick_joint.yaml: L_diff goes into G only, the joint cycle,
L_real and L_seq are off; TrainConfig refuses the rest), the CycleGAN beside J_E changes nothing of it: the same data
draws (`TrainingData.batch`, one generator per step), J_E's own Adam and schedule, the same loss. So this run's J_E is
the full joint run's up to floating-point rounding (tests/translation/test_encoder_stage.py), without the CycleGAN's
70% of the step. G, F and the discriminators stay as drawn and are listed as untrained in the checkpoint;
`python -m translation join` puts a renderer stage's G beside this J_E, which is the route's model in `make demo`.
"""

from __future__ import annotations

import torch
from h2r.translation.joint_model import JointCycleGAN


class EncoderStage(JointCycleGAN):
    """A joint model of which only J_E learns (from the robot labels); the other networks are never stepped."""

    def train_step(self, batch: dict) -> dict[str, float]:
        opt = self.optimizers["J_E"]
        opt.zero_grad(set_to_none=True)
        with self.autocast():
            loss = self.robot_label_loss(batch)
        loss.backward()
        self._step("J_E", list(self.nets["J_E"].parameters()))
        return {"robot_label": float(loss.detach())}

    def end_step(self) -> None:
        self.schedulers["J_E"].step()

    def learning_rates(self) -> dict[str, float]:
        return {"J_E": self.optimizers["J_E"].param_groups[0]["lr"]}

    def untrained(self) -> list[str]:
        """Every network but J_E, and J_D where it was pre-trained (model.joint_decoder; else the join brings it)."""
        kept = ("J_E", "J_D") if self.cfg.model.joint_decoder else ("J_E",)
        return [name for name in self.nets if name not in kept]

    @torch.no_grad()
    def visuals(self, batch: dict) -> dict[str, torch.Tensor]:
        """What J_E reads of a human frame and its reading rendered by J_D (where J_D is the pre-trained one),
        beside a robot frame."""
        x, y = self.prepare_images(batch["human"]), self.prepare_images(batch["robot"])
        with self.autocast():
            view = self.encoder_view(batch)
            j = self.nets["J_D"](self.nets["J_E"](view)) if self.cfg.model.joint_decoder else None
        out = {"human": x.float(), "J_E reads": view.float(), "robot": y.float()}
        return out if j is None else {**out, "J(x)": j.float()}
