"""A probe: how near the robot data comes to the poses a task needs. For each robot dataset named, the distance
from each of the built-in test demos' reference poses to the nearest frame of the dataset, in normalised joints
(each joint's range scaled to [0, 1], the space of J_E's output and of L_real's bank), median and p90.

    .venv/bin/python bench/probes/bank_distance.py data/demo/robot [OTHER_ROBOT_DATA ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def main(roots: list[str]) -> None:
    from datasets.robot_frames import RobotFrames
    from evaluation.artifacts import load_demos

    demos = load_demos(ROOT / "data/demo/human", "test")[0]
    ref = np.concatenate([d.truth["robot_joints_rad"] for d in demos])
    for root in roots:
        data = RobotFrames(ROOT / root)
        space = data.joint_space()
        bank = np.asarray(data.labels["joints_norm"])
        dist = np.linalg.norm(space.normalize(ref)[:, None] - bank[None], axis=2).min(1)
        print(f"{root} ({len(bank)} frames): reference poses to the nearest frame, median {np.median(dist):.3f}, "
              f"p90 {np.percentile(dist, 90):.3f}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    main(sys.argv[1:])
