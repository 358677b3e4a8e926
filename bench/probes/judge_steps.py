"""A probe: the report judge's TCP error on the test demos' reference renders after 1,500 and 3,000 steps, trained
as `make demo` trains it (workspace crop) on a judge dataset JUDGE and scored during training on ROBOT:

    .venv/bin/python bench/probes/judge_steps.py data/demo/judge data/demo/robot
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(judge_dir: str, robot_dir: str) -> None:
    from bench.joint_ceiling import frames_and_truth
    from conversion.robot import RobotStage, dataset_scene
    from evaluation.judge import train_judge
    from evaluation.metrics import tcp_error_cm
    from render.camera import workspace_crop

    scene, _ = dataset_scene(judge_dir)
    with RobotStage(scene) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
    _, ref, hand, _ = frames_and_truth(ROOT / "data/demo/human", "test")
    for steps in (1500, 3000):
        judge = train_judge(Path(judge_dir), Path(robot_dir), steps=steps, progress=False, box=workspace_crop(scene))
        err = tcp_error_cm(judge.read(ref)[0], hand, base, offset)
        print(f"{steps} steps: median {np.median(err):.2f} cm, p90 {np.percentile(err, 90):.2f} cm, "
              f"trained in {judge.info['train_s']:.0f} s", flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:3])
