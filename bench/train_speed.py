"""Benchmark of one training iteration (a script, not a test): prints a table and writes JSON.

    python bench/train_speed.py [--out bench/results/train_speed.json] [--size 128] [--iters 10]

Seconds per iteration at the reference CycleGAN's defaults (ResNet-9 generators with ngf 64, 70x70 PatchGANs with
ndf 64, instance norm, batch 1) at 128x128, for `cyclegan` and `joint` (the same plus J_E and J_D), in fp32 and in
bf16 autocast with channels-last. Each setting runs in its own process so that its peak memory (max RSS) is its
own. Synthetic inputs: the data pipeline is not part of the figure (it is < 2 ms per step at this size).
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SETTINGS = [("cyclegan", False), ("cyclegan", True), ("joint", False), ("joint", True)]


def one(mode: str, bf16: bool, size: int, iters: int, warmup: int) -> dict:
    import torch

    from translation.models import MODELS
    from translation.train_config import TrainConfig
    from typed_config import from_dict

    cfg = from_dict(TrainConfig, {"data": {"load_size": size, "crop_size": size},
                                  "model": {"mode": mode, "joint_decoder": "unused: weights are random here"},
                                  "runtime": {"bf16": bf16, "channels_last": bf16}})
    torch.manual_seed(0)
    extra = {"bank": torch.rand(12_000, 6)} if mode == "joint" else {}
    model = MODELS[mode](cfg, 6, torch.device("cpu"), **extra)
    batch = {k: torch.rand(1, 3, size, size) * 2 - 1 for k in ("human", "human_next", "robot")}
    batch["joints"] = torch.rand(1, 6)
    for _ in range(warmup):
        model.train_step(batch)
    times = []
    for _ in range(iters):
        t = time.perf_counter()
        model.train_step(batch)
        times.append(time.perf_counter() - t)
    times.sort()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {"mode": mode, "precision": "bf16 + channels_last" if bf16 else "fp32", "s_per_iter": sum(times) / iters,
            "median_s": times[len(times) // 2], "peak_rss_mb": peak,
            "threads": torch.get_num_threads(), "parameters_m": sum(p.numel() for p in model.nets.parameters()) / 1e6}


def l_real_speed(sizes=(12_000, 100_000, 1_000_000), batch: int = 2, repeats: int = 20) -> list[dict]:
    """L_real forward + backward (exact nearest-vector search, chunked) per step, for growing banks."""
    import torch

    from translation.losses import l_real

    out = []
    g = torch.Generator().manual_seed(0)
    for m in sizes:
        bank = torch.rand(m, 6, generator=g)
        bank_sq = bank.pow(2).sum(1)  # precomputed once, as the training model does
        z = torch.rand(batch, 6, generator=g, requires_grad=True)
        l_real(z, bank, bank_sq=bank_sq).backward()
        t = time.perf_counter()
        for _ in range(repeats):
            l_real(z, bank, bank_sq=bank_sq).backward()
        out.append({"bank": m, "batch": batch, "ms": (time.perf_counter() - t) / repeats * 1e3})
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "train_speed.json")
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--iters", type=int, default=10)
    p.add_argument("--warmup", type=int, default=3)
    p.add_argument("--l-real-only", action="store_true", help="only the L_real bank-size timing")
    p.add_argument("--one", nargs=2, metavar=("MODE", "BF16"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.one:
        print(json.dumps(one(args.one[0], args.one[1] == "1", args.size, args.iters, args.warmup)))
        return
    bank_rows = l_real_speed()
    print("L_real (forward + backward, J_E(x) and J_E(x_next)) per step: " +
          ", ".join(f"{r['bank']:,} vectors {r['ms']:.2f} ms" for r in bank_rows))
    if args.l_real_only:
        return
    rows = []
    for mode, bf16 in SETTINGS:
        r = subprocess.run([sys.executable, __file__, "--one", mode, str(int(bf16)), "--size", str(args.size),
                            "--iters", str(args.iters), "--warmup", str(args.warmup)], capture_output=True, text=True,
                           check=True)
        rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
        print(f"  {mode:9s} {rows[-1]['precision']:22s} {rows[-1]['s_per_iter']:.3f} s/iter", file=sys.stderr)
    fp32 = {r["mode"]: r["s_per_iter"] for r in rows if r["precision"] == "fp32"}
    print(f"\nTraining iteration, {args.size}x{args.size}, batch 1, reference sizes ({platform.processor() or 'CPU'}, "
          f"{rows[0]['threads']} threads)")
    print("| mode | precision | parameters | s / iter | median | speed-up vs fp32 | peak RSS |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        r["speedup_vs_fp32"] = fp32[r["mode"]] / r["s_per_iter"]
        print(f"| {r['mode']} | {r['precision']} | {r['parameters_m']:.2f} M | {r['s_per_iter']:.3f} | "
              f"{r['median_s']:.3f} | {r['speedup_vs_fp32']:.2f}x | {r['peak_rss_mb']:.0f} MB |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"size": args.size, "iters": args.iters, "rows": rows, "l_real": bank_rows},
                                   indent=2) + "\n")
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
