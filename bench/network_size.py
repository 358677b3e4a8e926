"""A training step of make demo's networks by their size, in this CPU's precision (a script, not a test): prints a
table, writes JSON.

    .venv/bin/python bench/network_size.py [--net estimator] [--sizes 16 24 32] [--steps 20]
        [--out bench/results/estimator_size.json]
    .venv/bin/python bench/network_size.py --net renderer --sizes 32x6 32x3 24x6 16x6
        [--out bench/results/renderer_size.json]

`estimator`: one training step of pose/keypoint_net.py's KeypointNet at its defaults (batch 48 and 6 negatives, 96
px, channels-last) for each first-stage width. `renderer`: one step of the renderer stage (configs/quick_renderer.yaml:
G alone on its robot pairs, bench/train_speed.py's synthetic batch) for each G of WIDTHxBLOCKS (model.g_ngf x
model.g_blocks). The sizes a step each in turn in one process (the order reversed every step, `interleaved`), so that
the machine's drift falls on all alike; one thread, as in make demo's lanes; the precision `auto` picks here (bf16
autocast where the CPU has native bf16 kernels). The estimator's ratios scale its stage in `python plan.py`
(`plan.pose_width_factor`). What each size buys in accuracy: bench/depth_pose.py on an estimator's checkpoint,
`evaluate.py report` on a renderer stage joined to its joint run (docs/results.md).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.compute import configure, cpu_name, precision
from h2r.datasets.format import write_json_atomic

from bench.layout_speed import pose_step
from bench.machine import interleaved
from bench.train_speed import build

NETS = {"estimator": "pose estimator training step", "renderer": "renderer stage training step (G alone)"}


def renderer_step(size: str) -> Callable[[], object]:
    """One renderer-stage step of a G of `size` (WIDTHxBLOCKS), at its config's runtime (precision `auto`)."""
    width, blocks = (int(v) for v in size.split("x"))
    model, batch, _ = build("quick", "joint", "auto", "renderer", (f"--model.g_ngf={width}",
                                                                  f"--model.g_blocks={blocks}"))
    return lambda: model.train_step(batch)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--net", choices=list(NETS), default="estimator")
    p.add_argument("--sizes", nargs="+", default=None,
                   help="estimator: first-stage widths (16 24 32); renderer: WIDTHxBLOCKS (32x6 32x3 24x6 16x6)")
    p.add_argument("--steps", type=int, default=20, help="timed steps of each size")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", type=Path, default=None, help="default: bench/results/{estimator,renderer}_size.json")
    args = p.parse_args()
    sizes = args.sizes or (["16", "24", "32"] if args.net == "estimator" else ["32x6", "32x3", "24x6", "16x6"])
    if args.net == "renderer" and not all(len(s.split("x")) == 2 and all(v.isdigit() for v in s.split("x"))
                                          for s in sizes):
        p.error(f"--sizes: the renderer's are WIDTHxBLOCKS (32x6), found {' '.join(sizes)}")
    out = args.out or ROOT / "bench" / "results" / f"{args.net}_size.json"
    threads = configure(args.threads)
    prec = precision.resolve("auto", "cpu")
    fns = {s: pose_step("channels-last", int(s), prec) if args.net == "estimator" else renderer_step(s)
           for s in sizes}
    med = interleaved(fns, args.steps)
    largest = sizes[0] if args.net == "renderer" else max(sizes, key=int)
    rows = [{"size": s, "step_s": med[s], "over_reference": med[s] / med[largest]} for s in sizes]
    print(f"\n{NETS[args.net]}, median of {args.steps} (CPU: {cpu_name()}, {prec.describe()}, {threads} thread(s))")
    print(f"| size | step (s) | against {largest} |\n|---|---|---|")
    for r in rows:
        print(f"| {r['size']} | {r['step_s']:.3f} | {r['over_reference']:.2f} |")
    write_json_atomic(out, {"net": args.net, "cpu": cpu_name(), "precision": prec.describe(), "threads": threads,
                            "steps": args.steps, "reference": largest, "rows": rows})
    print(f"\nwritten {out}")


if __name__ == "__main__":
    main()
