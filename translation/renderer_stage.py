"""The renderer stage (`model.renderer`): a joint run's G trained again on robot pairs, from the finished joint run
(`model.renderer_of`) or alone beside it and joined to it afterwards (`join`, `python -m translation join`)."""

from __future__ import annotations

from pathlib import Path

import torch
from h2r.translation import checkpoint as ckpt_io
from h2r.translation import losses as L
from h2r.translation.joint_model import JointCycleGAN
from h2r.translation.model_base import floats, set_requires_grad, trainable_params
from h2r.translation.train_config import TrainConfig

from h2r import checkpoints as envelope
from h2r import typed_config

# What a renderer stage may change of its joint run's config: the stage's own keys. All else of `model` and `data`
# (the networks, J_E's input, the robot data and its crop) must be the joint run's, for its J_E to read as it learnt.
# The model keys a renderer stage may hold otherwise than its joint run: G's size too, for a fresh G.
RENDERER_KEYS = ("joint_decoder", "renderer", "renderer_of", "renderer_init", "encoder_alone", "g_ngf", "g_blocks")


def check_renderer_of(cfg: TrainConfig, joint_run: ckpt_io.Checkpoint, path: str | Path | None = None) -> None:
    """model.renderer_of (or `path`, a joint run a renderer stage is joined to) must be a finished joint run of this
    config's model and data."""
    path = path or cfg.model.renderer_of
    theirs_model = joint_run.config["model"]
    if joint_run.mode != "joint" or theirs_model.get("renderer_of") or theirs_model.get("renderer"):
        kind = "renderer stage" if joint_run.mode == "joint" else f"'{joint_run.mode}'"
        raise envelope.CheckpointError(f"{path}: model.renderer_of must be a joint run's checkpoint, found a {kind} "
                                      f"one")
    if cfg.model.renderer_init == "joint_run" and "G" in joint_run.untrained:
        raise envelope.CheckpointError(f"{path}: model.renderer_init: joint_run starts G from the joint run's G, which "
                                      f"never trained (a run of J_E alone, model.encoder_alone); give "
                                      f"model.renderer_init: fresh")
    ours = typed_config.to_dict(cfg)
    if cfg.model.renderer_init == "joint_run":
        size = [f"model.{k} (this run {ours['model'][k]!r}, the joint run {theirs_model.get(k, 0)!r})"
                for k in ("g_ngf", "g_blocks") if theirs_model.get(k, 0) != ours["model"][k]]
        if size:
            raise envelope.CheckpointError(f"{path}: model.renderer_init: joint_run starts G from the joint run's G, "
                                          f"so G's size must be its own, but {'; '.join(size)}; give "
                                          f"model.renderer_init: fresh")
    differ = [f"{section}.{k} (this run {ours[section][k]!r}, the joint run {theirs.get(k)!r})"
              for section in ("model", "data") for theirs in [joint_run.config[section]]
              for k in ours[section] if k not in RENDERER_KEYS and theirs.get(k, ours[section][k]) != ours[section][k]]
    if differ:
        raise envelope.CheckpointError(f"{path}: the renderer stage must use its joint run's model and data, but "
                                      f"{'; '.join(differ)}")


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

    def monitor_data(self, data) -> dict | None:
        """Trained alone, J_E is untrained until the join: nothing of it to monitor."""
        return None if self.cfg.model.renderer_alone else super().monitor_data(data)

    def visuals(self, batch: dict) -> dict:
        """Trained alone, J_E's sketch of a human frame says nothing yet: the robot pairs G draws, beside their
        frames."""
        if not self.cfg.model.renderer_alone:
            return super().visuals(batch)
        with self.autocast():
            drawn, target = self.robot_pairs(batch, self.prepare_images(batch["human"]))
        return {"G(x, sketch(y))": drawn.float(), "y": target.float()}

    def _stepped(self) -> list[str]:
        return ["G", "D"] if self.cfg.loss.renderer_gan > 0 else ["G"]

    def end_step(self) -> None:
        for name in self._stepped():  # the optimisers this stage steps, alone
            self.schedulers[name].step()

    def learning_rates(self) -> dict[str, float]:
        return {k: self.optimizers[k].param_groups[0]["lr"] for k in self._stepped()}

    def untrained(self) -> list[str]:
        """Trained alone, every network but G (and J_D, pre-trained) is as drawn until the join."""
        return [n for n in self.nets if n not in ("G", "J_D")] if self.cfg.model.renderer_alone else []


