"""How near the CPU's own dense arithmetic the reference generator's training step runs (a script, not a test):
prints a table, writes JSON.

    .venv/bin/python bench/conv_roofline.py [--threads 2] [--out bench/results/conv_roofline.json]

The reference CycleGAN's generator (ResNet-9, ngf 64, instance norm, 128 px, batch 1: bench/train_speed.py's
`reference` size) forward and backward in fp32, timed as a median of 7 after 3 warm-up steps, beside the same
process's fp32 matrix product of two 2048 x 2048 matrices (the machine's dense rate at these threads). The step's
work is its convolutions' multiply-adds (counted from the layers' shapes) times 3: the forward, the input's gradient
and the weights'. The ratio is how much of the matrix product's rate the step reaches: what any implementation of
the same networks in fp32 could still gain on this CPU is at most its inverse.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.compute import cpu_kind
from h2r.datasets.format import write_json_atomic
from h2r.translation.generator import ResnetGenerator

from bench.machine import cpu_name

WARMUP, REPEATS = 3, 7


def conv_macs(net: torch.nn.Module, x: torch.Tensor) -> int:
    """The multiply-adds of `net`'s convolutions on `x` (forward)."""
    total = 0

    def count(m, inputs, out):
        nonlocal total
        if isinstance(m, torch.nn.Conv2d):
            total += out.numel() * m.in_channels // m.groups * m.kernel_size[0] * m.kernel_size[1]
        elif isinstance(m, torch.nn.ConvTranspose2d):
            total += inputs[0].numel() * m.out_channels // m.groups * m.kernel_size[0] * m.kernel_size[1]

    hooks = [m.register_forward_hook(count) for m in net.modules()]
    try:
        with torch.no_grad():
            net(x)
    finally:
        for h in hooks:
            h.remove()
    return total


def median_time(fn) -> float:
    for _ in range(WARMUP):
        fn()
    times = []
    for _ in range(REPEATS):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return sorted(times)[REPEATS // 2]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/conv_roofline.json")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    g, x = ResnetGenerator(), torch.randn(1, 3, 128, 128)
    macs = conv_macs(g, x)

    def step():
        g.zero_grad(set_to_none=True)
        g(x).square().mean().backward()

    a, b = torch.randn(2048, 2048), torch.randn(2048, 2048)
    gemm_s = median_time(lambda: a @ b)
    step_s = median_time(step)
    gemm = 2 * 2048 ** 3 / gemm_s / 1e9
    rate = 3 * 2 * macs / step_s / 1e9
    row = {"cpu": cpu_name(), "kind": cpu_kind(), "threads": args.threads, "g_forward_gmac": macs / 1e9,
           "g_step_s": step_s, "g_step_gflop_s": rate, "sgemm_2048_gflop_s": gemm, "ratio": rate / gemm}
    write_json_atomic(args.out, row)
    print(f"fp32, {args.threads} threads, {row['cpu']}")
    print("| the reference G's step (128 px) | its convolutions | GFLOP/s | sgemm 2048, GFLOP/s | of its rate |")
    print("|---|---|---|---|---|")
    print(f"| {step_s:.3f} s | {macs / 1e9:.2f} GMAC forward, x3 | {rate:.0f} | {gemm:.0f} | {rate / gemm:.0%} |")
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
