"""A probe: the silhouette reader R of `bench/probes/reader_size.py 64 2` (64 px, workspace crop, `data/demo/robot`,
1,500 steps of batch 32) with another shape augmentation in place of `datasets.transforms.silhouette_augment`'s
0-2 px thickening. MODE `plain`: that one, as it is; `thinner`: 1 px thinner to 2 px thicker (a person's arm is
thinner than the robot's links); `per_sample`: the thickening drawn for each silhouette instead of each batch.
Scored on the reference renders, the test demos and the seed-1 demos (TCP cm, median and p90):

    .venv/bin/python bench/probes/reader_augment.py MODE [SEED]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(mode: str, seed: int = 0) -> None:
    import numpy as np
    import torch

    import evaluation.judge as judge
    from bench.joint_ceiling import reader_line, scored_sets
    from conversion.robot import RobotStage, dataset_scene
    from datasets.transforms import silhouette_augment
    from render.camera import workspace_crop

    def thinner(x: torch.Tensor, max_px: int, rng: np.random.Generator) -> torch.Tensor:
        r = int(rng.integers(-1, max_px + 1))
        k = 2 * abs(r) + 1
        if r:
            x = torch.nn.functional.max_pool2d(x if r > 0 else -x, k, 1, k // 2) * (1 if r > 0 else -1)
        return silhouette_augment(x, 0, rng)  # the cut-outs

    def per_sample(x: torch.Tensor, max_px: int, rng: np.random.Generator) -> torch.Tensor:
        return torch.cat([silhouette_augment(x[i:i + 1], max_px, rng) for i in range(len(x))])

    augments = {"plain": silhouette_augment, "thinner": thinner, "per_sample": per_sample}
    judge.silhouette_augment = augments[mode]  # what train_judge calls; this process only
    torch.set_num_threads(2)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    with RobotStage(scene) as stage:
        empty, base, offset = stage.render_empty(), stage.base_pose(), stage.tcp_offset
    t0 = time.perf_counter()
    reader = judge.train_judge(ROOT / "data/demo/robot", size=64, steps=1500, progress=False,
                               box=workspace_crop(scene), background=empty, shape_augment=2, seed=seed)
    print(f"{mode}, seed {seed}: {reader_line(reader, scored_sets(), base, offset)}; "
          f"{(time.perf_counter() - t0) / 60:.1f} min", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 0)