def join(renderer: str | Path, joint_run: str | Path, out: str | Path, joint_decoder: str | Path | None = None) -> Path:
    """The route's model from a renderer stage trained alone (`renderer`, its finished checkpoint) and the finished
    joint run it belongs to: the stage's checkpoint with every network but G the joint run's, and model.renderer_of
    naming the joint run. It is the checkpoint the stage would have written had it started from the joint run (G's
    training reads nothing of it). A joint run of J_E alone trained without J_D (no model.joint_decoder) takes its
    J_D from `joint_decoder`, the pre-trained J_D: the checkpoint it would have been with model.joint_decoder, since J_E
    reads nothing of J_D. Refused, naming the file: a checkpoint that is not a renderer stage trained alone, one not
    finished, a joint run of another model, data or robot; a joint run without J_D and no `joint_decoder`, or with
    another J_D than `joint_decoder`'s."""
    r = ckpt_io.Checkpoint.read(renderer)
    cfg = typed_config.from_dict(TrainConfig, r.config, f"{renderer} (its config)")
    if r.mode != "joint" or not cfg.model.renderer_alone:
        what = "a renderer stage started from its joint run" if cfg.model.renderer else f"a '{r.mode}' run"
        raise ckpt_io.CheckpointError(f"{renderer}: join takes a renderer stage trained alone (model.renderer: true, "
                                      f"no model.renderer_of), found {what}")
    if r.step < cfg.optim.steps:
        raise ckpt_io.CheckpointError(f"{renderer}: the renderer stage is at step {r.step} of {cfg.optim.steps}; "
                                      "finish it first (train.py --resume auto --out ITS_RUN)")
    j = ckpt_io.Checkpoint.read(joint_run)
    check_renderer_of(cfg, j, joint_run)
    ckpt_io.check_joints(j, r.joint_names, joint_run, f"the renderer stage {renderer}")
    if j.step < int(j.config["optim"]["steps"]):
        raise ckpt_io.CheckpointError(f"{joint_run}: the joint run is at step {j.step} of "
                                      f"{j.config['optim']['steps']}; join takes a finished one")
    networks = {name: r.network("G") if name == "G" else j.network(name) for name in r["networks"]}
    model = {**r["config"]["model"], "renderer_of": str(joint_run)}
    if joint_decoder is not None or "J_D" in j.untrained:
        d_net = decoder_network(joint_decoder, j, joint_run)
        if "J_D" in j.untrained:
            networks["J_D"], model["joint_decoder"] = d_net, str(joint_decoder)
        elif any(not torch.equal(d_net[k], v) for k, v in j.network("J_D").items()):
            raise ckpt_io.CheckpointError(f"{joint_run}: the joint run's J_D is not {joint_decoder}'s; leave "
                                          f"--joint-decoder out to keep the joint run's own")
    payload = {**r, "networks": networks, "config": {**r["config"], "model": model}}
    # a joint run of J_E alone: F, D_X, D_Y (and J_D until it is put in here)
    payload["untrained"] = [name for name in j.untrained if name not in ("G", "J_D")]
    return ckpt_io.save(Path(out), payload)


def decoder_network(path: str | Path | None, joint_run: ckpt_io.Checkpoint, joint_path: str | Path) -> dict:
    """J_D's weights from the pre-trained J_D at `path`, checked against the joint run it goes into."""
    if path is None:
        raise ckpt_io.CheckpointError(f"{joint_path}: the joint run trained J_E alone without J_D (no "
                                      f"model.joint_decoder); give the pre-trained J_D (python -m translation join "
                                      f"--joint-decoder runs/quick_joint_decoder/checkpoints/final.pt)")
    d = ckpt_io.Checkpoint.read(path)
    ckpt_io.check_decoder(d, path, int(joint_run.config["data"]["crop_size"]), joint_run.preprocess.get("box"))
    ckpt_io.check_joints(d, joint_run.joint_names, path, f"the joint run {joint_path}")
    return d.network("J_D")
