"""NCHW against channels-last (NHWC) in fp32, one training step of each of make demo's networks (a script, not a test):
prints a table, writes JSON.

    .venv/bin/python bench/layout_speed.py [--steps 20] [--threads 1] [--out bench/results/layout_speed.json]

Both layouts of one network train in the same process, a step of each in turn (the order reversed every step), so
that a machine's drift (up to 2x over hours) falls on both alike: separate processes minutes apart disagreed on the
sign. The networks: the quick configs' joint run (G, F, the discriminators, J_E; the renderer stage's step is the same
G), J_D and the plain CycleGAN (bench/train_speed.py's models, synthetic inputs), and the pose estimator
(pose/keypoint_net.py at its defaults: batch 48 and 6 negatives, 96 px). One thread, as in make demo's lanes. Run it
under `ONEDNN_MAX_CPU_ISA=AVX2 ATEN_CPU_CAPABILITY=avx2` for an AVX2-only CPU's kernels. What it decides:
`runtime.channels_last: auto` (compute/precision.py).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.compute import configure, cpu_name, precision
from h2r.datasets.format import write_json_atomic
from h2r.pose.keypoint_net import KeypointNet, KeypointNetConfig
from h2r.sim.skeleton import KEYPOINTS

from bench.machine import interleaved
from bench.train_speed import build

LAYOUTS = {"NCHW": "fp32", "channels-last": "fp32 channels-last"}  # bench/train_speed.py's settings


def translation_step(mode: str, layout: str):
    model, batch, _ = build("quick", mode, LAYOUTS[layout])
    return lambda: model.train_step(batch)


def pose_step(layout: str, width: int | None = None, prec: precision.Precision | None = None):
    """One training step of the pose estimator (its defaults; `width` another first stage's channels), in fp32 or
    `prec`'s autocast, on a synthetic batch."""
    cfg = KeypointNetConfig()
    fmt = torch.channels_last if layout == "channels-last" else torch.contiguous_format
    torch.manual_seed(0)
    net = KeypointNet(len(KEYPOINTS), width or cfg.width).to(memory_format=fmt)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    x = torch.rand(cfg.batch + cfg.batch // 8, 3, cfg.input_size, cfg.input_size).contiguous(memory_format=fmt)
    prec = prec or precision.resolve(False, "cpu")

    def step():
        with precision.autocast(prec):
            uv, depth, presence = net(x)
        loss = uv.abs().mean() + depth.abs().mean() + presence.abs().mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return step


def compare(name: str, make, steps: int) -> dict:
    med = interleaved({layout: make(layout) for layout in LAYOUTS}, steps, progress=False)
    return {"network": name, "nchw_s": med["NCHW"], "channels_last_s": med["channels-last"],
            "cl_over_nchw": med["channels-last"] / med["NCHW"]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=20, help="timed steps of each layout per network")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "layout_speed.json")
    args = p.parse_args()
    threads = configure(args.threads)
    nets = [("joint run (quick_joint)", lambda lay: translation_step("joint", lay)),
            ("J_D (quick_joint_decoder)", lambda lay: translation_step("joint_decoder", lay)),
            ("plain CycleGAN (quick_cyclegan)", lambda lay: translation_step("cyclegan", lay)),
            ("pose estimator", pose_step)]
    rows, started = [], time.perf_counter()
    for i, (name, make) in enumerate(nets):
        rows.append(compare(name, make, args.steps))
        left = (time.perf_counter() - started) / (i + 1) * (len(nets) - i - 1)
        print(f"  [{i + 1}/{len(nets)}] {name}: {rows[-1]['cl_over_nchw']:.3f}x (ETA {left / 60:.1f} min)",
              file=sys.stderr)
    print(f"\nfp32 training step, median of {args.steps} (CPU: {cpu_name()}, {threads} thread(s))")
    print("| network | NCHW (s) | channels-last (s) | channels-last / NCHW |")
    print("|---|---|---|---|")
    for r in rows:
        print(f"| {r['network']} | {r['nchw_s']:.3f} | {r['channels_last_s']:.3f} | {r['cl_over_nchw']:.3f} |")
    write_json_atomic(args.out, {"cpu": cpu_name(), "threads": threads, "steps": args.steps, "rows": rows})
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
