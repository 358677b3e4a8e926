"""A diagnosis of the person prior's 3D geometry against the person's: for the train demos' frames, split by the
hand's height, the mean of the person's reaching (right) shoulder (the demos' 3D keypoints) beside the shoulder the
leaning prior draws the arm from for the same hand (`datasets.person_prior`: a person 1.75 m tall standing where the
scene says, the right arm, the trunk turned up to TWIST degrees, default 30, and leant in as the reach needs at the
middle of its drawn range, 0.925 of ARM_REACH), their distances to the hand, and the prior's lean. The labels only
measure; nothing is trained or fitted.

    .venv/bin/python bench/probes/prior_geometry.py [--twist DEG]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

BANDS = ((0.0, 0.80, "below 0.80 m (at the block)"), (0.80, 0.90, "0.80-0.90 m"), (0.90, 9.0, "above 0.90 m"))


def main(twist: float = 30.0) -> None:
    from conversion.robot import dataset_scene
    from datasets.person_prior import ARM_REACH, lean_in, twist_in
    from evaluation.artifacts import load_demos
    from render.human import KEYPOINTS

    scene, _ = dataset_scene(ROOT / "data/demo/human")
    stand, h = np.array([*scene.human.stand_position, 0.0]), 1.75
    hip, neck = stand + [0, 0, 0.53 * h], stand + [0, 0, 0.82 * h]
    demos = load_demos(ROOT / "data/demo/human", "train")[0]
    hand = np.concatenate([d.truth["hand_position"] for d in demos])
    person = np.concatenate([d.truth["keypoints_3d"][:, KEYPOINTS.index("right_shoulder")] for d in demos])
    prior, lean = [], []
    for p in hand:
        shoulder = twist_in(neck, neck + [0, -0.18, -0.02], p, np.radians(twist))
        rot = lean_in(hip, shoulder, p, 0.925 * ARM_REACH * h)
        prior.append(hip + rot @ (shoulder - hip))
        lean.append(np.degrees(np.arccos(np.clip(rot[2, 2], -1, 1))))
    prior, lean = np.array(prior), np.array(lean)
    print("| the hand | frames | person's right shoulder, mean (m) | prior's | to the hand, median (m): person / "
          "prior | prior's lean, median (deg) |\n|---|---|---|---|---|---|")
    for lo, hi, name in BANDS:
        m = (hand[:, 2] >= lo) & (hand[:, 2] < hi)
        dist = [np.median(np.linalg.norm(s[m] - hand[m], axis=1)) for s in (person, prior)]
        print(f"| {name} | {m.sum()} | {np.round(person[m].mean(0), 2).tolist()} | "
              f"{np.round(prior[m].mean(0), 2).tolist()} | {dist[0]:.2f} / {dist[1]:.2f} | {np.median(lean[m]):.0f} |")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--twist", type=float, default=30.0)
    main(p.parse_args().twist)
