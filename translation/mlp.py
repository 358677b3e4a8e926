"""The fully connected encoder/decoder building blocks, shared by the CycleAutoencoder family and J_E/J_D.

One implementation serves both: `StackedMLP` is an MLP whose every weight has a leading `repeats` axis, so
R independent copies (the protocol's 40 repeats, each with its own initialisation and data split) train as
one batched model, one `torch.baddbmm` per layer; with repeats=1 it is an ordinary MLP.
Activations follow the CycleAutoencoder paper: LeakyReLU(0.01) between layers, a linear output layer.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def tapered_sizes(in_dim: int, latent: int, layers: int = 4) -> list[int]:
    """Layer widths from `in_dim` down to `latent`: equal steps of ceil((in - latent) / layers), the last layer
    taking what is left. Reproduces the paper's 18-16-14-12-10 (human) and 40-32-24-16-10 (robot)."""
    if layers < 1 or latent < 1 or in_dim < 1:
        raise ValueError(f"expected positive sizes, found in_dim={in_dim}, latent={latent}, layers={layers}")
    step = math.ceil((in_dim - latent) / layers)
    return [max(latent, in_dim - i * step) if step > 0 else in_dim for i in range(layers)] + [latent]


def with_halfway_layers(sizes: list[int]) -> list[int]:
    """Insert a layer half-way between each pair (the Direct baseline's deeper encoder)."""
    out = [sizes[0]]
    for a, b in zip(sizes[:-1], sizes[1:], strict=True):
        out += [round((a + b) / 2), b]
    return out


class StackedLinear(nn.Module):
    """`repeats` independent linear layers applied to x [R, N, in] -> [R, N, out]."""

    def __init__(self, in_dim: int, out_dim: int, repeats: int = 1):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(repeats, in_dim, out_dim))
        self.bias = nn.Parameter(torch.empty(repeats, 1, out_dim))
        # nn.Linear's default initialisation, drawn independently for every repeat.
        bound = 1.0 / math.sqrt(in_dim)
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class StackedMLP(nn.Module):
    """Linear layers with `sizes` widths; LeakyReLU(`negative_slope`) between them, linear output.

    Input [R, N, sizes[0]] (or [N, sizes[0]] when repeats == 1) -> same leading shape, sizes[-1] features.
    """

    def __init__(self, sizes: list[int], repeats: int = 1, negative_slope: float = 0.01):
        super().__init__()
        if len(sizes) < 2:
            raise ValueError(f"an MLP needs at least an input and an output size, found {sizes}")
        self.sizes, self.repeats = list(sizes), repeats
        self.layers = nn.ModuleList(StackedLinear(a, b, repeats) for a, b in zip(sizes[:-1], sizes[1:], strict=True))
        self.negative_slope = negative_slope

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        squeeze = x.dim() == 2
        if squeeze:
            if self.repeats != 1:
                raise ValueError(f"input [N, F] needs repeats == 1, this MLP has {self.repeats}: pass [R, N, F]")
            x = x.unsqueeze(0)
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i < len(self.layers) - 1:
                x = nn.functional.leaky_relu(x, self.negative_slope)
        return x.squeeze(0) if squeeze else x
