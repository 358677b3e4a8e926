"""The pose route: accuracy of every estimator and mapping on two demo sets, next to constant baselines, and speed.

    .venv/bin/python bench/pose_route.py --out bench/results/pose_route.json
    .venv/bin/python bench/pose_route.py --demos data/demo/human data/seed1/human --cae-seeds 5

Per demo set (default: the built-in test demos, and every demo of a second set rendered with seed 1, which it
renders when missing) and estimator (the synthetic one at the frames' own 128 px; MediaPipe at 128 px and with
frames upscaled to 512 px), the person-found rate and the palm's 2D and 3D errors; then, per mapping, the TCP
error of the post-processed trajectory (conversion's settings, with the video's clock kept, as in the report)
against the person's hand: median and 90th percentile in cm over all frames. The CycleAutoencoder is trained with
`--cae-seeds` seeds (one training is not a measurement) and reported as the mean and spread of the medians.
Baselines: one constant pose for every frame, the IK of the test demos' mean hand position (an oracle constant:
it knows the answer's mean). Speed: convert.py's pose route end to end without videos (decode, estimate, map,
post-process, collision check, write the trajectory) on the test demos, in frames per second.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion.postprocess import PostprocessConfig, postprocess
from h2r.datasets import camera_file as calibration
from h2r.datasets import format as fmt
from h2r.datasets.format import dataset_scene
from h2r.datasets.human_demos import load_truth
from h2r.datasets.sequences import open_sequences
from h2r.evaluation.metrics import tcp_error_cm
from h2r.pose.estimators import MediaPipeEstimator, SyntheticEstimator, keypoint_error_arrays
from h2r.pose.mapping import CycleAEMapping, fill_missing, retarget
from h2r.robot.ur_ik import follow_path
from h2r.sim.stage import RobotStage

from bench.machine import cpu_name


def trajectory(q: np.ndarray, fps: float, stage: RobotStage) -> np.ndarray:
    lo, hi = stage.task_limits
    traj = postprocess(q, fps, (lo, hi), stage.robot_limits, stage.max_velocity, stage.names,
                       PostprocessConfig(timing="flag"))
    return traj.q


def summary(errors: list[np.ndarray]) -> dict:
    e = np.concatenate(errors)
    return {"median_cm": float(np.median(e)), "p90_cm": float(np.percentile(e, 90)), "mean_cm": float(e.mean()),
            "frames": int(len(e))}


def evaluate_set(root: Path, split: str, estimators: dict, caes: list, stage: RobotStage) -> dict:
    calib = calibration.from_manifest(root)
    seqs = open_sequences(root, split=split, random_frames=False)
    truths = {s.name: load_truth(root, s.name) for s in seqs}
    fps = float(seqs[0].fps or 15.0)
    base, tcp = stage.base_pose(), stage.tcp_offset
    out = {"demos": len(seqs), "frames": int(sum(len(s) for s in seqs)), "rows": {}}
    hands = np.concatenate([t["hand_position"] for t in truths.values()])
    mean_hand = hands.mean(0)
    robot = stage.scene
    ik = follow_path(mean_hand[None], robot.base_pose_matrix(), robot.joint_space, robot.spec.gripper_length,
                     robot.in_collision)
    out["rows"]["constant: IK of the demos' mean hand (oracle)"] = summary(
        [tcp_error_cm(np.repeat(ik.joints, len(t["hand_position"]), 0), t["hand_position"], base, tcp)
         for t in truths.values()])
    out["rows"]["ground-truth keypoints, retarget (the mapping's floor)"] = summary(
        [tcp_error_cm(trajectory(retarget(t["keypoints_3d"], stage)[0], fps, stage), t["hand_position"], base,
                      tcp) for t in truths.values()])
    for est_name, est in estimators.items():
        t0 = time.perf_counter()
        lms = {s.name: est.estimate(s.frames(), calib) for s in seqs}
        est_s = time.perf_counter() - t0
        errs = [keypoint_error_arrays(lms[n], truths[n]) for n in lms]
        found = int(sum(lm.found.sum() for lm in lms.values()))
        hand3 = np.concatenate([e["hand_3d_cm"] for e in errs])
        hand2 = np.concatenate([e["hand_2d_px"] for e in errs])
        est_row = {"found": found, "frames": out["frames"], "found_share": found / out["frames"],
                   "hand_3d_cm_median": float(np.median(hand3)) if hand3.size else None,
                   "hand_3d_cm_p90": float(np.percentile(hand3, 90)) if hand3.size else None,
                   "hand_2d_px_median": float(np.median(hand2)) if hand2.size else None,
                   "hand_2d_px_p90": float(np.percentile(hand2, 90)) if hand2.size else None,
                   "estimator_fps": out["frames"] / est_s}
        worlds = {n: fill_missing(lm, n)[0] for n, lm in lms.items()}
        rt = summary([tcp_error_cm(trajectory(retarget(w, stage)[0], fps, stage), truths[n]["hand_position"],
                                   base, tcp) for n, w in worlds.items()])
        out["rows"][f"{est_name}, retarget"] = {**rt, "estimator": est_row}
        medians = []
        for cae in caes:
            s = summary([tcp_error_cm(trajectory(cae.map(w), fps, stage), truths[n]["hand_position"], base, tcp)
                         for n, w in worlds.items()])
            medians.append(s["median_cm"])
        if medians:
            out["rows"][f"{est_name}, cycleae"] = {"median_cm": float(np.mean(medians)),
                                                   "median_cm_std": float(np.std(medians)),
                                                   "median_cm_per_seed": medians, "estimator": est_row}
        print(f"  {root} {est_name}: found {found}/{out['frames']}, retarget median {rt['median_cm']:.1f} cm"
              + (f", cycleae {np.mean(medians):.1f} +- {np.std(medians):.1f} cm" if medians else ""),
              file=sys.stderr)
    return out


def speed(estimator_ckpt: Path, demos: Path) -> dict:
    """convert.py --route pose end to end (no videos) on the test demos, in a subprocess, as a user runs it."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, str(ROOT / "convert.py"), "--route", "pose", "--estimator", "synthetic",
               "--estimator-checkpoint", str(estimator_ckpt), "--input", str(demos), "--out", f"{tmp}/out",
               "--videos=false", "--quiet"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        index = json.loads((Path(tmp) / "out" / "index.json").read_text())
    frames = sum(s["frames"] for s in index["sequences"])
    work = sum(s["timings"]["total_s"] for s in index["sequences"])
    return {"frames": frames, "fps_in_conversion": frames / work, "fps_with_start_up": frames / wall,
            "start_up_and_conversion_s": wall, "conversion_s": work}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/pose_route.json")
    p.add_argument("--demos", type=Path, nargs="+", default=[ROOT / "data/demo/human", ROOT / "data/seed1/human"])
    p.add_argument("--estimator-checkpoint", type=Path, default=ROOT / "runs/pose_estimator/estimator.pt")
    p.add_argument("--cae-seeds", type=int, default=5)
    p.add_argument("--mediapipe-sizes", type=int, nargs="*", default=[128, 512])
    args = p.parse_args()
    second = ROOT / "data/seed1/human"
    if second in args.demos and not (second / fmt.MANIFEST).is_file():
        subprocess.run([sys.executable, "-m", "render", "human-demos", "--out", str(second), "--demos", "10",
                        "--random-frames", "0", "--size", "128", "--workers", "2", "--seed", "1", "--quiet"],
                       check=True, cwd=ROOT)
    estimators = {"synthetic (128 px)": SyntheticEstimator(args.estimator_checkpoint)}
    for side in args.mediapipe_sizes:
        estimators[f"mediapipe ({side} px)"] = MediaPipeEstimator(min_side=side)
    t0 = time.perf_counter()
    caes = [CycleAEMapping.train(seed=s) for s in range(args.cae_seeds)]
    cae_s = (time.perf_counter() - t0) / max(1, args.cae_seeds)
    results = {"cpu": cpu_name(), "estimator_checkpoint": str(args.estimator_checkpoint),
               "cycleae_seeds": args.cae_seeds, "cycleae_train_s_each": cae_s, "sets": {}}
    rcfg, _ = dataset_scene(args.demos[0])
    with RobotStage(rcfg) as stage:
        for root in args.demos:
            split = "test" if root == args.demos[0] else "all"
            results["sets"][f"{root.relative_to(ROOT) if root.is_relative_to(ROOT) else root} ({split})"] = \
                evaluate_set(root, split, estimators, caes, stage)
    results["speed"] = speed(args.estimator_checkpoint, args.demos[0])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fmt.write_json_atomic(args.out, results)
    print(f"CPU: {results['cpu']}")
    for name, s in results["sets"].items():
        print(f"\n{name}: {s['demos']} demos, {s['frames']} frames")
        print("| route | TCP error median (cm) | p90 (cm) | person found | palm 3D median (cm) | palm 2D median (px) |")
        print("|---|---|---|---|---|---|")
        for row, r in s["rows"].items():
            e = r.get("estimator", {})
            med = f"{r['median_cm']:.1f}" + (f" ± {r['median_cm_std']:.1f}" if "median_cm_std" in r else "")
            p90 = f"{r['p90_cm']:.1f}" if "p90_cm" in r else ""
            found = f"{e['found']}/{e['frames']}" if e else ""
            h3 = f"{e['hand_3d_cm_median']:.1f}" if e.get("hand_3d_cm_median") is not None else ""
            h2 = f"{e['hand_2d_px_median']:.2f}" if e.get("hand_2d_px_median") is not None else ""
            print(f"| {row} | {med} | {p90} | {found} | {h3} | {h2} |")
    sp = results["speed"]
    print(f"\nconvert.py --route pose --videos=false: {sp['frames']} frames, {sp['fps_in_conversion']:.0f} frames/s "
          f"in conversion ({sp['fps_with_start_up']:.0f} frames/s with the start-up); {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
