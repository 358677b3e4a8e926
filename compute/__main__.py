"""What this machine computes with, and what `make demo` will do on it and about how long it will take.

    python -m compute              # the CPU, its precision (auto), the threads
    python -m compute plan         # make demo's plan and its estimate on this CPU (a 2-second calibration)

The estimate scales the wall time `make demo` measured on a reference machine by how long a fixed calibration
workload (a forward and backward pass of the joint run's generator, one thread, in the precision `auto` picks)
takes on this one against the same workload there. It is an estimate: the machine's speed drifts by up to 2x over hours.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import compute
import typed_config
from compute import precision
from translation.model_base import build_generator
from translation.train_config import TrainConfig

ROOT = Path(__file__).resolve().parents[1]  # the configs are read from the checkout, wherever this runs from

# make demo from a fresh clone on the reference machine, after the set-up (.venv), in minutes, and the calibration's
# median there (ms), measured the same hour (docs/results.md: "make demo's wall time"). The set-up (pip, Chromium)
# is apart: it depends on the network and the disk, not the CPU.
# Measured: 18 min 1 s in all, about 2.5 of them the set-up; the calibration 31-34 ms. The same machine under the
# AVX2 restriction took 31 min 51 s with a 65 ms calibration, where this estimates 30.5 min after the set-up.
REFERENCE = {"cpu": "Intel Xeon with AMX-BF16, 2 cores", "demo_min": 15.5, "calibration_ms": 33.0}
# The renderer stage came after that measurement. Its own, in make demo's lane (one thread, beside another one-thread
# training): a median 0.95 s a step, 31.4 min for 2,000, on an Intel Xeon @ 2.00GHz without bf16 units, whose
# calibration took 158-161 ms (docs/results.md). It adds to the estimate at that rate, scaled by the calibration
# like the rest.
RENDERER = {"cpu": "Intel Xeon @ 2.00GHz, AVX512 without bf16 units", "step_s": 0.95, "calibration_ms": 160.0}


def calibrate(repeats: int = 7) -> tuple[float, str]:
    """The median time (ms) of one forward and backward pass of the joint run's generator G (configs/quick_joint.yaml:
    a ResNet generator at 64 px, batch 1) on one thread, in the precision `auto` picks here; and that precision."""
    import torch  # torch is imported when a network runs: `python -m compute` answers without it

    cfg = typed_config.load(TrainConfig, ROOT / "configs/quick_joint.yaml", [])
    prec = precision.resolve(cfg.runtime.bf16, "cpu")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        torch.manual_seed(0)
        net = build_generator(cfg)
        fmt = torch.channels_last if cfg.runtime.channels_last else torch.contiguous_format
        net = net.to(memory_format=fmt)
        x = torch.randn(1, 3, cfg.data.crop_size, cfg.data.crop_size).contiguous(memory_format=fmt)
        times = []
        for i in range(repeats + 2):
            t0 = time.perf_counter()
            with precision.autocast(prec):
                y = net(x)
            y.float().square().mean().backward()
            if i >= 2:  # the first two build oneDNN's kernels
                times.append(time.perf_counter() - t0)
    finally:
        torch.set_num_threads(before)
    return 1000 * sorted(times)[len(times) // 2], prec.describe()


def _steps(config: str) -> int:
    return typed_config.load(TrainConfig, ROOT / config, []).optim.steps


def plan(runs: Path, judge_steps: int, pose_steps: int) -> None:
    ms, prec = calibrate()
    done = {name: (runs / path).exists() for name, path in (
        ("joint", "quick_joint/checkpoints/final.pt"), ("renderer", "quick_renderer/checkpoints/final.pt"),
        ("pose", "pose_estimator/estimator.pt"),
        ("judge", "judge/judge.pt"), ("report", "report/index.html"))}
    kept = [k for k, v in done.items() if v]
    scale = ms / REFERENCE["calibration_ms"]
    minutes = REFERENCE["demo_min"] * scale
    minutes += _steps("configs/quick_renderer.yaml") * RENDERER["step_s"] * ms / RENDERER["calibration_ms"] / 60
    print(f"make demo on {compute.cpu_name()}, {compute.available_cores()} cores; {prec}", file=sys.stderr)
    print(f"  lane 1 (one core): robot frames (1,200) and human demos (20 + 500 frames) -> J_D "
          f"({_steps('configs/quick_joint_decoder.yaml'):,} steps) -> the joint run "
          f"({_steps('configs/quick_joint.yaml'):,} steps) -> the renderer stage "
          f"({_steps('configs/quick_renderer.yaml'):,} steps) -> the 4 test demos converted", file=sys.stderr)
    print(f"  lane 2 (one core): the pose estimator's frames (17,435) -> its training ({pose_steps:,} "
          f"steps) -> the test demos converted; the judge's frames (4,000) -> its training ({judge_steps:,} steps)",
          file=sys.stderr)
    print("  then: the report (both routes, MediaPipe too), on every core", file=sys.stderr)
    if kept:
        print(f"  already finished, kept (delete {runs}/ to train again): {', '.join(kept)}", file=sys.stderr)
    if len(kept) < len(done):
        print(f"  about {minutes:.0f} min from nothing on this CPU, after the set-up: the calibration took {ms:.1f} ms "
              f"here against {REFERENCE['calibration_ms']:.1f} ms on the reference ({REFERENCE['cpu']}, "
              f"{REFERENCE['demo_min']:.0f} min before the renderer stage)", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m compute", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command")
    pl = sub.add_parser("plan", help="make demo's plan and its estimate on this CPU")
    pl.add_argument("--runs", type=Path, default=Path("runs"), help="make demo's RUNS folder")
    pl.add_argument("--judge-steps", type=int, default=3000, help="make demo's JUDGE_STEPS")
    pl.add_argument("--pose-steps", type=int, default=1500, help="make demo's POSE_STEPS")
    args = p.parse_args(argv)
    if args.command == "plan":
        plan(args.runs, args.judge_steps, args.pose_steps)
        return 0

    ms, prec = calibrate()
    print(f"{compute.cpu_name()}; {compute.available_cores()} cores for this process; threads "
          f"{compute.configure()}; {prec}; calibration {ms:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
