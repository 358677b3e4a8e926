"""The losses of CycleGAN and of the joint branch, as pure functions (paper 2, Eq. 1-8).

Symbols: x a human image, y a robot image, G: X -> Y, F: Y -> X, D_X / D_Y the discriminators, J_E the joint
encoder, J_D the joint decoder, J = J_D . J_E. Images are [N, 3, H, W] in [-1, 1]; joint vectors are [N, dof],
normalised to [0, 1] by each joint's limits. Every function returns a scalar tensor; the models apply the
weights.
"""

from __future__ import annotations

import torch
from torch.nn import functional as nnf

GAN_MODES = ("lsgan", "vanilla")


def gan_loss(logits: torch.Tensor, real: bool, mode: str = "lsgan") -> torch.Tensor:
    """Eq. 1-2, one side: how far the discriminator's patch scores are from "real" (1) or "fake" (0).

    `vanilla` is the paper's log-likelihood form (binary cross-entropy on logits); `lsgan` replaces it with a
    least-squares target, the reference CycleGAN's default (Mao et al.), which trains more stably.
    """
    target = torch.ones_like(logits) if real else torch.zeros_like(logits)
    if mode == "lsgan":
        return nnf.mse_loss(logits, target)
    if mode == "vanilla":
        return nnf.binary_cross_entropy_with_logits(logits, target)
    raise ValueError(f"gan mode must be one of {GAN_MODES}, found '{mode}'")


def reconstruction_loss(reconstructed: torch.Tensor, original: torch.Tensor) -> torch.Tensor:
    """Eq. 3, one direction: mean |x - F(G(x))| (also the identity loss, mean |y - G(y)|)."""
    return nnf.l1_loss(reconstructed, original)


