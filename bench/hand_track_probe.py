"""How the hand's track check (`pose.mapping.implausible_track`) moves MediaPipe with depth on the synthetic RGB-D
demos' train split (a probe: prints a table, writes JSON).

    .venv/bin/python bench/hand_track_probe.py [--set train] [--out bench/results/hand_track_probe.json]

The pose route with depth keeps, of the frames with a person, the longest chain in which each right-hand point lies
within HAND_SLACK + HAND_SPEED x (time since the one before) and fills the rest as missed frames. This converts the
train split of bench/depth_pose.py's seed-0 depth demos (every demo not in its "test" split) with `convert.py --route
pose --estimator mediapipe --demo.see_object=false`, as a user runs it, for a grid of the two values and without the
check, and scores the trajectory's TCP against the demos' true hand (median and p90 over frames, cm): the grid the
route's values were chosen on. `--set test` / `"seed 1"` score the same grid elsewhere, `"seed 5"` on a third set that
no figure elsewhere reads (20 demos rendered with `--seed 5`, every demo).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.datasets import format as fmt
from h2r.datasets.human_demos import read_manifest
from h2r.pose import mapping

from bench.depth_pose import SETS, probe_set, score
from bench.machine import cpu_name
from h2r import convert

SPEEDS = (1.0, 1.5, 2.0)  # m/s
SLACKS = (0.03, 0.05, 0.08)  # m
SETS = {**SETS, "seed 5": ("data/bench/depth_seed5", "all", ["--demos", "20", "--seed", "5", "--size", "128"])}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--set", default="train", choices=["train", *SETS])
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/hand_track_probe.json")
    args = p.parse_args()
    folder, split = probe_set(args.set, SETS)
    size = int(read_manifest(folder)["image_size"][0])
    chosen = mapping.HAND_SPEED, mapping.HAND_SLACK
    rows = []
    try:
        for speed, slack in [(math.inf, math.inf), *((v, s) for v in SPEEDS for s in SLACKS)]:
            mapping.HAND_SPEED, mapping.HAND_SLACK = speed, slack
            name = "unchecked" if math.isinf(speed) else f"{speed:.1f} m/s x {100 * slack:.0f} cm"
            out = ROOT / "runs/bench/hand_track" / folder.name / name.replace(" ", "_").replace("/", "")
            if not (out / "index.json").is_file():
                convert.main(["--route", "pose", "--estimator", "mediapipe", "--input", str(folder), "--split", split,
                              "--out", str(out), "--videos=false", "--quiet", "--demo.see_object=false"])
            r = score(folder, out, size)
            rows.append({"variant": name, "speed_m_s": speed, "slack_m": slack,
                         "chosen": (speed, slack) == chosen, **r})
            print(f"  {name}: {r['tcp_cm_median']:.2f} cm", file=sys.stderr)
    finally:
        mapping.HAND_SPEED, mapping.HAND_SLACK = chosen
    fmt.write_json_atomic(args.out, {"cpu": cpu_name(), "set": args.set, "folder": str(folder.relative_to(ROOT)),
                                     "split": split, "window_s": mapping.HAND_WINDOW,
                                     "rows": [{k: (None if isinstance(v, float) and math.isinf(v) else v)
                                               for k, v in r.items()} for r in rows]})
    print(f"set {args.set} ({folder.relative_to(ROOT)}, split {split}): MediaPipe with depth, TCP to the true hand, cm")
    print("| check (speed x slack) | median | p90 |")
    print("|---|---|---|")
    for r in rows:
        mark = " (the route's)" if r["chosen"] else ""
        print(f"| {r['variant']}{mark} | {r['tcp_cm_median']:.2f} | {r['tcp_cm_p90']:.1f} |")
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
