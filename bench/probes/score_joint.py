"""A probe: joint-route checkpoints' J_E(x) scored in TCP centimetres against the person's hand, on the built-in
test demos and on a second demo set (all demos of `data/bench/demos_seed1`), next to the constant at the train
demos' mean hand position through the IK; plus the share of frames within limits and free of collision.

    .venv/bin/python bench/probes/score_joint.py runs/quick_joint/checkpoints/final.pt [B.pt ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(paths: list[str]) -> None:
    import torch

    from bench.joint_ceiling import SEED1, frames_and_truth, hand_constant
    from conversion.inference import Translator
    from conversion.robot import RobotStage, dataset_scene
    from evaluation.metrics import tcp_error_cm
    from robot.joint_space import JointSpace

    torch.set_num_threads(2)
    demos = ROOT / "data/demo/human"
    scene, _ = dataset_scene(demos)
    sets = {"test": frames_and_truth(demos, "test"), "seed 1": frames_and_truth(ROOT / SEED1, "all")}
    with RobotStage(scene) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
        space = JointSpace.from_limits(stage.names, list(zip(*stage.task_limits, strict=True)))
        q_const = hand_constant(demos, base, space, offset)
        for name, (_, _, hand, _) in sets.items():
            e = tcp_error_cm(np.tile(q_const, (len(hand), 1)), hand, base, offset)
            print(f"constant (mean train hand through IK), {name}: median {np.median(e):.1f} cm, "
                  f"p90 {np.percentile(e, 90):.1f}")
        for path in paths:
            model = Translator.load(path, device="cpu")
            lo, hi = model.joint_limits
            for name, (frames, _, hand, _) in sets.items():
                z = np.concatenate([model.infer(frames[i:i + 64], images=False)["joints"]
                                    for i in range(0, len(frames), 64)])
                q = lo + z * (hi - lo)
                e = tcp_error_cm(q, hand, base, offset)
                flags = stage.collision_flags(q, 0.0)
                free = 1 - np.mean(np.any(np.stack(list(flags.values())), axis=0))
                print(f"{path}, {name}: median {np.median(e):.1f} cm, p90 {np.percentile(e, 90):.1f}, "
                      f"spread {z.std(0).mean():.3f}, collision-free {free:.0%}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
