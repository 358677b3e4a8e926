"""A probe: the silhouette reader R (workspace crop, shape augmentation of up to PX pixels) trained on `make demo`'s
robot data (`data/demo/robot`) at SIZE px for 1,500 steps of batch 32, scored on the test demos' reference renders,
the test demos and the seed-1 demos (TCP cm, median and p90):

    .venv/bin/python bench/probes/reader_size.py SIZE PX      # e.g. 64 2, 128 4
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(size: int, px: int) -> None:
    import torch

    from bench.joint_ceiling import SEED1, frames_and_truth
    from conversion.robot import RobotStage, dataset_scene
    from evaluation.judge import train_judge
    from evaluation.metrics import tcp_error_cm
    from render.camera import workspace_crop

    torch.set_num_threads(2)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    with RobotStage(scene) as stage:
        empty, base, offset = stage.render_empty(), stage.base_pose(), stage.tcp_offset
    test_x, test_ref, test_hand, _ = frames_and_truth(ROOT / "data/demo/human", "test")
    s1_x, _, s1_hand, _ = frames_and_truth(ROOT / SEED1, "all")
    t0 = time.perf_counter()
    reader = train_judge(ROOT / "data/demo/robot", size=size, steps=1500, progress=False, box=workspace_crop(scene),
                         background=empty, shape_augment=px)
    out = []
    for name, x, hand in (("reference renders", test_ref, test_hand), ("test", test_x, test_hand),
                          ("seed 1", s1_x, s1_hand)):
        e = tcp_error_cm(reader.read(x)[0], hand, base, offset)
        out.append(f"{name} {np.median(e):.1f} (p90 {np.percentile(e, 90):.1f})")
    print(f"{size} px, up to {px} px thicker: " + ", ".join(out) + f"; {(time.perf_counter() - t0) / 60:.1f} min")


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
