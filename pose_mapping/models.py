"""Paired pose mapping (Stanley, Tao, Zhang): CycleAutoencoder and its Direct and ReDa baselines.

Agents: A = human (arm keypoints as unit vectors from the torso), B = robot (joint angles as quaternions).
E_X encodes agent X to a latent Z of the same size for both agents; D_X decodes a latent to agent X.
Every model computes its losses as a dict of L1 terms (the paper's ||.||_1, as a mean over elements, summed
over the terms) and maps A -> B (and B -> A where it can). All tensors may carry a leading repeats axis R:
[R, N, F], one independent model per repeat (see translation/mlp.py).
"""

from __future__ import annotations

import torch
from h2r.translation.mlp import StackedMLP, tapered_sizes, with_halfway_layers
from torch import nn


def l1(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Mean absolute error over the sample and feature axes, per repeat: [R, N, F] x2 -> [R] ([] without R)."""
    return (x - y).abs().mean(dim=(-2, -1))


class _TwoAutoencoders(nn.Module):
    def __init__(self, dim_a: int, dim_b: int, latent: int = 10, layers: int = 4, repeats: int = 1):
        super().__init__()
        sa, sb = tapered_sizes(dim_a, latent, layers), tapered_sizes(dim_b, latent, layers)
        self.E_A, self.D_A = StackedMLP(sa, repeats), StackedMLP(sa[::-1], repeats)
        self.E_B, self.D_B = StackedMLP(sb, repeats), StackedMLP(sb[::-1], repeats)

    def a_to_b(self, a: torch.Tensor) -> torch.Tensor:
        return self.D_B(self.E_A(a))

    def b_to_a(self, b: torch.Tensor) -> torch.Tensor:
        return self.D_A(self.E_B(b))


class CycleAutoencoder(_TwoAutoencoders):
    """Six L1 losses: reconstruction (Eq. 1-2), mixed (Eq. 3-4) and cycle (Eq. 5-6)."""

    def losses(self, a: torch.Tensor, b: torch.Tensor) -> dict[str, torch.Tensor]:
        za, zb = self.E_A(a), self.E_B(b)
        b_from_a, a_from_b = self.D_B(za), self.D_A(zb)
        return {
            "L_AA": l1(a, self.D_A(za)),  # Eq. 1
            "L_BB": l1(b, self.D_B(zb)),  # Eq. 2
            "L_AB": l1(b, b_from_a),  # Eq. 3
            "L_BA": l1(a, a_from_b),  # Eq. 4
            "L_ABA": l1(a, self.D_A(self.E_B(b_from_a))),  # Eq. 5
            "L_BAB": l1(b, self.D_B(self.E_A(a_from_b))),  # Eq. 6
        }


class ReDa(_TwoAutoencoders):
    """Two autoencoders, reconstruction losses (Eq. 8-9) and latent matching (Eq. 10)."""

    def losses(self, a: torch.Tensor, b: torch.Tensor) -> dict[str, torch.Tensor]:
        za, zb = self.E_A(a), self.E_B(b)
        return {"L_A": l1(a, self.D_A(za)), "L_B": l1(b, self.D_B(zb)), "L_Z": l1(za, zb)}


class Direct(nn.Module):
    """One feed-forward autoencoder A -> B (Eq. 7), with a layer added half-way between each pair of widths so
    that its node count matches the two-autoencoder methods (the paper's construction). Maps A -> B only."""

    def __init__(self, dim_a: int, dim_b: int, latent: int = 10, layers: int = 4, repeats: int = 1):
        super().__init__()
        self.E_A = StackedMLP(with_halfway_layers(tapered_sizes(dim_a, latent, layers)), repeats)
        self.D_B = StackedMLP(with_halfway_layers(tapered_sizes(dim_b, latent, layers))[::-1], repeats)

    def a_to_b(self, a: torch.Tensor) -> torch.Tensor:
        return self.D_B(self.E_A(a))

    def losses(self, a: torch.Tensor, b: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"L_Direct": l1(b, self.a_to_b(a))}


MOTION_MODELS = {"cycleae": CycleAutoencoder, "direct": Direct, "reda": ReDa}
