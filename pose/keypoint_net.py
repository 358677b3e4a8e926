"""The synthetic pose estimator: a small keypoint network trained on the renderer's own ground truth.

The usual way a simulator trains a detector: render the synthetic person moving at random with randomised
appearance (`python -m render human-demos --random-frames N`), and learn its keypoints from the renderer's labels.
Per keypoint (sim/skeleton.py's KEYPOINTS, the right palm among them) the network gives

- a heatmap over the image, whose expectation (soft-argmax, "integral regression", Sun et al. 2018) is the
  keypoint's pixel: differentiable and sub-pixel, so the loss can be taken on the pixel itself;
- a depth map, read at the same heatmap: the keypoint's depth along the camera axis (metres).

Pixel and depth put the keypoint in the world through the calibrated camera (the ray of the pixel at that depth),
so the training loss is taken both on the pixel (2D) and on the world point (3D, in metres), with the palm weighted
most: it is what the robot's gripper follows. A presence head (is there a person at all) is trained against frames
of the scene without anyone in it: the empty scene and the robot moving in it.

The network sees a fixed box of the frame around where the person stands (derived from the training keypoints,
with a margin, stored in the checkpoint), so its pixels go to the person and not to the room. It is made for the
scene and camera it was trained in; MediaPipe is the estimator for other videos (pose/estimators.py).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
import torch
from h2r.compute import precision
from h2r.datasets import format as fmt
from h2r.datasets.camera_file import from_manifest
from h2r.datasets.format import dataset_scene
from h2r.datasets.human_demos import load_truth, read_manifest, sequence_dir
from h2r.datasets.images import read_image
from h2r.datasets.sequences import image_files
from h2r.sim.skeleton import KEYPOINTS
from h2r.sim.stage import RobotStage
from torch import nn
from tqdm import tqdm

from h2r import checkpoints as ckpt_io
from h2r import compute

MODE = "pose_estimator"
HAND = KEYPOINTS.index("right_hand")


@dataclass
class KeypointNetConfig:
    input_size: int = 96  # the crop box is resized to this (96 px: the crop's own size at 128 px frames)
    width: int = 32  # channels of the first stage; doubled at each of the two later stages
    steps: int = 3000
    batch: int = 48
    lr: float = 2e-3
    weight_decay: float = 1e-4
    hand_weight: float = 3.0  # the palm's share of the keypoint loss, against 1 for every other keypoint
    world_weight: float = 10.0  # per metre of 3D error, against 10 per crop side of 2D error (~1 cm ~ 1 px)
    crop_margin: float = 0.12  # of the keypoints' box side, added on every side
    negatives: int = 300  # frames without a person for the presence head
    seed: int = 0
    bf16: bool | Literal["auto"] = "auto"  # bf16 autocast: auto (where the CPU runs it natively: AMX, AVX512-BF16),
    #                                        true or false (compute/precision.py)
    threads: int = 0  # torch threads (0: H2R_THREADS, else the cores this process may use)
    channels_last: bool = True  # NHWC for the convolutions: 1.4x a bf16 step on AMX, level in fp32 (docs/results.md)

    def __post_init__(self):
        for name in ("input_size", "width", "steps", "batch"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, found {getattr(self, name)}")
        for name in ("lr", "weight_decay", "hand_weight", "world_weight", "crop_margin"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0 or (name == "lr" and value == 0):
                raise ValueError(f"{name} must be a finite number {'above' if name == 'lr' else 'of at least'} 0, "
                                 f"found {value}")
        if self.negatives < 0 or self.threads < 0:
            raise ValueError(f"negatives and threads must be 0 or more, found {self.negatives} and {self.threads}")


def _block(cin: int, cout: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
                         nn.Conv2d(cout, cout, 3, 1, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class KeypointNet(nn.Module):
    """uint8-derived images [B, 3, S, S] in [-1, 1] -> (uv [B, K, 2] in [0, 1] of the crop, depth [B, K] in
    normalised units, presence logit [B]). Heatmaps live at S/4; an encoder to S/16 and one skip back to S/4."""

    def __init__(self, keypoints: int = len(KEYPOINTS), width: int = 32):
        super().__init__()
        w = width
        self.stem = nn.Sequential(nn.Conv2d(3, w, 3, 2, 1, bias=False), nn.BatchNorm2d(w), nn.ReLU(inplace=True))
        self.s4 = _block(w, w * 2, 2)  # S/4
        self.s8 = _block(w * 2, w * 4, 2)  # S/8
        self.s16 = _block(w * 4, w * 4, 2)  # S/16: context of the whole body
        self.up = nn.Sequential(nn.Conv2d(w * 4 + w * 4, w * 2, 1, bias=False), nn.BatchNorm2d(w * 2),
                                nn.ReLU(inplace=True))
        self.fuse = nn.Sequential(nn.Conv2d(w * 2 + w * 2, w * 2, 3, 1, 1, bias=False), nn.BatchNorm2d(w * 2),
                                  nn.ReLU(inplace=True))
        self.heat = nn.Conv2d(w * 2, keypoints, 1)
        self.depth = nn.Conv2d(w * 2, keypoints, 1)
        self.presence = nn.Linear(w * 4, 1)
        self.k = keypoints

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        f4 = self.s4(self.stem(x))
        f8 = self.s8(f4)
        f16 = self.s16(f8)
        up16 = nn.functional.interpolate(f16, size=f8.shape[-2:], mode="nearest")
        f = self.up(torch.cat([f8, up16], 1))
        f = self.fuse(torch.cat([f4, nn.functional.interpolate(f, size=f4.shape[-2:], mode="bilinear",
                                                                 align_corners=False)], 1))
        logits = self.heat(f).float().flatten(2)  # [B, K, h*w]
        prob = torch.softmax(logits, -1)
        h, w = f.shape[-2:]
        ys = (torch.arange(h, device=x.device, dtype=torch.float32) + 0.5) / h
        xs = (torch.arange(w, device=x.device, dtype=torch.float32) + 0.5) / w
        gy, gx = torch.meshgrid(ys, xs, indexing="ij")
        u = (prob * gx.reshape(1, 1, -1)).sum(-1)
        v = (prob * gy.reshape(1, 1, -1)).sum(-1)
        depth = (prob * self.depth(f).float().flatten(2)).sum(-1)
        presence = self.presence(f16.float().mean((2, 3))).squeeze(-1)
        return torch.stack([u, v], -1), depth, presence


@dataclass
class Crop:
    """A square box of the (square, `frame_size`) frame: columns x0..x0+side, rows y0..y0+side, in pixels."""

    x0: float
    y0: float
    side: float
    frame_size: int

    def to_dict(self) -> dict:
        return asdict(self)

    def cut(self, frames: np.ndarray, size: int) -> np.ndarray:
        """uint8 [N, H, W, 3] frames (square, any size) -> [N, size, size, 3] crops (an affine warp: exact for
        fractional boxes and boxes reaching out of the frame, which are padded with the border)."""
        out = np.empty((len(frames), size, size, 3), np.uint8)
        for i, f in enumerate(frames):
            s = f.shape[0] / self.frame_size
            scale = size / (self.side * s)
            M = np.array([[scale, 0, -self.x0 * s * scale], [0, scale, -self.y0 * s * scale]])
            interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
            out[i] = cv2.warpAffine(f, M, (size, size), flags=interp, borderMode=cv2.BORDER_REPLICATE)
        return out


def crop_from_keypoints(kp2: np.ndarray, frame_size: int, margin: float) -> Crop:
    """The square box around every keypoint [N, K, 2] with `margin` (a fraction of its side) on each side."""
    lo, hi = kp2.reshape(-1, 2).min(0), kp2.reshape(-1, 2).max(0)
    side = float((hi - lo).max() * (1 + 2 * margin))
    centre = (lo + hi) / 2
    return Crop(float(centre[0] - side / 2), float(centre[1] - side / 2), side, frame_size)


def to_tensor(crops: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(crops)).permute(0, 3, 1, 2).float() / 127.5 - 1.0


@dataclass
class TrainingSet:
    images: np.ndarray  # uint8 [N, S, S, 3] crops
    uv: np.ndarray  # [N, K, 2] in [0, 1] of the crop
    world: np.ndarray  # [N, K, 3]
    depth: np.ndarray  # [N, K] camera z, metres


def load_training_set(root: Path, crop: Crop | None, cfg: KeypointNetConfig, calib,
                      progress: bool = False) -> tuple[TrainingSet, Crop]:
    """Every sequence of a human-demos dataset (random motion and demos) with its keypoints."""

    manifest = read_manifest(root)
    names = [d["name"] for d in manifest["demos"]] + [r["name"] for r in manifest["random"]]
    size = int(manifest["image_size"][0])
    frames, kp2, kp3 = [], [], []
    for name in tqdm(names, desc=f"read {root}", unit="seq", leave=False, disable=not progress):
        truth = load_truth(root, name)
        frames += [read_image(f) for f in image_files(sequence_dir(root, name) / fmt.RGB_DIR)]
        kp2.append(truth["keypoints_2d"])
        kp3.append(truth["keypoints_3d"])
    kp2, kp3 = np.concatenate(kp2), np.concatenate(kp3)
    if len(frames) != len(kp2):
        raise fmt.DatasetFormatError(f"{root}: {len(frames)} frames but {len(kp2)} keypoint rows")
    crop = crop or crop_from_keypoints(kp2, size, cfg.crop_margin)
    images = crop.cut(np.stack(frames), cfg.input_size)
    uv = (kp2 * (crop.frame_size / size) - [crop.x0, crop.y0]) / crop.side
    return TrainingSet(images, uv, kp3, calib.depth(kp3)), crop


def negative_frames(render_cfg, n: int, seed: int) -> np.ndarray:
    """Frames with no person: the empty scene and the robot at random poses in it (uint8 [n, S, S, 3])."""

    rng = np.random.default_rng(seed)
    with RobotStage(render_cfg) as stage:
        lo, hi = stage.task_limits
        frames = [stage.render_empty()] + list(stage.render(rng.uniform(lo, hi, (max(n - 1, 0), len(lo)))))
    return np.stack(frames[:n])


class WorldPoints(nn.Module):
    """uv in the crop [B, K, 2] and camera depth [B, K] -> world points [B, K, 3] (the calibrated camera)."""

    def __init__(self, calib, crop: Crop):
        super().__init__()
        s = calib.width / crop.frame_size
        self.register_buffer("K_inv", torch.tensor(np.linalg.inv(calib.K), dtype=torch.float32))
        R, t = calib.camera_T_world[:3, :3], calib.camera_T_world[:3, 3]
        self.register_buffer("R", torch.tensor(R, dtype=torch.float32))
        self.register_buffer("t", torch.tensor(t, dtype=torch.float32))
        self.register_buffer("box", torch.tensor([crop.x0 * s, crop.y0 * s, crop.side * s], dtype=torch.float32))

    def pixels(self, uv: torch.Tensor) -> torch.Tensor:
        return uv * self.box[2] + self.box[:2]

    def forward(self, uv: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        px = self.pixels(uv)
        rays = torch.cat([px, torch.ones_like(px[..., :1])], -1) @ self.K_inv.T
        cam = rays * depth.unsqueeze(-1)
        return (cam - self.t) @ self.R


def _photometric(x: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    """Per-image gain and per-channel offset, and pixel noise: appearance is randomised by the renderer already;
    this keeps the net from keying on its exact lighting."""
    b = len(x)
    gain = torch.empty(b, 1, 1, 1).uniform_(0.75, 1.25, generator=gen)
    offset = torch.empty(b, 3, 1, 1).uniform_(-0.12, 0.12, generator=gen)
    noise = torch.randn(x.shape, generator=gen) * 0.03
    return (x * gain + offset + noise).clamp(-1, 1)


def train(data_dir: Path, out: Path, cfg: KeypointNetConfig, progress: bool = True) -> dict:
    """Train on every frame of the human-demos dataset `data_dir` (random motion with randomised appearance);
    save the estimator to `out`. Returns its info (losses, timings)."""

    t0 = time.perf_counter()
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    calib = from_manifest(data_dir)
    render_cfg, _ = dataset_scene(data_dir)
    data, crop = load_training_set(Path(data_dir), None, cfg, calib, progress)
    neg = crop.cut(negative_frames(render_cfg, cfg.negatives, cfg.seed), cfg.input_size) if cfg.negatives else None
    x_all, neg_all = torch.from_numpy(data.images), None if neg is None else torch.from_numpy(neg)
    uv_all = torch.tensor(data.uv, dtype=torch.float32)
    world_all = torch.tensor(data.world, dtype=torch.float32)
    d_mean, d_std = float(data.depth.mean()), float(data.depth.std() + 1e-6)
    depth_all = torch.tensor((data.depth - d_mean) / d_std, dtype=torch.float32)
    net = KeypointNet(len(KEYPOINTS), cfg.width)
    layout = torch.channels_last if cfg.channels_last else torch.contiguous_format
    net = net.to(memory_format=layout)
    geo = WorldPoints(calib, crop)
    weights = torch.ones(len(KEYPOINTS))
    weights[HAND] = cfg.hand_weight
    weights = weights / weights.mean()
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, cfg.lr, total_steps=cfg.steps, pct_start=0.1)
    prec = precision.resolve(cfg.bf16, "cpu", "the pose estimator's --bf16")
    threads = compute.configure(cfg.threads)
    if progress:
        print(f"pose estimator: {cfg.steps} steps in {prec.describe()}, {threads} threads", file=sys.stderr)
    n_neg = 0 if neg_all is None else max(1, cfg.batch // 8)
    curve = []
    net.train()
    bar = tqdm(range(cfg.steps), desc="pose estimator", unit="step", disable=not progress)
    for step in bar:
        idx = torch.from_numpy(rng.integers(0, len(x_all), cfg.batch))
        xb = x_all[idx]
        if n_neg:
            xb = torch.cat([xb, neg_all[torch.from_numpy(rng.integers(0, len(neg_all), n_neg))]])
        x = _photometric(to_tensor(xb.numpy()), gen).contiguous(memory_format=layout)
        with precision.autocast(prec):
            uv, depth, presence = net(x)
        uv_p, d_p = uv[:cfg.batch], depth[:cfg.batch]
        l2d = ((uv_p - uv_all[idx]).abs().sum(-1) * weights).mean()
        world = geo(uv_p, d_p * d_std + d_mean)
        l3d = ((world - world_all[idx]).norm(dim=-1) * weights).mean()
        ld = ((d_p - depth_all[idx]).abs() * weights).mean()
        target = torch.cat([torch.ones(cfg.batch), torch.zeros(n_neg)])
        lp = nn.functional.binary_cross_entropy_with_logits(presence, target)
        loss = 10 * l2d + cfg.world_weight * l3d + ld + 0.1 * lp
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        if step % 50 == 0 or step == cfg.steps - 1:
            curve.append({"step": step, "loss": loss.item(), "uv_l1": l2d.item(), "world_m": l3d.item(),
                          "presence_bce": lp.item()})
            bar.set_postfix(px=f"{l2d.item() * crop.side:.2f}", cm=f"{100 * l3d.item():.1f}")
    info = {"data": str(data_dir), "frames": int(len(x_all)), "negatives": int(0 if neg is None else len(neg)),
            "train_s": time.perf_counter() - t0, "bf16": prec.bf16, "runtime": {**prec.to_dict(), "threads": threads},
            "curve": curve}
    save(out, net.eval(), cfg, crop, calib, (d_mean, d_std), info)
    return info


def save(path: Path, net: KeypointNet, cfg: KeypointNetConfig, crop: Crop, calib, depth_norm: tuple[float, float],
         info: dict) -> Path:
    return ckpt_io.save(Path(path), {
        "mode": MODE, "step": cfg.steps, "config": asdict(cfg), "networks": {"keypoints": net.state_dict()},
        "keypoints": list(KEYPOINTS), "crop": crop.to_dict(), "camera": calib.to_dict(),
        "depth_norm": list(depth_norm), "info": info}, ckpt_io.POSE_ESTIMATOR)


@dataclass
class EstimatorRecord:
    """What a pose-estimator checkpoint records beside the network: the crop it reads, its input size, the depth
    normalisation, the camera it was trained for, and its training info."""

    crop: Crop
    input_size: int
    depth_norm: tuple[float, float]
    camera: dict
    info: dict


def load(path: Path) -> tuple[KeypointNet, EstimatorRecord]:
    """The pose estimator's reader: its network (eval mode) and its record."""
    ckpt = ckpt_io.load(path, ckpt_io.POSE_ESTIMATOR)
    if list(ckpt.get("keypoints", [])) != list(KEYPOINTS):
        raise ckpt_io.CheckpointError(f"{path}: the estimator gives keypoints {ckpt.get('keypoints')}, this "
                                      f"version reads {list(KEYPOINTS)}")
    net = KeypointNet(len(KEYPOINTS), int(ckpt["config"]["width"]))
    try:
        net.load_state_dict(ckpt["networks"]["keypoints"])
    except (KeyError, RuntimeError) as exc:
        raise ckpt_io.CheckpointError(f"{path}: the keypoint network does not match its config: "
                                      f"{ckpt_io.reason(exc)}") from exc
    record = EstimatorRecord(Crop(**ckpt["crop"]), int(ckpt["config"]["input_size"]),
                             tuple(float(v) for v in ckpt["depth_norm"]), dict(ckpt["camera"]), ckpt.get("info", {}))
    return net.eval(), record
