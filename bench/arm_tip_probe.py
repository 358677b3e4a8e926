"""How far the arm's tip in the depth frames takes MediaPipe's hand on the synthetic RGB-D demos (a probe: prints a
table, writes JSON).

    .venv/bin/python bench/arm_tip_probe.py [--set train] [--out bench/results/arm_tip_probe.json]

The pose route with depth lifts each landmark by the depth at its pixel; with MediaPipe it then takes each hand as
the arm's tip on the person's surface (`conversion.route.arm_tip`: of the person's pixels, MediaPipe's own
segmentation, within ARM_TIP_RADIUS of the lifted hand, those within ARM_TIP_LENGTH of the farthest along the forearm).
This scores the lifted right hand against the demos' true hand, without the tip and over a grid of the two lengths:
the grid the route's values were chosen on, on the train split of bench/depth_pose.py's seed-0 depth demos (its
"test" set's folder, every demo not in the test split); `--set test` / `"seed 1"` score the chosen values elsewhere.
Median and 90th percentile over the frames where MediaPipe found the person, cm.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion import route as route_mod
from h2r.conversion.routes import RouteSpec, build
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import load_truth
from h2r.datasets.sequences import open_sequences
from h2r.sim.skeleton import KEYPOINTS

from bench.depth_pose import SETS, probe_set
from bench.machine import cpu_name

RADII = (0.15, 0.20, 0.25)
LENGTHS = (0.04, 0.06, 0.08, 0.10)
HAND, ELBOW = KEYPOINTS.index("right_hand"), KEYPOINTS.index("right_elbow")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--set", default="train", choices=["train", *SETS])
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/arm_tip_probe.json")
    args = p.parse_args()
    folder, split = probe_set(args.set)
    built = build(RouteSpec(route="pose", estimator="mediapipe"), folder, quiet=True)
    pose = built.route
    errors: dict[str, list[np.ndarray]] = {"lifted": []}
    calib = None
    for seq in open_sequences(folder, split=split, random_frames=False):
        lm = pose.landmarks(seq)
        lifted, _ = pose.lift(replace(lm, person=None), seq)  # the depth at each pixel, no tip
        truth = load_truth(folder, seq.name)["hand_position"]
        depth = seq.depth(scale=pose.calib.depth_scale)
        calib = calib or pose.calib.for_image(depth.shape[2], depth.shape[1])
        found = np.flatnonzero(lm.found)
        errors["lifted"].append(np.linalg.norm(lifted.world[found, HAND] - truth[found], axis=1))
        for r in RADII:
            for length in LENGTHS:
                route_mod.ARM_TIP_RADIUS, route_mod.ARM_TIP_LENGTH = r, length
                out = []
                for i in found:
                    hand = lifted.world[i, HAND]
                    tip = route_mod.arm_tip(hand, lifted.world[i, ELBOW], depth[i], lm.person[i], calib)
                    out.append(np.linalg.norm((hand if tip is None else tip) - truth[i]))
                errors.setdefault(f"tip {r:.2f} x {length:.2f}", []).append(np.asarray(out))
    rows = []
    for name, parts in errors.items():
        e = 100 * np.concatenate(parts)
        rows.append({"variant": name, "median_cm": float(np.median(e)), "p90_cm": float(np.percentile(e, 90)),
                     "frames": int(len(e))})
    fmt.write_json_atomic(args.out, {"cpu": cpu_name(), "set": args.set, "folder": str(folder.relative_to(ROOT)),
                                     "split": split, "rows": rows})
    print(f"set {args.set} ({folder.relative_to(ROOT)}, split {split}): MediaPipe's right hand to the true hand, cm")
    print("| variant (radius x length, m) | median | p90 | frames |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['variant']} | {r['median_cm']:.1f} | {r['p90_cm']:.1f} | {r['frames']} |")
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
