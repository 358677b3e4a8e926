"""The reference CycleGAN's learning-rate policy ('linear'): constant, then linear decay to zero."""

from __future__ import annotations

import torch


class LinearDecay:
    """lr factor at step s: 1 for the first `steps - decay_steps` steps, then falling linearly to 0 at `steps`.

    A callable object rather than a lambda so that `LambdaLR.state_dict()` saves it (as its attributes) and a
    checkpoint restores it without pickling code.
    """

    def __init__(self, steps: int, decay_steps: int):
        self.steps, self.decay_steps = steps, decay_steps

    def __call__(self, step: int) -> float:
        if self.decay_steps <= 0:
            return 1.0
        start = self.steps - self.decay_steps
        return 1.0 - max(0, step - start) / (self.decay_steps + 1)


def linear_decay(optimizer: torch.optim.Optimizer, steps: int, decay_steps: int) -> torch.optim.lr_scheduler.LambdaLR:
    return torch.optim.lr_scheduler.LambdaLR(optimizer, LinearDecay(steps, decay_steps))
