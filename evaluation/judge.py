"""The judge: a joint regressor trained from scratch on the robot renders, to read joints off translated images.

It is the image-translation "FCN-score" idea applied to joints. A network that has only ever seen real robot
renders is shown G(x). If G(x) is a faithful robot image of the person's pose, the judge reads back the reference
joints. Its penultimate features also serve for KID, a distribution distance to real renders that needs no ground
truth. Nothing is downloaded: the judge is the project's own J_E architecture (`translation/joint_branch.py`,
the shared encoder code) trained supervised on the joint-labelled robot frames, with whole episodes held out to
measure its own accuracy.

Its training data should be many independent poses, not a few long trajectories: on the 1,200 frames of 30
random-motion episodes that the models train on, it learned the episodes by heart (joint error on held-out
episodes near chance). `make demo` renders it 4,000 frames in 1,000 short episodes of 4 frames
(`data/demo/judge`) and scores it on the models' robot dataset, which it never saw.

    python evaluate.py judge --robot data/demo/judge --held-out data/demo/robot --out runs/judge/judge.pt
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from h2r.compute import precision
from h2r.datasets.robot_frames import RobotFrames
from h2r.datasets.transforms import Preprocess, Silhouette, silhouette_augment
from h2r.evaluation.metrics import joint_sq_error
from h2r.translation.joint_branch import JointEncoder
from torch import nn
from tqdm import tqdm

from h2r import checkpoints as ckpt_io


def to_input(images: np.ndarray, size: int, box: tuple[float, float, float] | None = None,
             background: np.ndarray | None = None) -> torch.Tensor:
    """uint8 [N, H, W, 3] -> float [N, 3, size, size] in [-1, 1] (area resize when shrinking); `background` (the
    empty scene) first turns each frame into its silhouette, `box` then cuts the fixed square (top, left, side
    fractions: `datasets.transforms.Preprocess`)."""
    out = []
    cut = Preprocess(size, size, box).square if box is not None else None
    for img in images:
        if background is not None:
            img = Silhouette(background)(img)
        if cut is not None:
            img = cut(img)
        if img.shape[0] != size or img.shape[1] != size:
            interp = cv2.INTER_AREA if img.shape[0] > size else cv2.INTER_LINEAR
            img = cv2.resize(img, (size, size), interpolation=interp)
        out.append(img)
    x = torch.from_numpy(np.stack(out)).permute(0, 3, 1, 2).float()
    return x / 127.5 - 1.0


class Judge:
    def __init__(self, net: JointEncoder, size: int, names: list[str], lower: np.ndarray, upper: np.ndarray,
                 info: dict | None = None, box: tuple[float, float, float] | None = None,
                 background: np.ndarray | None = None):
        self.net, self.size, self.names = net.eval(), size, list(names)
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.info = info or {}
        self.box = tuple(box) if box is not None else None  # the workspace crop of full frames, if it reads one
        self.background = background  # the empty scene, if it reads silhouettes

    @torch.inference_mode()
    def read(self, images: np.ndarray, batch: int = 64, cut: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Joints in radians [N, dof] and penultimate features [N, F] of uint8 robot images [N, H, W, 3]. Full
        frames are cut to the judge's box (if it has one); `cut=False` for images that already are that cut."""
        joints, feats = [], []
        box = self.box if cut else None
        for i in range(0, len(images), batch):
            h = self.net.features(to_input(images[i:i + batch], self.size, box, self.background)).flatten(1)
            layers = self.net.head.layers
            for layer in layers[:-1]:
                h = nn.functional.leaky_relu(layer(h.unsqueeze(0)).squeeze(0), self.net.head.negative_slope)
            feats.append(h.numpy())
            z = torch.sigmoid(layers[-1](h.unsqueeze(0)).squeeze(0)).numpy()
            joints.append(self.lower + z * (self.upper - self.lower))
        return np.concatenate(joints), np.concatenate(feats)

    def save(self, path: Path) -> Path:
        config = {"size": self.size, "ngf": self.net.ngf, "max_channels": self.net.max_channels,
                  "box": list(self.box) if self.box is not None else None,
                  "background": None if self.background is None else torch.from_numpy(self.background)}
        return ckpt_io.save(path, {"mode": "judge", "step": self.info.get("steps", 0),
                                   "config": config, "networks": {"judge": self.net.state_dict()},
                                   "joints": {"names": self.names, "lower": self.lower.tolist(),
                                              "upper": self.upper.tolist()}, "info": self.info}, ckpt_io.JUDGE)

    @classmethod
    def load(cls, path: Path) -> Judge:
        ckpt = ckpt_io.load(path, ckpt_io.JUDGE)
        j, c = ckpt["joints"], ckpt["config"]
        net = judge_network(len(j["names"]), int(c["size"]), int(c["ngf"]), int(c["max_channels"]))
        net.load_state_dict(ckpt["networks"]["judge"])
        return cls(net, int(ckpt["config"]["size"]), j["names"], j["lower"], j["upper"], ckpt.get("info"),
                   c.get("box"), None if c.get("background") is None else c["background"].numpy())


