"""The body mapping (`--mapping body`, no camera) on both kinds of footage. Prints a table and writes JSON.

    .venv/bin/python bench/body_mapping.py [--out bench/results/body_mapping.json]

- Synthetic demos (the built-in test split and the seed-1 set; their ground truth): MediaPipe + body, and the
  synthetic estimator's keypoints through the same body mapping (its world keypoints are as rigid and metric), the
  gripper's TCP to the person's hand after removing each demo's mean offset (the motion's shape: what the mapping
  promises) and raw (where it puts the hand in the room: what it does not), median over frames; every collision flag.
- Real footage (Debian's opencv-doc samples: a street video of people walking, `vtest.avi`, 795 frames; clips made of
  the photographs in tests/data/people): of the frames with a person, the share flagged unreachable, clamped and
  colliding.
Each conversion is convert.py as a user runs it (--videos=false), kept under runs/bench/body/NAME.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.datasets.format import dataset_scene, write_json_atomic
from h2r.datasets.human_demos import load_truth
from h2r.datasets.video import write_video
from h2r.evaluation.metrics import tcp_error_cm
from h2r.robot.ur_ik import tcp_position
from h2r.sim.stage import COLLISION_FLAGS, RobotStage

from bench.machine import cpu_name

PY = sys.executable
SYNTHETIC = {"test": ("data/demo/human", "test"), "seed 1": ("data/bench/demos_seed1", "all"),
             # the built-in test demos again, rendered at 384 px (`render human-demos --size 384 --seed 0`): what
             # MediaPipe reads of the person at the resolution of a real camera's crop
             "test, 384 px": ("data/bench/hires_seed0", "test")}
VTEST = Path("/usr/share/doc/opencv-doc/examples/data/vtest.avi")
PHOTOS = {"basketball (2 photos, 12 frames)": ["basketball1.png", "basketball2.png"],
          "messi5 (1 photo, 12 frames)": ["messi5.jpg"]}


def convert(name: str, source: Path, runs: Path, *extra: str, estimator: str = "mediapipe") -> Path:
    out = runs / f"{estimator}_{name}".replace(" ", "_").replace("(", "").replace(")", "").replace(",", "")
    if not (out / "index.json").is_file():
        subprocess.run([PY, "convert.py", "--route", "pose", "--estimator", estimator, "--mapping", "body",
                        "--input", str(source), "--out", str(out), "--videos=false", "--quiet", *extra], check=True,
                       cwd=ROOT, stderr=subprocess.DEVNULL)
    return out


def trajectories(out: Path) -> list[dict]:
    return [json.loads((out / s["name"] / "trajectory.json").read_text())
            for s in json.loads((out / "index.json").read_text())["sequences"]]


def flag_shares(trajs: list[dict]) -> dict:
    found = np.concatenate([np.asarray(t["landmarks"]["found"], bool) for t in trajs])
    flags = [set(f) for t in trajs for f in t["frame_flags"]]
    with_person = [f for f, ok in zip(flags, found, strict=True) if ok]
    n = max(len(with_person), 1)
    return {"frames": len(flags), "with_person": len(with_person),
            "unreachable": sum("unreachable" in f for f in with_person) / n,
            "clamped": sum("clamped" in f for f in with_person) / n,
            "colliding": sum(bool(f & set(COLLISION_FLAGS.values())) for f in with_person) / n}


def synthetic(name: str, folder: str, split: str, runs: Path, estimator: str) -> dict:
    root = ROOT / folder
    out = convert(name, root, runs, "--split", split, estimator=estimator)
    shape, raw = [], []
    with RobotStage(dataset_scene(root)[0]) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
        trajs = trajectories(out)
        for t in trajs:
            q = np.asarray(t["joints_rad"])
            hand = load_truth(root, t["source"]["name"])["hand_position"]
            tcp = tcp_position(q, base, offset)
            shape.append(np.linalg.norm((tcp - tcp.mean(0)) - (hand - hand.mean(0)), axis=1) * 100)
            raw.append(tcp_error_cm(q, hand, base, offset))
    shape, raw = np.concatenate(shape), np.concatenate(raw)
    return {"set": name, "estimator": estimator, "demos": len(trajs), "shape_cm_median": float(np.median(shape)),
            "shape_cm_p90": float(np.percentile(shape, 90)), "raw_cm_median": float(np.median(raw)),
            **flag_shares(trajs)}


def real(runs: Path, tmp: Path) -> list[dict]:
    rows = []
    if VTEST.is_file():
        rows.append({"clip": "vtest.avi (people walking, 795 frames)", **flag_shares(
            trajectories(convert("vtest", VTEST, runs)))})
    for name, photos in PHOTOS.items():
        frames = [cv2.imread(str(ROOT / "tests/data/people" / p))[:, :, ::-1] for p in photos]
        clip = tmp / f"{photos[0].split('.')[0]}.mp4"
        write_video(clip, [frames[i % len(frames)] for i in range(12)], fps=15)
        rows.append({"clip": name, **flag_shares(trajectories(convert(name, clip, runs)))})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "bench/results/body_mapping.json")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs/bench/body")
    args = ap.parse_args()
    if not (ROOT / "data/bench/hires_seed0/dataset.json").is_file():
        subprocess.run([PY, "-m", "render", "human-demos", "--out", "data/bench/hires_seed0", "--demos", "10",
                        "--random-frames", "0", "--size", "384", "--workers", "2", "--quiet", "--reference=false",
                        "--seed", "0"], check=True, cwd=ROOT)
    for folder, _ in SYNTHETIC.values():
        if not (ROOT / folder / "dataset.json").is_file():
            raise SystemExit(f"{ROOT / folder}: missing; run make demo (and bench/replay.py for the seed-1 set)")
    syn = [synthetic(name, folder, split, args.runs, est) for est in ("mediapipe", "synthetic")
           for name, (folder, split) in SYNTHETIC.items()]
    with tempfile.TemporaryDirectory() as tmp:
        rl = real(args.runs, Path(tmp))
    print(f"\nthe body mapping (MediaPipe, no camera) on {cpu_name()}")
    print("| synthetic set | estimator | demos | shape error, median (p90) cm | raw error, median cm | unreachable | "
          "clamped | colliding |")
    print("|---|---|---|---|---|---|---|---|")
    for r in syn:
        print(f"| {r['set']} | {r['estimator']} | {r['demos']} | {r['shape_cm_median']:.1f} "
              f"({r['shape_cm_p90']:.1f}) | {r['raw_cm_median']:.1f} | {r['unreachable']:.1%} | {r['clamped']:.1%} | "
              f"{r['colliding']:.1%} |")
    print("| real clip | frames | with a person | unreachable | clamped | colliding |")
    print("|---|---|---|---|---|---|")
    for r in rl:
        print(f"| {r['clip']} | {r['frames']} | {r['with_person']} | {r['unreachable']:.1%} | {r['clamped']:.1%} | "
              f"{r['colliding']:.1%} |")
    write_json_atomic(args.out, {"machine": cpu_name(), "synthetic": syn, "real": rl})
    print(args.out)


if __name__ == "__main__":
    main()
