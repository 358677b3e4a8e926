"""Benchmark of one training step (a script, not a test): prints a table and writes JSON.

    .venv/bin/python bench/train_speed.py [--out bench/results/train_speed.json] [--only reference|quick]
                                          [--iters 10] [--profile] [--no-compile]

Two families of sizes, each in three settings:
- `reference`: the reference CycleGAN's defaults (ResNet-9 generators with ngf 64, 70x70 PatchGANs with ndf 64,
  instance norm, batch 1) at 128x128, for `cyclegan` and `joint` (the same plus J_E and J_D);
- `quick`: the configs `make demo` trains (configs/quick_cyclegan.yaml, quick_joint.yaml, quick_joint_decoder.yaml;
  64 px);
- settings: fp32 eager (the reference's own step costs what ours does in fp32: "x times the reference" is "x times
  fp32 eager"), bf16 autocast + channels-last eager (what the configs used before `runtime.compile`), and the same
  compiled (`runtime.compile`: inductor, each network in place); for the quick configs also fp32 compiled and
  bf16 compiled in the default (NCHW) layout, which choose the quick configs' setting; and `auto`, the configs'
  own setting (runtime.bf16: auto), which is bf16 or fp32 by the device (compute/precision.py): the table names
  the CPU kind of every row (ONEDNN_MAX_CPU_ISA=AVX2 ATEN_CPU_CAPABILITY=avx2 gives an AVX2-only CPU's kernels).

Each row runs in its own process with an empty inductor cache, so the compiled rows pay a cold compile, as a fresh
machine does; the first step (where compilation happens) is timed apart from the median of `--iters` steps after
2 warm-up steps. For the quick configs the table adds a 2,000-step run, compile included: first step + 1,999 x
median. `--profile` adds, per row, the top operators of one step (torch.profiler, self CPU time), written to the
JSON and printed for the rows named in PROFILED. L_real's cost for growing joint banks closes the table.
Synthetic inputs: the data pipeline is not part of the figure (it is < 2 ms per step at these sizes).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.compute import configure, cpu_kind
from h2r.datasets.format import write_json_atomic
from h2r.datasets.transforms import Preprocess
from h2r.sim.camera import Camera, workspace_crop
from h2r.sim.config import RenderConfig
from h2r.translation.losses import l_real
from h2r.translation.models import model_class
from h2r.translation.train_config import TrainConfig

from bench.machine import cpu_name
from h2r import typed_config

# Every key set explicitly: the quick configs' own runtime section must not leak into the fp32 row.
PRECISIONS = {"auto": {"bf16": "auto", "channels_last": "auto", "compile": False},  # the configs' own: the device's
              "fp32": {"bf16": False, "channels_last": False, "compile": False},
              "fp32 channels-last": {"bf16": False, "channels_last": True, "compile": False},
              "bf16": {"bf16": True, "channels_last": True, "compile": False},
              "bf16+compile": {"bf16": True, "channels_last": True, "compile": True},
              "fp32+compile": {"bf16": False, "channels_last": False, "compile": True},
              "bf16 NCHW+compile": {"bf16": True, "channels_last": False, "compile": True}}
REFERENCE_SETTINGS = ("auto", "fp32", "bf16", "bf16+compile")
ROWS = [("reference", m, p) for m in ("cyclegan", "joint") for p in REFERENCE_SETTINGS] + \
       [("quick", m, p) for m in ("cyclegan", "joint", "joint_decoder") for p in PRECISIONS]
ROWS_NO_COMPILE = [r for r in ROWS if "compile" not in r[2]]
PROFILED = {("reference", "cyclegan"), ("quick", "joint")}
RUN_STEPS = 2000  # a quick config's run (make demo), for the compile-included figure


def build(family: str, mode: str, precision: str, config: str = "", overrides: tuple[str, ...] = ()):
    """The model of `family` (quick: configs/quick_{config or mode}.yaml, with `overrides`) and a synthetic batch."""
    flags = [f"--runtime.{k}={v}" for k, v in PRECISIONS[precision].items()]
    flags += ["--model.joint_decoder=unused (random weights)"] if mode == "joint" else []
    if family == "quick":
        cfg = typed_config.load(TrainConfig, ROOT / f"configs/quick_{config or mode}.yaml", [*flags, *overrides])
    else:
        cfg = typed_config.load(TrainConfig, None, ["--data.load_size=128", "--data.crop_size=128",
                                                    f"--model.mode={mode}", *flags])
    torch.manual_seed(0)
    size, b = cfg.data.crop_size, cfg.optim.batch_size
    extra = {"bank": torch.rand(1200, 6), "bank_groups": torch.arange(1200) // 40,
             "background": torch.rand(3, size, size) * 2 - 1} if mode == "joint" else {}
    model = model_class(cfg)(cfg, 6, torch.device("cpu"), **extra)
    if mode == "joint" and cfg.model.generator_condition == "sketch":  # the default scene's camera and robot base
        scene = RenderConfig()
        base = np.eye(4)
        base[:3, 3] = scene.robot.base_position
        model.set_sketch(Camera.from_config(scene.camera, 128), base, 0.15, ([-np.pi] * 6, [np.pi] * 6),
                         Preprocess(size, size, workspace_crop(scene) if cfg.data.workspace_crop else None))
    batch = {k: torch.rand(b, 3, size, size) * 2 - 1 for k in ("human", "human_next", "robot")}
    batch["joints"] = torch.rand(b, 6)
    if mode == "joint":  # what J_E reads (silhouettes, in the quick config) and the robot frames it learns from
        batch["human_enc"], batch["human_next_enc"] = batch["human"].clone(), batch["human_next"].clone()
        n = cfg.loss.robot_label_batch
        batch["label_robot"], batch["label_joints"] = torch.rand(n, 3, size, size) * 2 - 1, torch.rand(n, 6)
        if cfg.loss.robot_pair_batch:  # the renderer stage's robot frames, each drawn from its own joints
            n = cfg.loss.robot_pair_batch
            batch["pair_robot"], batch["pair_joints"] = torch.rand(n, 3, size, size) * 2 - 1, torch.rand(n, 6)
    return model, batch, cfg


def top_ops(model, batch, n: int = 12) -> list[dict]:
    from torch.profiler import ProfilerActivity, profile  # --profile only

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(3):
            model.train_step(batch)
    total = sum(e.self_cpu_time_total for e in prof.key_averages())
    ops = sorted(prof.key_averages(), key=lambda e: -e.self_cpu_time_total)[:n]
    return [{"op": e.key[:60], "ms_per_step": e.self_cpu_time_total / 3e3, "share": e.self_cpu_time_total / total,
             "calls_per_step": e.count / 3} for e in ops]


def one(family: str, mode: str, precision: str, iters: int, profile: bool) -> dict:
    configure()
    model, batch, cfg = build(family, mode, precision)
    t = time.perf_counter()
    model.train_step(batch)
    first = time.perf_counter() - t
    for _ in range(2):
        model.train_step(batch)
    times = []
    for _ in range(iters):
        t = time.perf_counter()
        model.train_step(batch)
        times.append(time.perf_counter() - t)
    times.sort()
    row = {"family": family, "mode": mode, "precision": precision, "compiled": model.compiled,
           "size": cfg.data.crop_size, "batch": cfg.optim.batch_size, "first_step_s": first,
           "median_s": times[len(times) // 2], "mean_s": sum(times) / len(times),
           "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
           "resolved": model.precision.name, "cpu_kind": cpu_kind(),
           "threads": torch.get_num_threads(), "parameters_m": sum(p.numel() for p in model.nets.parameters()) / 1e6}
    if profile:
        row["top_ops"] = top_ops(model, batch)
    return row


def l_real_speed(sizes=(12_000, 100_000, 1_000_000), batch: int = 2, repeats: int = 20) -> list[dict]:
    """L_real forward + backward (exact nearest-vector search, chunked) per step, for growing banks."""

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


def print_tables(rows: list[dict]) -> None:
    print("| CPU kind | sizes | mode | precision | first step (s) | s/step (median) | x fp32 eager | x bf16 eager | "
          f"{RUN_STEPS:,} steps (min) | peak RSS |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        same = [b for b in rows if b["family"] == r["family"] and b["mode"] == r["mode"]]
        base = {b["precision"]: b["median_s"] for b in same}
        r["x_fp32_eager"] = base["fp32"] / r["median_s"]
        r["x_bf16_eager"] = base["bf16"] / r["median_s"]
        r["run_s"] = r["first_step_s"] + (RUN_STEPS - 1) * r["median_s"]
        run = f"{r['run_s'] / 60:.1f}" if r["family"] == "quick" else ""
        name = r["precision"] if r["compiled"] or "compile" not in r["precision"] else r["precision"] + " (eager!)"
        name += f" ({r['resolved']})" if r["precision"] == "auto" else ""
        print(f"| {r['cpu_kind']} | {r['family']} {r['size']} px b{r['batch']} | {r['mode']} | {name} | "
              f"{r['first_step_s']:.1f} | "
              f"{r['median_s']:.3f} | {r['x_fp32_eager']:.2f} | {r['x_bf16_eager']:.2f} | {run} | "
              f"{r['peak_rss_mb']:.0f} MB |")
    for r in rows:
        if r.get("top_ops") and (r["family"], r["mode"]) in PROFILED:
            print(f"\nTop operators of one step, {r['family']} {r['mode']} {r['precision']} "
                  f"({r['median_s'] * 1e3:.0f} ms/step):")
            print("| op | ms/step | share | calls/step |")
            print("|---|---|---|---|")
            for o in r["top_ops"]:
                print(f"| {o['op']} | {o['ms_per_step']:.1f} | {o['share']:.0%} | {o['calls_per_step']:.0f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "train_speed.json")
    p.add_argument("--only", choices=("reference", "quick"), help="one family of sizes")
    p.add_argument("--iters", type=int, default=10)
    p.add_argument("--profile", action="store_true", help="the top operators of one step, per row")
    p.add_argument("--no-compile", action="store_true", help="leave out the compiled rows (minutes of compiling)")
    p.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.one:
        print(json.dumps(one(*args.one, args.iters, args.profile)))
        return

    rows = []
    todo = [r for r in (ROWS_NO_COMPILE if args.no_compile else ROWS) if args.only in (None, r[0])]
    started = time.perf_counter()
    for i, (family, mode, precision) in enumerate(todo):
        with tempfile.TemporaryDirectory() as cache:  # a cold inductor cache for every row
            env = {**os.environ, "TORCHINDUCTOR_CACHE_DIR": cache}
            cmd = [sys.executable, __file__, "--one", family, mode, precision, "--iters", str(args.iters)]
            r = subprocess.run(cmd + (["--profile"] if args.profile else []), capture_output=True, text=True,
                               cwd=ROOT, env=env)
        if r.returncode:
            sys.exit(f"{family} {mode} {precision} failed:\n{r.stderr[-3000:]}")
        rows.append(json.loads(r.stdout.strip().splitlines()[-1]))
        left = (time.perf_counter() - started) / (i + 1) * (len(todo) - i - 1)
        print(f"  [{i + 1}/{len(todo)}] {family} {mode} {precision}: first {rows[-1]['first_step_s']:.1f} s, "
              f"{rows[-1]['median_s']:.3f} s/step (ETA {left / 60:.0f} min)", file=sys.stderr)
    bank_rows = l_real_speed()
    print(f"\nTraining step, batch as configured (CPU: {cpu_name()}, {rows[0]['threads']} threads)")
    print_tables(rows)
    print("\nL_real (forward + backward, J_E(x) and J_E(x_next)) per step: " +
          ", ".join(f"{r['bank']:,} vectors {r['ms']:.2f} ms" for r in bank_rows))
    write_json_atomic(args.out, {"cpu": cpu_name(), "iters": args.iters, "run_steps": RUN_STEPS, "rows": rows,
                                 "l_real": bank_rows})
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