def image_l2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Mean squared pixel difference: Eq. 5 (y vs J_D(j), decoder pre-training) and Eq. 6 (L_diff, G(x) vs J(x)).

    The paper writes ||.||_2 over the image; the mean square is that norm squared and divided by the pixel count,
    so that its scale does not depend on the image size.
    """
    return nnf.mse_loss(a, b)


ARM_THRESHOLD = 24 / 255  # 12 of 255 in [-1, 1] units: evaluation's silhouette threshold (datasets.transforms)


def arm_weighted_l2(a: torch.Tensor, b: torch.Tensor, background: torch.Tensor, weight: float) -> torch.Tensor:
    """L_diff weighted where the arm is: the mean of w * (a - b)^2, w = `arm_weights`. `weight` 0 is `image_l2`."""
    return (arm_weights(a, b, background, weight) * (a.float() - b.float()).pow(2)).mean()


def arm_weighted_l1(a: torch.Tensor, b: torch.Tensor, background: torch.Tensor, weight: float) -> torch.Tensor:
    """The mean of w * |a - b|, w = `arm_weights`: `reconstruction_loss` weighted where the arm is (`weight` 0 is
    it)."""
    return (arm_weights(a, b, background, weight) * (a.float() - b.float()).abs()).mean()


@torch.no_grad()
def arm_weights(a: torch.Tensor, b: torch.Tensor, background: torch.Tensor, weight: float) -> torch.Tensor:
    """[N, 1, H, W]: 1 + `weight` where a or b differs from the empty scene `background` [1, 3, H, W] by more than
    ARM_THRESHOLD (mean over channels), else 1. No gradient."""
    bg = background.to(a.dtype)
    arm = ((a - bg).abs().mean(1, keepdim=True) > ARM_THRESHOLD) | ((b - bg).abs().mean(1, keepdim=True)
                                                                    > ARM_THRESHOLD)
    return 1 + weight * arm.float()


def joint_distance(a: torch.Tensor, b: torch.Tensor, squared: bool) -> torch.Tensor:
    """Per-row distance between joint vectors [N, dof] -> [N]: mean squared difference per joint, or the L2 norm."""
    if squared:
        return (a - b).pow(2).mean(-1)
    # The small epsilon keeps the gradient finite where the two vectors coincide.
    return ((a - b).pow(2).sum(-1) + 1e-12).sqrt()


@torch.no_grad()
def nearest_in_bank(z: torch.Tensor, bank: torch.Tensor, chunk: int = 262144,
                    bank_sq: torch.Tensor | None = None) -> torch.Tensor:
    """Index [N] of the bank vector nearest to each row of z [N, dof] (bank [M, dof]).

    Exact Euclidean search as ||z||^2 - 2 z.j + ||j||^2, one matrix product per chunk of `chunk` bank rows, so
    that memory stays at N x chunk distances; no gradient is kept. `bank_sq` ([M], the bank's squared norms)
    may be passed precomputed, as the training model does.
    """
    z = z.detach().float()
    best_d = torch.full((z.shape[0],), float("inf"), device=z.device)
    best_i = torch.zeros(z.shape[0], dtype=torch.long, device=z.device)
    zz = z.pow(2).sum(1, keepdim=True)
    for start in range(0, bank.shape[0], chunk):
        part = bank[start:start + chunk]
        part_sq = bank_sq[start:start + chunk] if bank_sq is not None else part.pow(2).sum(1)
        d = zz - 2 * z @ part.T + part_sq
        d_min, i_min = d.min(1)
        better = d_min < best_d
        best_d = torch.where(better, d_min, best_d)
        best_i = torch.where(better, i_min + start, best_i)
    return best_i


def l_real(z: torch.Tensor, bank: torch.Tensor, squared: bool = True, tolerance: float = 0.0,
           bank_sq: torch.Tensor | None = None) -> torch.Tensor:
    """Eq. 7, L_real = min_j ||J_E(x) - j||: distance from each encoding to the nearest recorded joint vector.

    The minimum is taken without gradient (`nearest_in_bank`); the gradient then flows through the distance to
    that nearest vector, which is the minimum's own (sub)gradient. `tolerance` (in the units of
    `joint_distance`) makes the loss zero within that distance of the bank: a hinge, max(0, d - tolerance).
    """
    nearest = bank[nearest_in_bank(z, bank, bank_sq=bank_sq)]
    d = joint_distance(z, nearest.to(z.dtype), squared)
    return torch.relu(d - tolerance).mean() if tolerance > 0 else d.mean()


def l_seq(z: torch.Tensor, z_next: torch.Tensor, squared: bool = True, tolerance: float = 0.0) -> torch.Tensor:
    """Eq. 8, L_seq = ||J_E(x_i) - J_E(x_{i+1})||: the encodings of consecutive demo frames should be close.

    `tolerance` makes it a hinge, max(0, d - tolerance): steps no larger than that cost nothing.
    """
    d = joint_distance(z, z_next, squared)
    return torch.relu(d - tolerance).mean() if tolerance > 0 else d.mean()


@torch.no_grad()
def bank_step(bank: torch.Tensor, groups: torch.Tensor, squared: bool = True, quantile: float = 0.9) -> float:
    """How far the robot moves in one frame: the `quantile` of the distance between consecutive bank vectors of
    the same episode (the bank's rows are its frames in order)."""
    same = groups[1:] == groups[:-1]
    d = joint_distance(bank[1:][same].float(), bank[:-1][same].float(), squared)
    return float(d.quantile(quantile)) if len(d) else 0.0


@torch.no_grad()
def bank_spacing(bank: torch.Tensor, squared: bool = True, groups: torch.Tensor | None = None, sample: int = 2048,
                 seed: int = 0) -> float:
    """The bank's resolution: median distance from a bank vector to the nearest vector of another group.

    A bank recorded from random motion is a set of trajectories (`groups`: the episode of each row); within
    one, consecutive vectors are a frame apart, so the nearest vector of the same episode says nothing about
    how densely the bank covers the joint space. Without groups, every row is its own group.
    """
    g = torch.Generator().manual_seed(seed)
    rows = torch.randperm(bank.shape[0], generator=g)[:sample]
    d = torch.cdist(bank[rows].float(), bank.float())
    if groups is None:
        d[torch.arange(len(rows)), rows] = float("inf")
    else:
        d[groups[rows][:, None] == groups[None, :]] = float("inf")
    nn_d = d.min(1).values
    if squared:
        nn_d = nn_d.pow(2) / bank.shape[1]
    return float(nn_d.median())
