"""The pose estimator's training step by network width, in this CPU's precision (a script, not a test): prints a
table, writes JSON.

    .venv/bin/python bench/estimator_size.py [--widths 16 24 32] [--steps 20] [--out bench/results/estimator_size.json]

One training step of pose/keypoint_net.py's KeypointNet at its defaults (batch 48 and 6 negatives, 96 px,
channels-last) for each first-stage width, the widths a step each in turn in one process (the order reversed every
step), so that the machine's drift falls on all alike; one thread, as in make demo's lanes; the precision `auto`
picks here (bf16 autocast where the CPU has native bf16 kernels). Its ratios scale the estimator's stage in
`python plan.py` (`plan.POSE_WIDTH_TIME`). What each width buys in accuracy: bench/depth_pose.py on its checkpoint
(docs/results.md).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.compute import configure, cpu_name, precision
from h2r.datasets.format import write_json_atomic

from bench.layout_speed import pose_step


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--widths", type=int, nargs="+", default=[16, 24, 32])
    p.add_argument("--steps", type=int, default=20, help="timed steps of each width")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "estimator_size.json")
    args = p.parse_args()
    threads = configure(args.threads)
    prec = precision.resolve("auto", "cpu")
    fns = {w: pose_step("channels-last", w, prec) for w in args.widths}
    times: dict[int, list[float]] = {w: [] for w in args.widths}
    started = time.perf_counter()
    for i in range(args.steps + 2):  # two warm-up steps each (oneDNN builds its kernels)
        for w in (args.widths if i % 2 == 0 else args.widths[::-1]):
            t = time.perf_counter()
            fns[w]()
            if i >= 2:
                times[w].append(time.perf_counter() - t)
        if i % 5 == 4:
            left = (time.perf_counter() - started) / (i + 1) * (args.steps + 1 - i)
            print(f"  step {i + 1}/{args.steps + 2} (ETA {left:.0f} s)", file=sys.stderr)
    med = {w: sorted(v)[len(v) // 2] for w, v in times.items()}
    widest = max(args.widths)
    rows = [{"width": w, "step_s": med[w], "over_widest": med[w] / med[widest]} for w in args.widths]
    print(f"\npose estimator training step, median of {args.steps} (CPU: {cpu_name()}, {prec.describe()}, "
          f"{threads} thread(s))")
    print(f"| width | step (s) | against width {widest} |\n|---|---|---|")
    for r in rows:
        print(f"| {r['width']} | {r['step_s']:.3f} | {r['over_widest']:.2f} |")
    write_json_atomic(args.out, {"cpu": cpu_name(), "precision": prec.describe(), "threads": threads,
                                 "steps": args.steps, "rows": rows})
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
