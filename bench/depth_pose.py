"""The pose route with and without depth frames: TCP to hand on synthetic RGB-D demos. Prints a table, writes JSON.

    .venv/bin/python bench/depth_pose.py [--out bench/results/depth_pose.json] [--estimators synthetic mediapipe]

Demo sets rendered with `--depth=true` (rendered here when missing, as their commands below say): the built-in test
demos again (`render human-demos --demos 20 --random-frames 0 --seed 0`, its test split), a second set (`--seed 1
--demos 10`, every demo) at the built-in 128 px, and the test demos at 384 px (what MediaPipe reads of the person at
a real RGB-D camera's resolution: a RealSense's 640x480 crop around the person). Each conversion is convert.py as a
user runs it (`--route pose --videos=false --demo.see_object=false`, the route's own path; without depth `--depth
none`), kept under runs/bench/depth_pose/ (the synthetic estimator's per checkpoint: `checkpoint_key`). Scored against
the ground truth: the TCP of the trajectory to the person's hand (median and 90th percentile over frames, cm) and
the palm's pixel error (median, px of the set's own size; in 128-px pixels beside it). The synthetic estimator
reads 128 px frames only (its training camera).
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.datasets import format as fmt
from h2r.datasets.format import dataset_scene
from h2r.datasets.human_demos import load_truth, read_manifest
from h2r.evaluation.metrics import tcp_error_cm
from h2r.pose.estimators import Landmarks, keypoint_error_arrays
from h2r.sim.stage import RobotStage

from bench.body_mapping import trajectories
from bench.machine import cpu_name

PY = sys.executable
# name: (folder, split, render arguments)
SETS = {"test": ("data/bench/depth_seed0", "test", ["--demos", "20", "--seed", "0", "--size", "128"]),
        "seed 1": ("data/bench/depth_seed1", "all", ["--demos", "10", "--seed", "1", "--size", "128"]),
        "test, 384 px": ("data/bench/depth384_seed0", "test", ["--demos", "20", "--seed", "0", "--size", "384"])}


def render(folder: Path, args: list[str]) -> None:
    if not (folder / fmt.MANIFEST).is_file():
        subprocess.run([PY, "-m", "render", "human-demos", "--out", str(folder), "--random-frames", "0",
                        "--reference=false", "--depth=true", "--workers", "2", "--quiet", *args], check=True, cwd=ROOT)


def probe_set(name: str, sets: dict = SETS) -> tuple[Path, str]:
    """A probe's demos (`--set`): "train", the train split of the "test" set's folder (what the route's values are
    chosen on), or one of `sets` as it is scored; rendered when missing. Returns (folder, split)."""
    folder, split, render_args = sets["test" if name == "train" else name]
    render(ROOT / folder, render_args)
    return ROOT / folder, "train" if name == "train" else split


def convert(folder: Path, split: str, estimator: str, depth: bool, out: Path, checkpoint: Path) -> Path:
    if not (out / "index.json").is_file():
        extra = ["--estimator-checkpoint", str(checkpoint)] if estimator == "synthetic" else []
        subprocess.run([PY, "convert.py", "--route", "pose", "--estimator", estimator, *extra, "--input", str(folder),
                        "--split", split, "--out", str(out), "--videos=false", "--quiet", "--demo.see_object=false",
                        *([] if depth else ["--depth", "none"])], check=True, cwd=ROOT, stderr=subprocess.DEVNULL)
    return out


def checkpoint_key(path: Path) -> str:
    """The folder the synthetic estimator's conversions are kept in: its checkpoint's folder name and a digest of its
    resolved path and modification time, so that another checkpoint, or the same one trained again, converts anew."""
    p = path.resolve()
    digest = hashlib.sha1(f"{p}:{p.stat().st_mtime_ns}".encode()).hexdigest()[:10]
    return f"{p.parent.name}-{digest}"


def score(folder: Path, out: Path, size: int) -> dict:
    tcp, px, from_depth = [], [], []
    with RobotStage(dataset_scene(folder)[0]) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
        for t in trajectories(out):
            truth = load_truth(folder, t["source"]["name"])
            tcp.append(tcp_error_cm(np.asarray(t["joints_rad"]), truth["hand_position"], base, offset))
            lm = t["landmarks"]
            px.append(keypoint_error_arrays(Landmarks(np.asarray(lm["uv"], float), np.asarray(lm["world"], float),
                                                      np.asarray(lm["score"], float), np.asarray(lm["found"], bool),
                                                      lm["estimator"]), truth)["hand_2d_px"])
            from_depth.append(float(t["depth"].get("right_hand_frames_from_depth", 0.0)))
    tcp, px = np.concatenate(tcp), np.concatenate(px)
    return {"tcp_cm_median": float(np.median(tcp)), "tcp_cm_p90": float(np.percentile(tcp, 90)),
            "palm_px_median": float(np.median(px)), "palm_px128_median": float(np.median(px)) * 128 / size,
            "frames": int(len(tcp)), "found": int(len(px)), "hand_from_depth": float(np.mean(from_depth))}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/depth_pose.json")
    p.add_argument("--estimators", nargs="+", default=["synthetic", "mediapipe"], choices=["synthetic", "mediapipe"])
    p.add_argument("--estimator-checkpoint", type=Path, default=ROOT / "runs/pose_estimator/estimator.pt",
                   help="the synthetic estimator (make demo's)")
    p.add_argument("--sets", nargs="+", default=list(SETS), choices=list(SETS))
    args = p.parse_args()
    if "synthetic" in args.estimators and not args.estimator_checkpoint.is_file():
        p.error(f"--estimator-checkpoint: expected the synthetic estimator (make demo trains it), found no file "
                f"{args.estimator_checkpoint}")
    rows = []
    for name in args.sets:
        folder, split, render_args = SETS[name]
        folder = ROOT / folder
        render(folder, render_args)
        size = int(read_manifest(folder)["image_size"][0])
        for est in args.estimators:
            if est == "synthetic" and size != 128:
                continue
            for depth in (False, True):
                tag = f"{est}_{folder.name}_{'depth' if depth else 'rgb'}"
                model = checkpoint_key(args.estimator_checkpoint) if est == "synthetic" else "mediapipe"
                out = convert(folder, split, est, depth, ROOT / "runs/bench/depth_pose" / model / tag,
                              args.estimator_checkpoint)
                rows.append({"set": name, "estimator": est, "depth": depth, **score(folder, out, size)})
                r = rows[-1]
                print(f"  {name} {est} {'with' if depth else 'without'} depth: {r['tcp_cm_median']:.1f} cm",
                      file=sys.stderr)
    fmt.write_json_atomic(args.out, {"cpu": cpu_name(), "rows": rows})
    print("| set | estimator | depth | TCP to hand, median (p90), cm | palm px, median (in 128 px) | found | "
          "hand from depth |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['set']} | {r['estimator']} | {'yes' if r['depth'] else 'no'} | {r['tcp_cm_median']:.1f} "
              f"({r['tcp_cm_p90']:.1f}) | {r['palm_px_median']:.1f} ({r['palm_px128_median']:.1f}) | "
              f"{r['found']}/{r['frames']} | {r['hand_from_depth']:.0%} |")
    print(f"{args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
