"""The three training modes, selected by `model.mode`: `cyclegan`, `joint_decoder`, `joint` (see `MODELS`), and
the renderer stage and J_E alone; one file each (cyclegan_model.py, decoder_pretrain.py, joint_model.py,
renderer_stage.py, encoder_stage.py), what they share in model_base.py.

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
- J_E alone (`model.encoder_alone`; `EncoderStage`, encoder_stage.py): joint mode whose step is J_E's on the robot
  labels, where they are its one teacher (the full run's J_E up to rounding); make demo's joint run.
- Our additions, off by default: J_E may read the frame's silhouette instead of the frame (`model.encoder_input`;
  the batch's `*_enc` images), and learn the robot frames' own joints (`loss.lambda_robot_label`). They train J_E only.

A model's `train_step(batch)` returns its losses as a dict of floats; the trainer logs whatever comes back.
"""

from __future__ import annotations

from h2r.translation.cyclegan_model import CycleGAN
from h2r.translation.decoder_pretrain import JointDecoderPretrain
from h2r.translation.encoder_stage import EncoderStage
from h2r.translation.joint_model import JointCycleGAN
from h2r.translation.model_base import TranslationModel
from h2r.translation.renderer_stage import RendererStage
from h2r.translation.train_config import TrainConfig

MODELS: dict[str, type[TranslationModel]] = {
    "cyclegan": CycleGAN,
    "joint_decoder": JointDecoderPretrain,
    "joint": JointCycleGAN,
}


def model_class(cfg: TrainConfig) -> type[TranslationModel]:
    """The class that trains `cfg`: its mode's (`MODELS`), the renderer stage's (`model.renderer`) or J_E's alone
    (`model.encoder_alone`) for a joint run."""
    if cfg.model.mode == "joint" and cfg.model.renderer:
        return RendererStage
    return EncoderStage if cfg.model.mode == "joint" and cfg.model.encoder_alone else MODELS[cfg.model.mode]
