"""Convolutional building blocks shared by the CycleGAN generator and the joint branch (J_E, J_D).

They follow the reference CycleGAN implementation (junyanz/pytorch-CycleGAN-and-pix2pix, `networks.py`):
reflection padding, instance norm without affine parameters (so convolutions before it keep their bias),
ReLU, and weights drawn from normal(0, 0.02).
"""

from __future__ import annotations

from torch import nn

NORMS = ("instance", "batch", "none")


def norm_layer(name: str, channels: int) -> nn.Module:
    """The normalisation layer `name` for `channels` feature maps (the reference's `get_norm_layer`)."""
    if name == "instance":
        return nn.InstanceNorm2d(channels, affine=False, track_running_stats=False)
    if name == "batch":
        return nn.BatchNorm2d(channels, affine=True, track_running_stats=True)
    if name == "none":
        return nn.Identity()
    raise ValueError(f"norm must be one of {NORMS}, found '{name}'")


def conv_bias(norm: str) -> bool:
    # Batch norm's affine shift makes a bias redundant; instance norm (affine=False) and no norm keep it.
    return norm != "batch"


def stem(in_ch: int, out_ch: int, norm: str) -> list[nn.Module]:
    """c7s1-k: the 7x7 reflection-padded convolution that opens the generator."""
    return [nn.ReflectionPad2d(3), nn.Conv2d(in_ch, out_ch, 7, bias=conv_bias(norm)), norm_layer(norm, out_ch),
            nn.ReLU(True)]


def down(in_ch: int, out_ch: int, norm: str) -> list[nn.Module]:
    """dk: a stride-2 3x3 convolution, halving the resolution."""
    return [nn.Conv2d(in_ch, out_ch, 3, stride=2, padding=1, bias=conv_bias(norm)), norm_layer(norm, out_ch),
            nn.ReLU(True)]


def up(in_ch: int, out_ch: int, norm: str) -> list[nn.Module]:
    """uk: a stride-2 3x3 transposed convolution, doubling the resolution."""
    return [nn.ConvTranspose2d(in_ch, out_ch, 3, stride=2, padding=1, output_padding=1, bias=conv_bias(norm)),
            norm_layer(norm, out_ch), nn.ReLU(True)]


def to_image(in_ch: int, out_ch: int) -> list[nn.Module]:
    """The closing 7x7 convolution to an image in [-1, 1]."""
    return [nn.ReflectionPad2d(3), nn.Conv2d(in_ch, out_ch, 7), nn.Tanh()]


class ResnetBlock(nn.Module):
    """Rk: two reflection-padded 3x3 convolutions with a skip connection (dropout between them if > 0)."""

    def __init__(self, channels: int, norm: str, dropout: float = 0.0):
        super().__init__()
        layers = [nn.ReflectionPad2d(1), nn.Conv2d(channels, channels, 3, bias=conv_bias(norm)),
                  norm_layer(norm, channels), nn.ReLU(True)]
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
        layers += [nn.ReflectionPad2d(1), nn.Conv2d(channels, channels, 3, bias=conv_bias(norm)),
                   norm_layer(norm, channels)]
        self.block = nn.Sequential(*layers)

    def forward(self, x):
        return x + self.block(x)


def init_weights(net: nn.Module, gain: float = 0.02) -> nn.Module:
    """The reference's 'normal' init: conv/linear weights ~ N(0, gain), biases 0, norm scales ~ N(1, gain)."""
    for m in net.modules():
        if isinstance(m, nn.Conv2d | nn.ConvTranspose2d | nn.Linear):
            nn.init.normal_(m.weight, 0.0, gain)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.normal_(m.weight, 1.0, gain)
            nn.init.zeros_(m.bias)
    return net
