"""A probe: the silhouette reader R (workspace crop, shape augmentation of up to PX pixels) trained on `make demo`'s
robot data (`data/demo/robot`) at SIZE px for 1,500 steps of batch 32, scored on the test demos' reference renders,
the test demos and the seed-1 demos (TCP cm, median and p90):

    .venv/bin/python bench/probes/reader_size.py SIZE PX      # e.g. 64 2, 128 4
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(size: int, px: int) -> None:
    import torch

    from bench.joint_ceiling import reader_line, scored_sets
    from conversion.robot import RobotStage, dataset_scene
    from evaluation.judge import train_judge
    from render.camera import workspace_crop

    torch.set_num_threads(2)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    with RobotStage(scene) as stage:
        empty, base, offset = stage.render_empty(), stage.base_pose(), stage.tcp_offset
    t0 = time.perf_counter()
    reader = train_judge(ROOT / "data/demo/robot", size=size, steps=1500, progress=False, box=workspace_crop(scene),
                         background=empty, shape_augment=px)
    line = reader_line(reader, scored_sets(), base, offset)
    print(f"{size} px, up to {px} px thicker: {line}; {(time.perf_counter() - t0) / 60:.1f} min")


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
