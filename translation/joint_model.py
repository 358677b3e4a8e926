"""`model.mode: joint`: the full method, CycleGAN plus the joint branch J = J_D . J_E (Eq. 6-10).

Where each gradient flows is in translation/models.py's docstring."""

from __future__ import annotations

import torch
from h2r.translation import losses as L
from h2r.translation.cyclegan_model import CycleGAN
from h2r.translation.model_base import build_generator, jitter, label_l1, set_requires_grad, trainable_params
from h2r.translation.train_config import TrainConfig
from torch import nn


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
        set_requires_grad([self.nets["J_D"]], self.cfg.model.finetune_decoder)
        super()._add_optimizers()
        self.optimizers["J_E"] = self._adam(trainable_params(self.nets["J_E"]), self.cfg.optim.encoder_lr)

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
            y_label = jitter(y_label)
        return self.cfg.loss.lambda_robot_label * label_l1(self.nets["J_E"], y_label,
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
        self._step("J_E", trainable_params(self.nets["J_E"]))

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
