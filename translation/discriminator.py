"""The PatchGAN discriminators D_Y (robot images) and D_X (human images).

The reference `NLayerDiscriminator`: with 3 layers and ndf 64 each output unit sees a 70x70 patch; the output
is a map of real/fake scores (logits), one per patch. 2.765 M parameters at the defaults.
"""

from __future__ import annotations

import torch
from h2r.translation import conv_blocks as cb
from torch import nn


def receptive_field(n_layers: int) -> int:
    """Side of the input patch one output unit sees: 4x4 kernels, `n_layers` of stride 2, then two of stride 1."""
    size = 1
    for stride in [1, 1] + [2] * n_layers:  # walked from the output back to the input
        size = (size - 1) * stride + 4
    return size


class PatchDiscriminator(nn.Module):
    def __init__(self, in_channels: int = 3, ndf: int = 64, n_layers: int = 3, norm: str = "instance"):
        super().__init__()
        bias = cb.conv_bias(norm)
        layers: list[nn.Module] = [nn.Conv2d(in_channels, ndf, 4, stride=2, padding=1), nn.LeakyReLU(0.2, True)]
        mult = 1
        for n in range(1, n_layers):
            prev, mult = mult, min(2**n, 8)
            layers += [nn.Conv2d(ndf * prev, ndf * mult, 4, stride=2, padding=1, bias=bias),
                       cb.norm_layer(norm, ndf * mult), nn.LeakyReLU(0.2, True)]
        prev, mult = mult, min(2**n_layers, 8)
        layers += [nn.Conv2d(ndf * prev, ndf * mult, 4, stride=1, padding=1, bias=bias),
                   cb.norm_layer(norm, ndf * mult), nn.LeakyReLU(0.2, True),
                   nn.Conv2d(ndf * mult, 1, 4, stride=1, padding=1)]
        self.model = nn.Sequential(*layers)
        cb.init_weights(self)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[N, 3, H, W] -> [N, 1, h, w] patch logits."""
        return self.model(x)
