"""The image buffer of Shrivastava et al., as in the reference CycleGAN (`ImagePool`, size 50).

The discriminators are updated with a mix of the newest generated images and ones generated earlier, which
damps oscillation. Once the pool is full, each new image has an even chance of being returned as it is, or of
taking the place of a random stored image, which is returned instead.

Unlike the reference (Python's global `random`), the pool draws from its own seeded `torch.Generator` and its
whole state (images and generator) goes into checkpoints, so that a resumed run draws the same images.
"""

from __future__ import annotations

import torch


class ImagePool:
    def __init__(self, size: int = 50, seed: int = 0):
        self.size = size
        self.images: list[torch.Tensor] = []
        self.generator = torch.Generator().manual_seed(seed)

    def query(self, images: torch.Tensor) -> torch.Tensor:
        """A batch of the same shape as `images` (detached), drawn as described above."""
        images = images.detach()
        if self.size == 0:
            return images
        out = []
        for image in images:
            image = image.unsqueeze(0)
            if len(self.images) < self.size:
                self.images.append(image.clone())
                out.append(image)
            elif torch.rand((), generator=self.generator) > 0.5:
                i = int(torch.randint(len(self.images), (), generator=self.generator))
                out.append(self.images[i].clone())
                self.images[i] = image.clone()
            else:
                out.append(image)
        return torch.cat(out, 0)

    def state_dict(self) -> dict:
        stored = torch.cat(self.images).cpu() if self.images else torch.empty(0)
        return {"size": self.size, "images": stored, "generator": self.generator.get_state()}

    def load_state_dict(self, state: dict, device: torch.device | str = "cpu") -> None:
        self.size = int(state["size"])
        stored = state["images"]
        self.images = [im.unsqueeze(0).to(device) for im in stored] if stored.numel() else []
        self.generator.set_state(state["generator"])
