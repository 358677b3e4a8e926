"""What bf16 autocast costs on this CPU, and on an AVX2-only CPU's kernels: a micro-benchmark (a script, not a test).

    .venv/bin/python bench/precision_probe.py [--out bench/results/precision_probe.json] [--repeats 7]

One 3x3 convolution, 64 -> 64 channels, batch 8 at 64x64, forward and backward, in fp32 and under bf16 autocast,
with this process's threads (compute.configure); the median of `--repeats` after 2 warm-up passes. It runs twice:
as this machine is, and in a subprocess with ONEDNN_MAX_CPU_ISA=AVX2 ATEN_CPU_CAPABILITY=avx2, which gives it the
kernels of an AVX2-only CPU (no bf16 units). Each row says what `auto` (compute/precision.py) picks there: bf16
where it is native, fp32 where bf16 is emulated.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import torch
from h2r.compute import precision
from h2r.datasets.format import write_json_atomic

from h2r import compute

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
AVX2 = {"ONEDNN_MAX_CPU_ISA": "AVX2", "ATEN_CPU_CAPABILITY": "avx2"}


def measure(repeats: int) -> dict:
    threads = compute.configure()
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(64, 64, 3, padding=1)
    x = torch.randn(8, 64, 64, 64, requires_grad=True)
    out = {"cpu": compute.cpu_name(), "threads": threads, "auto": precision.resolve("auto", "cpu").name}
    for name, on in (("fp32", False), ("bf16", True)):
        times = []
        for i in range(repeats + 2):
            t0 = time.perf_counter()
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=on):
                y = conv(x)
            y.float().sum().backward()
            if i >= 2:
                times.append(time.perf_counter() - t0)
        out[f"{name}_ms"] = 1000 * sorted(times)[len(times) // 2]
    out["bf16_over_fp32"] = out["bf16_ms"] / out["fp32_ms"]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "precision_probe.json")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.one:
        print(json.dumps(measure(args.repeats)))
        return

    rows = []
    for label, env in (("this CPU", {}), ("AVX2 kernels (ONEDNN_MAX_CPU_ISA=AVX2)", AVX2)):
        r = subprocess.run([sys.executable, __file__, "--one", "--repeats", str(args.repeats)], cwd=ROOT,
                           env={**os.environ, **env}, capture_output=True, text=True, check=True)
        rows.append({"kernels": label, **json.loads(r.stdout.strip().splitlines()[-1])})
    print("3x3 convolution 64 -> 64, batch 8, 64x64, forward + backward (median ms)")
    print("| kernels | CPU | threads | fp32 | bf16 autocast | bf16 / fp32 | auto picks |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['kernels']} | {r['cpu']} | {r['threads']} | {r['fp32_ms']:.0f} | {r['bf16_ms']:.0f} | "
              f"{r['bf16_over_fp32']:.2f}x | {r['auto']} |")
    write_json_atomic(args.out, {"rows": rows, "repeats": args.repeats})
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
