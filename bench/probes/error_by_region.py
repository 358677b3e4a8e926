"""A probe: where a joint-route checkpoint's J_E errs on people. Its TCP-to-hand error (median, cm) and mean error
vector (world xyz, cm) on the built-in test demos and the seed-1 demos, by the hand's height and by its reach (world x),
and each axis's slope of the TCP read on the true hand position (1: it follows the hand; 0: one value whatever the
hand does). The robot data's TCP spread (`data/demo/robot`) is printed beside it.

    .venv/bin/python bench/probes/error_by_region.py runs/quick_joint/checkpoints/final.pt [B.pt ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

HEIGHTS = ((0.0, 0.8, "below 0.80 m (at the block)"), (0.8, 0.9, "0.80-0.90 m"), (0.9, 9.0, "above 0.90 m"))
REACHES = ((0.0, 0.45, "x below 0.45 m"), (0.45, 0.65, "x 0.45-0.65 m"), (0.65, 0.85, "x 0.65-0.85 m"),
           (0.85, 9.0, "x above 0.85 m"))


def main(paths: list[str]) -> None:
    import torch

    from bench.joint_ceiling import SEED1
    from conversion.inference import Translator
    from conversion.robot import RobotStage, dataset_scene
    from datasets.robot_frames import RobotFrames
    from evaluation.artifacts import load_demos
    from evaluation.metrics import tcp_error_cm
    from robot.ur_ik import tcp_position

    torch.set_num_threads(2)
    scene, _ = dataset_scene(ROOT / "data/demo/human")
    sets = {"test": load_demos(ROOT / "data/demo/human", "test")[0], "seed 1": load_demos(ROOT / SEED1, "all")[0]}
    robot = RobotFrames(ROOT / "data/demo/robot")
    with RobotStage(scene) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
    t = tcp_position(np.asarray(robot.labels["joints_rad"]), base, offset)
    print(f"robot data TCP: mean {t.mean(0).round(3)}, std {t.std(0).round(3)}, min {t.min(0).round(2)}, "
          f"max {t.max(0).round(2)} m")
    for path in paths:
        model = Translator.load(path, device="cpu")
        lo, hi = model.joint_limits
        for name, ds in sets.items():
            q = lo + np.concatenate([model.infer(d.frames, images=False)["joints"] for d in ds]) * (hi - lo)
            hand = np.concatenate([d.truth["hand_position"] for d in ds])
            read = tcp_position(q, base, offset)
            err = tcp_error_cm(q, hand, base, offset)
            print(f"{path}, {name}: median {np.median(err):.1f} cm; hand mean {hand.mean(0).round(3)} std "
                  f"{hand.std(0).round(3)}, read mean {read.mean(0).round(3)} std {read.std(0).round(3)} m")
            slopes = [np.polyfit(hand[:, a], read[:, a], 1)[0] for a in range(3)]
            print("  slope of the TCP read on the hand, x y z: " + " ".join(f"{s:.2f}" for s in slopes))
            for axis, bins in ((2, HEIGHTS), (0, REACHES)):
                for lo_, hi_, label in bins:
                    sel = (hand[:, axis] >= lo_) & (hand[:, axis] < hi_)
                    if sel.any():
                        off = 100 * (read[sel] - hand[sel]).mean(0)
                        print(f"  hand {label}: {sel.sum()} frames, median {np.median(err[sel]):.1f} cm, mean "
                              f"error xyz ({off[0]:+.1f}, {off[1]:+.1f}, {off[2]:+.1f}) cm")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    main(sys.argv[1:])
