"""The CycleGAN generators G: X -> Y (human -> robot) and F: Y -> X (robot -> human).

The reference ResNet generator (Johnson et al.; junyanz `ResnetGenerator`): c7s1-ngf, two stride-2 downsamplings
(d2ngf, d4ngf), `n_blocks` residual blocks at 4*ngf, two transposed-convolution upsamplings and c7s1-3 with tanh.
The defaults (ngf 64, 9 blocks, instance norm, no dropout) are the reference's `resnet_9blocks`: 11.378 M
parameters. `GroundedGenerator` is joint mode's G with its levers (reading J(x), drawing over the empty scene).
"""

from __future__ import annotations

import torch
from h2r.translation import conv_blocks as cb
from h2r.translation.arm_sketch import ArmSketch
from torch import nn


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
        """[N, in_channels, H, W] in [-1, 1] -> [N, out_channels, H, W] in [-1, 1]."""
        return self.model(x)


class GroundedGenerator(nn.Module):
    """G with joint mode's own levers around the reference generator (`model.generator_condition`,
    `model.generator_composite`):

    - conditioned: G reads [x, c], c a robot image of where the arm should be (J(x) = J_D(J_E(x)) for a human
      frame), 6 channels in; with `sketch`, c is drawn from the joints it is given by their kinematics
      (translation/arm_sketch.py);
    - composite: G draws colour and coverage a in [0, 1], laid over the robot domain's empty scene, a buffer kept
      with the weights (`background`, [1, 3, S, S] in [-1, 1]): out = a * rgb + (1 - a) * background.
    """

    def __init__(self, size: int, ngf: int = 64, n_blocks: int = 9, norm: str = "instance", dropout: float = 0.0,
                 conditioned: bool = False, composite: bool = False, sketch: bool = False):
        super().__init__()
        conditioned = conditioned or sketch
        self.conditioned, self.composite = conditioned, composite
        # With `sketch`, the condition G is given is the normalised joints [N, dof], and G reads their arm sketch.
        self.sketch = ArmSketch() if sketch else None
        self.net = ResnetGenerator(6 if conditioned else 3, 4 if composite else 3, ngf, n_blocks, norm=norm,
                                   dropout=dropout)
        self.divisor = self.net.divisor
        if composite:
            # Set from the robot dataset's empty scene before training (`set_background`); loaded with the weights.
            self.register_buffer("background", torch.zeros(1, 3, size, size))

    def set_background(self, image: torch.Tensor) -> None:
        """The robot domain's empty scene, [3, S, S] in [-1, 1], preprocessed as the robot frames are."""
        if tuple(image.shape) != tuple(self.background.shape[1:]):
            raise ValueError(f"G's empty scene must be {list(self.background.shape[1:])}, found {list(image.shape)}")
        self.background.copy_(image[None])

    def forward(self, x: torch.Tensor, condition: torch.Tensor | None = None) -> torch.Tensor:
        """x [N, 3, S, S] (and `condition` [N, 3, S, S] when conditioned) in [-1, 1] -> [N, 3, S, S] in [-1, 1]."""
        if self.conditioned:
            if condition is None:
                raise ValueError("this G reads a condition beside x (model.generator_condition): pass condition")
            if self.sketch is not None:
                condition = self.sketch(condition)
            x = torch.cat([x, condition.to(x.dtype, memory_format=torch.preserve_format)], 1)
        out = self.net(x)
        if not self.composite:
            return out
        a = (out[:, 3:] + 1) * 0.5
        return a * out[:, :3] + (1 - a) * self.background.to(out.dtype)
