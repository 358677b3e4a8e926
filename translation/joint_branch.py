"""The joint branch J = J_D . J_E of the joint-grounded translation (paper 2, Sec. IV).

- J_E (`JointEncoder`): human image -> the robot's normalised joint vector in [0, 1]^dof (sigmoid output).
- J_D (`JointDecoder`): normalised joint vector -> robot image in [-1, 1]; pre-trained supervised from the
  robot renders (Eq. 5), then frozen (by default) while J_E learns.

Both are a convolutional part (the CycleGAN generator's blocks, `conv_blocks`) and a fully connected part (the
CycleAutoencoder's `StackedMLP`, `mlp.py`): the encoder code the two papers' models share. The convolutional
part halves the resolution down to a 4x4 map (J_E) or doubles it up from one (J_D); the flattened 4x4 map keeps
where things are in the image, which global pooling would throw away and joint angles depend on.
"""

from __future__ import annotations

import math

import torch
from h2r.translation import conv_blocks as cb
from h2r.translation.mlp import StackedMLP
from torch import nn

BOTTLENECK = 4  # side of the smallest feature map


def levels(image_size: int) -> int:
    """Number of factor-2 steps between `image_size` and the 4x4 bottleneck (the size must be 4 * 2^k)."""
    k = round(math.log2(image_size / BOTTLENECK))
    if k < 1 or BOTTLENECK * 2**k != image_size:
        raise ValueError(f"the joint branch needs an image side of 4 * 2^k (8, 16, ..., 128, 256), found {image_size}")
    return k


def _width(ngf: int, level: int, max_channels: int) -> int:
    return min(ngf * 2**level, max_channels)


class JointEncoder(nn.Module):
    """J_E: [N, 3, S, S] in [-1, 1] -> [N, dof] in [0, 1]."""

    def __init__(self, dof: int, image_size: int, ngf: int = 32, max_channels: int = 256,
                 hidden: tuple[int, ...] = (256, 64), norm: str = "instance"):
        super().__init__()
        k = levels(image_size)
        layers = cb.stem(3, ngf, norm)
        for i in range(k):
            layers += cb.down(_width(ngf, i, max_channels), _width(ngf, i + 1, max_channels), norm)
        self.features = nn.Sequential(*layers)
        flat = _width(ngf, k, max_channels) * BOTTLENECK**2
        self.head = StackedMLP([flat, *hidden, dof])
        self.dof = dof
        cb.init_weights(self.features)

    def forward(self, x: torch.Tensor, fp32_head: bool = False) -> torch.Tensor:
        """`fp32_head` runs the fully connected head outside autocast: bf16 logits would quantise the joints to
        about 0.1% of each joint's range (conversion uses it; training keeps the head in autocast)."""
        h = self.features(x).flatten(1)
        # Paper: "the output of the encoder is a sigmoid function", matching the [0, 1] joint normalisation.
        if fp32_head:
            with torch.autocast(x.device.type, enabled=False):
                return torch.sigmoid(self.head(h.float()))
        return torch.sigmoid(self.head(h))


class JointDecoder(nn.Module):
    """J_D: [N, dof] in [0, 1] -> [N, 3, S, S] in [-1, 1]."""

    def __init__(self, dof: int, image_size: int, ngf: int = 32, max_channels: int = 256,
                 hidden: tuple[int, ...] = (64, 256), norm: str = "none"):
        super().__init__()
        k = levels(image_size)
        self.top = _width(ngf, k, max_channels)
        self.head = StackedMLP([dof, *hidden, self.top * BOTTLENECK**2])
        layers: list[nn.Module] = [nn.ReLU(True)]
        for i in range(k, 0, -1):
            layers += cb.up(_width(ngf, i, max_channels), _width(ngf, i - 1, max_channels), norm)
        layers += cb.to_image(ngf, 3)
        self.features = nn.Sequential(*layers)
        self.dof = dof
        cb.init_weights(self.features)

    def forward(self, joints: torch.Tensor) -> torch.Tensor:
        z = self.head(joints).view(-1, self.top, BOTTLENECK, BOTTLENECK)
        return self.features(z)
