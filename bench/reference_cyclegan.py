"""The reference CycleGAN's own train.py beside ours, in one run (a script, not a test): prints a table, writes JSON.

    .venv/bin/python bench/reference_cyclegan.py --reference DIR [--python PY] [--iters 40] [--settings fp32,auto]
                                                [--out bench/results/reference_cyclegan.json]

DIR is a checkout of junyanz/pytorch-CycleGAN-and-pix2pix (not part of this project: its code stays its own), PY an
interpreter with what it imports (torch, torchvision, dominate, wandb; default: this one). Its train.py trains
`--model cycle_gan` at 128 px (its defaults otherwise: ResNet-9 generators, 70x70 PatchGANs, instance norm, batch 1,
LSGAN, an image pool of 50) on an unaligned set made here from make demo's frames (human frames as A, robot frames as
B; `--max_dataset_size` of them); its own per-iteration compute time (`time:` in its loss log: set_input and
optimize_parameters, per image) is read for every iteration after the first three. Then, in the same run and with the
same threads, bench/train_speed.py's `reference cyclegan` rows (the same networks and losses in our code, synthetic
inputs) in each setting. The ratio is the reference's median over ours: >1 is faster than the reference.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.compute import cpu_kind
from h2r.datasets.format import write_json_atomic
from h2r.datasets.robot_frames import RobotFrames
from h2r.datasets.sequences import open_sequences

from bench.machine import cpu_name

WARMUP = 3  # the reference's first iterations (oneDNN building its kernels) are left out of its median
TIME = re.compile(r"iters: (\d+), time: ([0-9.]+)")


def make_set(root: Path, count: int, robot: Path, human: Path) -> None:
    """root/trainA (human frames) and root/trainB (robot frames), `count` PNGs each, as the reference reads them."""
    (root / "trainA").mkdir(parents=True)
    (root / "trainB").mkdir()
    frames = [f for s in open_sequences(human, split="train", random_frames=True) for f in s.frames()]
    for k, i in enumerate(np.linspace(0, len(frames) - 1, count).round().astype(int)):
        Image.fromarray(frames[i]).save(root / "trainA" / f"{k:04d}.png")
    data = RobotFrames(robot, load_masks=False)
    for k, i in enumerate(np.linspace(0, len(data) - 1, count).round().astype(int)):
        Image.fromarray(data.rgb(int(i))).save(root / "trainB" / f"{k:04d}.png")


def reference_times(reference: Path, python: str, data: Path, iters: int) -> tuple[list[float], float]:
    """The reference train.py's per-iteration compute times (s) for `iters` iterations, and its wall time."""
    never = str(10 ** 9)
    cmd = [python, "train.py", "--dataroot", str(data), "--name", "speed", "--model", "cycle_gan",
           "--checkpoints_dir", str(data / "checkpoints"), "--load_size", "128", "--crop_size", "128",
           "--n_epochs", "1", "--n_epochs_decay", "0", "--max_dataset_size", str(iters), "--print_freq", "1",
           "--display_freq", never, "--update_html_freq", never, "--save_latest_freq", never,
           "--save_epoch_freq", never, "--num_threads", "0", "--no_html"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=reference, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode:
        sys.exit(f"the reference's train.py failed ({' '.join(cmd)}):\n{r.stderr[-3000:]}")
    times = [float(t) for _, t in TIME.findall(r.stdout)]
    if len(times) < WARMUP + 3:
        sys.exit(f"the reference's train.py printed {len(times)} iteration times, expected {iters}; its output:\n"
                 f"{r.stdout[-2000:]}")
    return times, wall


def ours(setting: str, iters: int) -> dict:
    cmd = [sys.executable, str(ROOT / "bench/train_speed.py"), "--one", "reference", "cyclegan", setting,
           "--iters", str(iters)]
    with tempfile.TemporaryDirectory() as cache:
        r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                           env={**os.environ, "TORCHINDUCTOR_CACHE_DIR": cache})
    if r.returncode:
        sys.exit(f"bench/train_speed.py {setting} failed:\n{r.stderr[-3000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reference", type=Path, required=True, help="a checkout of pytorch-CycleGAN-and-pix2pix")
    p.add_argument("--python", default=sys.executable, help="the interpreter that runs the reference's train.py")
    p.add_argument("--iters", type=int, default=40, help="the reference's iterations (and our steps: a quarter)")
    p.add_argument("--settings", default="fp32,auto", help="our rows (bench/train_speed.py's settings)")
    p.add_argument("--robot", type=Path, default=ROOT / "data/demo/robot")
    p.add_argument("--human", type=Path, default=ROOT / "data/demo/human")
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/reference_cyclegan.json")
    args = p.parse_args()
    if not (args.reference / "train.py").is_file():
        sys.exit(f"--reference: expected a checkout of pytorch-CycleGAN-and-pix2pix (its train.py), found none in "
                 f"{args.reference}")
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "h2r"
        make_set(data, args.iters, args.robot, args.human)
        print(f"the reference's train.py, {args.iters} iterations ...", file=sys.stderr)
        times, wall = reference_times(args.reference, args.python, data, args.iters)
    ref = float(np.median(times[WARMUP:]))
    rows = []
    for setting in args.settings.split(","):
        print(f"ours, {setting} ...", file=sys.stderr)
        r = ours(setting, max(5, args.iters // 4))
        rows.append({"setting": setting, "resolved": r.get("resolved"), "median_s": r["median_s"],
                     "x_reference": ref / r["median_s"]})
    kind = cpu_kind()
    print(f"\nThe reference CycleGAN's train.py against ours, 128 px, batch 1 (CPU: {cpu_name()}, {kind})\n")
    print("| code | setting | s / iteration | x the reference |\n|---|---|---|---|")
    print(f"| the reference's train.py | its own (fp32) | {ref:.3f} | 1.00 |")
    for r in rows:
        print(f"| ours (bench/train_speed.py) | {r['setting']} ({r['resolved']}) | {r['median_s']:.3f} | "
              f"{r['x_reference']:.2f} |")
    write_json_atomic(args.out, {"cpu": cpu_name(), "cpu_kind": kind, "reference": str(args.reference),
                                 "reference_iters": len(times), "reference_median_s": ref,
                                 "reference_times_s": times, "reference_wall_s": wall, "ours": rows})
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