def judge_network(dof: int, size: int, ngf: int = 16, max_channels: int = 128,
                  norm: str = "instance") -> JointEncoder:
    net = JointEncoder(dof, size, ngf=ngf, max_channels=max_channels, norm=norm)
    net.ngf, net.max_channels = ngf, max_channels
    return net


def _labelled(robot_dir: Path) -> tuple[RobotFrames, np.ndarray]:
    data = RobotFrames(robot_dir, load_masks=False)
    return data, np.stack([data.rgb(i) for i in range(len(data))])


class _GradReverse(torch.autograd.Function):
    """Identity forward, gradient times -scale backward (DANN's gradient reversal layer)."""

    @staticmethod
    def forward(ctx, x, scale: float):
        ctx.scale = scale
        return x.view_as(x)

    @staticmethod
    def backward(ctx, g):
        return -ctx.scale * g, None


def train_judge(robot_dir: Path, held_out_dir: Path | None = None, size: int = 64, steps: int = 1500,
                batch: int = 32, lr: float = 1e-3, ngf: int = 16, seed: int = 0, progress: bool = True,
                box: tuple[float, float, float] | None = None, tcp: nn.Module | None = None,
                tcp_weight: float = 0.0, domain_images: np.ndarray | None = None,
                dann_weight: float = 0.0, background: np.ndarray | None = None,
                shape_augment: int = 0, bf16: bool | str = "auto") -> Judge:
    """Train on the robot frames of `robot_dir` at `size` px, and score on `held_out_dir` (another robot dataset
    of the same scene), or on every fifth episode of `robot_dir`, held out, when there is none.

    Options of the reader R (bench/joint_ceiling.py): `box` cuts the workspace crop first; `tcp` (a
    `robot.kinematics_torch.TcpKinematics`) with `tcp_weight` adds the TCP distance (metres) between the read and
    the true joints to the joint L1; `domain_images` (unlabelled uint8 frames of another domain: the person) with
    `dann_weight` adds a domain-adversarial loss (DANN, Ganin et al. 2016): a discriminator tells robot features from
    those of `domain_images` through a gradient reversal, so that the features stop telling the domains apart;
    `background` (the empty scene, uint8 [H, W, 3]) makes it read silhouettes (`datasets.transforms.Silhouette`)
    instead of colours;
    `shape_augment` (pixels) changes their shape (`datasets.transforms.silhouette_augment`)."""
    data, images = _labelled(robot_dir)
    episodes = np.asarray(data.labels["episode"])
    test = (episodes % 5 == 4) if held_out_dir is None else np.zeros(len(data), bool)
    if held_out_dir is None and not test.any():  # fewer than 5 episodes: hold out the last one
        test = episodes == episodes.max()
    x_all = to_input(images, size, box, background)
    z_all = torch.from_numpy(np.asarray(data.labels["joints_norm"], np.float32))
    tr = np.flatnonzero(~test)
    torch.manual_seed(seed)
    net = judge_network(z_all.shape[1], size, ngf, 8 * ngf)
    params = list(net.parameters())
    dann = domain_images is not None and dann_weight > 0
    if dann:
        x_dom = to_input(domain_images, size, box, background)
        feat = net.features(x_all[:1]).flatten(1).shape[1]
        critic = nn.Sequential(nn.Linear(feat, 256), nn.LeakyReLU(0.2), nn.Linear(256, 1))
        params += list(critic.parameters())
    opt = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    rng = np.random.default_rng(seed)
    prec = precision.resolve(bf16, "cpu", "the judge's --precision")
    if progress:
        print(f"judge: {steps} steps in {prec.describe()}", file=sys.stderr)
    t0 = time.perf_counter()
    net.train()

    def jitter(xb):  # photometric jitter so that the reader reads geometry, not the renderer's exact colours
        return (xb * torch.empty(len(xb), 1, 1, 1).uniform_(0.8, 1.2)
                + torch.empty(len(xb), 3, 1, 1).uniform_(-0.1, 0.1)).clamp(-1, 1)

    for step in tqdm(range(steps), desc="judge", unit="step", disable=not progress):
        idx = rng.choice(tr, batch)
        xb = jitter(x_all[idx]) if not shape_augment else silhouette_augment(x_all[idx], shape_augment, rng)
        with precision.autocast(prec):
            if dann:
                xd = jitter(x_dom[rng.choice(len(x_dom), batch)])
                h = net.features(torch.cat([xb, xd])).flatten(1)
                z = torch.sigmoid(net.head(h[:batch]))
                # DANN's schedule: the reversal's weight ramps from 0 to dann_weight over the run.
                ramp = dann_weight * (2 / (1 + np.exp(-10 * step / steps)) - 1)
                logits = critic(_GradReverse.apply(h, float(ramp)))
                dom = torch.cat([torch.ones(batch, 1), torch.zeros(batch, 1)])
                d_loss = nn.functional.binary_cross_entropy_with_logits(logits.float(), dom)
            else:
                z = net(xb)
            z = z.float()
            loss = nn.functional.l1_loss(z, z_all[idx])
            if tcp is not None and tcp_weight > 0:
                loss = loss + tcp_weight * (tcp(z) - tcp(z_all[idx])).norm(dim=-1).mean()
            if dann:
                loss = loss + d_loss
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
    lower, upper = np.asarray(data.manifest["joints"]["lower"]), np.asarray(data.manifest["joints"]["upper"])
    judge = Judge(net, size, data.joint_names, lower, upper, box=box, background=background)
    if held_out_dir is not None:
        held, held_images = _labelled(held_out_dir)
        if held.joint_names != data.joint_names:
            raise ValueError(f"{held_out_dir}: joints {held.joint_names}, the judge's data has {data.joint_names}")
        q_true = np.asarray(held.labels["joints_rad"])
    else:
        held_images, q_true = images[test], np.asarray(data.labels["joints_rad"])[test]
    q_pred, _ = judge.read(held_images)
    rmse = np.sqrt(joint_sq_error(q_pred, q_true).mean(axis=0))
    judge.info = {"robot_dataset": str(robot_dir), "held_out": str(held_out_dir or f"{robot_dir} (every 5th episode)"),
                  "steps": steps, "size": size, "ngf": ngf, "train_frames": int(len(tr)),
                  "held_out_frames": int(len(q_true)), "train_s": time.perf_counter() - t0,
                  "box": list(box) if box is not None else None, "tcp_weight": tcp_weight if tcp is not None else 0.0,
                  "dann_weight": dann_weight if dann else 0.0, "runtime": prec.to_dict(),
                  "held_out_joint_rmse_rad": rmse.tolist(), "held_out_joint_rmse_rad_mean": float(rmse.mean())}
    return judge
