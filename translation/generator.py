"""The CycleGAN generators G: X -> Y (human -> robot) and F: Y -> X (robot -> human).

The reference ResNet generator (Johnson et al.; junyanz `ResnetGenerator`): c7s1-ngf, two stride-2 downsamplings
(d2ngf, d4ngf), `n_blocks` residual blocks at 4*ngf, two transposed-convolution upsamplings and c7s1-3 with tanh.
The defaults (ngf 64, 9 blocks, instance norm, no dropout) are the reference's `resnet_9blocks`: 11.378 M
parameters.
"""

from __future__ import annotations

import torch
from torch import nn

from translation import conv_blocks as cb


class ResnetGenerator(nn.Module):
    def __init__(self, in_channels: int = 3, out_channels: int = 3, ngf: int = 64, n_blocks: int = 9,
                 n_downsampling: int = 2, norm: str = "instance", dropout: float = 0.0):
        super().__init__()
        layers = cb.stem(in_channels, ngf, norm)
        for i in range(n_downsampling):
            layers += cb.down(ngf * 2**i, ngf * 2 ** (i + 1), norm)
        width = ngf * 2**n_downsampling
        layers += [cb.ResnetBlock(width, norm, dropout) for _ in range(n_blocks)]
        for i in range(n_downsampling, 0, -1):
            layers += cb.up(ngf * 2**i, ngf * 2 ** (i - 1), norm)
        layers += cb.to_image(ngf, out_channels)
        self.model = nn.Sequential(*layers)
        self.divisor = 2**n_downsampling  # input sides must be multiples of this to come back at the same size
        cb.init_weights(self)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[N, 3, H, W] in [-1, 1] -> [N, 3, H, W] in [-1, 1]."""
        return self.model(x)
