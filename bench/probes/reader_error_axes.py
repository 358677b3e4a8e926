"""A probe: where the silhouette reader R's error on people lies. R (the bench's best row: workspace crop,
silhouettes, up to 2 px thicker) is trained on `data/bench/robot_workspace` with training seed SEED, and its TCP
error on the test demos and the seed-1 demos is split along the camera ray (depth) and across it (where in the
image), with its mean offset in world coordinates:

    .venv/bin/python bench/probes/reader_error_axes.py [SEED]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(seed: int = 0) -> None:
    import torch

    from bench.joint_ceiling import SEED1, WORKSPACE, frames_and_truth
    from conversion.robot import RobotStage, dataset_scene
    from evaluation.judge import train_judge
    from render.camera import workspace_crop
    from robot.ur_ik import tcp_position

    torch.set_num_threads(2)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    with RobotStage(scene) as stage:
        empty, base, offset = stage.render_empty(), stage.base_pose(), stage.tcp_offset
    eye = np.asarray(scene.camera.eye, float)
    reader = train_judge(ROOT / WORKSPACE, size=64, steps=1500, progress=False, box=workspace_crop(scene),
                         background=empty, shape_augment=2, seed=seed)
    for name, path, split in (("test", ROOT / "data/demo/human", "test"), ("seed 1", ROOT / SEED1, "all")):
        x, _, hand, _ = frames_and_truth(path, split)
        d = tcp_position(reader.read(x)[0], base, offset) - hand
        ray = (hand - eye) / np.linalg.norm(hand - eye, axis=1, keepdims=True)
        along = (d * ray).sum(1)
        across = np.linalg.norm(d - along[:, None] * ray, axis=1)
        print(f"seed {seed}, {name}: median {100 * np.median(np.linalg.norm(d, axis=1)):.1f} cm; along the ray "
              f"{100 * np.median(np.abs(along)):.1f} cm, across it {100 * np.median(across):.1f} cm (medians); "
              f"mean offset xyz {np.round(100 * d.mean(0), 1)} cm")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
