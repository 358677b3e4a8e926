"""Evaluation commands.

    python evaluate.py cycleae --out DIR [--repeats 40] [--epochs 200] [--data PAIRS.npz|.csv] [--noise 0.1]
                               [--pairs 788] [--demos data/demo/human] [--save-model CAE.pt]

`cycleae` runs the CycleAutoencoder paper's protocol (pose_mapping/protocol.py): accuracy and robustness
over five test sizes with `--repeats` repeats each, for the CycleAutoencoder, ReDa and Direct, and writes
DIR/tables.md (the paper's Tables I and II, and the convergence epochs), DIR/results.json and DIR/loss_curves.png.
With `--demos` (a folder from `python -m render human-demos`), a CycleAutoencoder trained on all pairs maps the
test demos' keypoints to UR10 trajectories, scored with the trajectory metrics (DIR/demo_trajectories.json, .png);
`--save-model` saves that model for the pose route (`convert.py --route pose --mapping cycleae --checkpoint`).

    python evaluate.py report --checkpoints A.pt [NAME=B.pt ...] --demos data/demo/human --out reports/artifacts
                              [--judge runs/judge/judge.pt] [--split test|train|all] [--max-frames N]
    python evaluate.py report --checkpoints A.pt --routes pose:synthetic:retarget pose:mediapipe:retarget \
                              --demos data/demo/human --judge runs/judge/judge.pt --out reports/both_routes
    python evaluate.py judge --robot data/demo/judge --held-out data/demo/robot --out runs/judge/judge.pt

`report` compares translation models (any mode but joint_decoder) and pose routes (`--routes`, pose/) on held-out
demos and writes a folder that
opens in a browser (index.html, metrics.json, metrics.csv, plots, image grids, videos); see evaluation/artifacts.py
for the metrics. `judge` trains the joint regressor that reads joints off G(x) (evaluation/judge.py); `report`
trains one when --judge names no file yet, and saves it there.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from h2r.checkpoints import CheckpointError
from h2r.datasets import format as fmt
from h2r.datasets.format import DatasetFormatError, dataset_scene, save_figure_atomic, write_text_atomic
from h2r.datasets.human_demos import load_truth, read_manifest
from h2r.datasets.output_lock import OutputLocked, output_lock
from h2r.datasets.video import VideoError
from h2r.evaluation.judge import train_judge
from h2r.evaluation.metrics import trajectory_metrics
from h2r.evaluation.run_report import ReportOptions, run
from h2r.pose.mapping import CycleAEMapping
from h2r.pose_mapping.pairs import load_pairs
from h2r.pose_mapping.protocol import ProtocolError, TrainSettings, run_protocol
from h2r.pose_mapping.tables import plot_curves, results_json, tables_markdown
from h2r.render.pose_pairs import make_paired_dataset
from h2r.robot.assets import ROBOTS
from h2r.robot.joint_space import JointSpace
from h2r.sim.camera import workspace_crop
from h2r.sim.config import RenderConfig
from h2r.typed_config import from_dict

from h2r import compute


def cycleae_on_demos(model, data, demos_dir: Path) -> dict:
    """Map each test demo's keypoints to joints with `model` (a CycleAEMapping trained on all pairs of `data`);
    score them."""

    manifest = read_manifest(demos_dir)
    if manifest["robot"] != "ur10" or data.robot.shape[1] != 24:
        raise ValueError(f"{demos_dir}: the demos are for '{manifest['robot']}' and the pairs map to "
                         f"{data.robot.shape[1]} robot values; the demo route needs UR10 pairs (24 values)")
    cfg = from_dict(RenderConfig, manifest["config"])
    space = JointSpace(tuple(manifest["joints"]["names"]), tuple(manifest["joints"]["lower"]),
                       tuple(manifest["joints"]["upper"]))
    base = np.eye(4)
    base[:3, 3] = cfg.robot.base_position
    out = {}
    for name in manifest["splits"]["test"] or [d["name"] for d in manifest["demos"]]:
        truth = load_truth(demos_dir, name)
        q = model.map(truth["keypoints_3d"])
        out[name] = {"metrics": trajectory_metrics(q, truth["hand_position"], truth["robot_joints_rad"], space, base,
                                                   ROBOTS["ur10"].gripper_length, manifest["fps"]),
                     "joints": q, "reference": truth["robot_joints_rad"], "names": list(space.names)}
    return out


def plot_demo_trajectories(demos: dict, path: Path) -> None:
    import matplotlib  # plots only: matplotlib is slow to import, and only the pictures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # plots only

    name, d = next(iter(demos.items()))
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
    for j, ax in enumerate(axes.flat):
        ax.plot(np.degrees(d["reference"][:, j]), "k-", label="reference")
        ax.plot(np.degrees(d["joints"][:, j]), "tab:blue", label="CycleAutoencoder")
        ax.set_title(d["names"][j], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_ylabel("degrees")
    fig.suptitle(f"{name}: UR10 joints from the person's keypoints")
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=110)
    plt.close(fig)


def cmd_cycleae(args) -> int:
    start = time.perf_counter()
    data = load_pairs(args.data) if args.data else make_paired_dataset(args.pairs, args.noise, args.seed)
    settings = TrainSettings(epochs=args.epochs)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    results = run_protocol(data, args.repeats, settings, args.seed, progress=not args.quiet, workers=args.workers)
    tables = tables_markdown(results, data, args.repeats)
    report = {"source": data.source, "pairs": len(data), "repeats": args.repeats, "epochs": args.epochs,
              "seconds": time.perf_counter() - start, "results": results_json(results)}
    # One CycleAutoencoder on all pairs, for the demos and for the pose route (convert.py --mapping cycleae).
    model = CycleAEMapping.fit(data, args.seed, args.epochs) if args.demos or args.save_model else None
    if args.save_model:
        model.save(args.save_model)
        print(f"saved the CycleAutoencoder trained on all {len(data)} pairs: {args.save_model}")
    if args.demos:
        demos = cycleae_on_demos(model, data, args.demos)
        report["demos"] = {k: v["metrics"] for k, v in demos.items()}
        mean = {k: float(np.mean([v["metrics"][k] for v in demos.values()])) for k in next(iter(demos.values()))[
            "metrics"]}
        report["demos_mean"] = mean
        tables += ("\n## Pipeline: the test demos' keypoints -> UR10 trajectories (CycleAutoencoder on all pairs)\n\n"
                   "| demos | EE error cm (mean / median / p90) | joint RMSE rad (wrapped) | within limits |\n"
                   "|---|---|---|---|\n"
                   f"| {len(demos)} | {mean['ee_error_cm']:.1f} / {mean['ee_error_cm_median']:.1f} / "
                   f"{mean['ee_error_cm_p90']:.1f} | {mean['joint_rmse_rad']:.3f} | {mean['within_limits']:.2f} |\n")
        plot_demo_trajectories(demos, out / "demo_trajectories.png")
    plot_curves(results, out / "loss_curves.png")
    write_text_atomic(out / "tables.md", tables)
    write_text_atomic(out / "results.json", json.dumps(report, indent=2) + "\n")
    print(tables)
    print(f"wrote {out / 'tables.md'}, {out / 'results.json'}, {out / 'loss_curves.png'} "
          f"in {time.perf_counter() - start:.0f} s")
    return 0


def cmd_report(args) -> int:
    opts = ReportOptions(split=args.split, max_frames=args.max_frames, videos=args.videos, judge=args.judge,
                         judge_steps=args.judge_steps, device=args.device, progress=not args.quiet,
                         routes=tuple(args.routes), estimator_checkpoint=args.estimator_checkpoint,
                         cycleae_checkpoint=args.cycleae_checkpoint, camera=args.camera,
                         background=args.background)
    start = time.perf_counter()
    index = run(args.checkpoints, args.demos, args.out, opts)
    print(f"report written in {time.perf_counter() - start:.0f} s", file=sys.stderr)
    print(index)
    return 0


def cmd_judge(args) -> int:
    box = None
    if args.workspace_crop:

        box = workspace_crop(dataset_scene(args.robot)[0])
    judge = train_judge(args.robot, args.held_out, steps=args.steps, progress=not args.quiet, box=box,
                        bf16={"auto": "auto", "bf16": True, "fp32": False}[args.precision])
    judge.save(args.out)
    print(f"judge: held-out joint RMSE {judge.info['held_out_joint_rmse_rad_mean']:.3f} rad "
          f"({judge.info['held_out_frames']} frames of held-out episodes), {judge.info['train_s']:.0f} s",
          file=sys.stderr)
    print(args.out)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python evaluate.py", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("cycleae", help="the CycleAutoencoder / ReDa / Direct protocol (accuracy, robustness, "
                                       "efficiency)")
    c.add_argument("--out", type=Path, required=True, help="folder for tables.md, results.json and plots")
    c.add_argument("--repeats", type=int, default=40, help="repeats per test size and criterion (the paper: 40)")
    c.add_argument("--epochs", type=int, default=200)
    c.add_argument("--data", type=Path, default=None, help="paired data of your own (.npz or .csv)")
    c.add_argument("--pairs", type=int, default=788, help="size of the built-in paired set (the paper: 788)")
    c.add_argument("--noise", type=float, default=0.0, help="Kinect-like keypoint noise, metres (e.g. 0.1)")
    c.add_argument("--demos", type=Path, default=None, help="human demos to convert with the trained model")
    c.add_argument("--save-model", type=Path, default=None,
                   help="save a CycleAutoencoder trained on all pairs (for convert.py --route pose --mapping cycleae)")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="processes training settings in parallel (results do not depend on it)")
    c.add_argument("--quiet", action="store_true")
    r = sub.add_parser("report", help="artifact evaluation of translation models on held-out demos (HTML)")
    r.add_argument("--checkpoints", nargs="+", default=[], help="checkpoints, each PATH or NAME=PATH")
    r.add_argument("--routes", nargs="+", default=[],
                   help="pose routes, each [NAME=]pose:ESTIMATOR:MAPPING (ESTIMATOR synthetic|mediapipe, MAPPING "
                   "retarget|cycleae), scored beside the checkpoints")
    r.add_argument("--estimator-checkpoint", type=Path, default=Path("runs/pose_estimator/estimator.pt"),
                   help="the synthetic pose estimator (python -m pose train)")
    r.add_argument("--cycleae-checkpoint", type=Path, default=None,
                   help="CycleAutoencoder for pose:*:cycleae (default: the built-in one, trained and cached)")
    r.add_argument("--camera", type=Path, default=None, help="camera file for the pose routes (default: the "
                   "demos dataset's manifest)")
    r.add_argument("--demos", type=Path, required=True, help="a human-demos dataset, or videos / frame folders")
    r.add_argument("--out", type=Path, required=True, help="report folder (replaced when the new one is whole)")
    r.add_argument("--split", default="test", choices=["test", "train", "all"])
    r.add_argument("--background", default=None, metavar="median|FILE",
                   help="the empty scene a silhouette J_E reads against, as in convert.py: 'median' estimates each "
                   "demo's own from its frames, FILE is an image of it (default: the render in the checkpoint)")
    r.add_argument("--max-frames", type=int, default=None, help="evaluate at most this many frames in all")
    r.add_argument("--videos", type=int, default=2, help="demos per model with an embedded video")
    r.add_argument("--judge", type=Path, default=None, help="judge checkpoint (trained and saved here if missing)")
    r.add_argument("--judge-steps", type=int, default=1500)
    r.add_argument("--device", default="auto")
    r.add_argument("--quiet", action="store_true")
    j = sub.add_parser("judge", help="train the judge: a joint regressor on robot renders")
    j.add_argument("--robot", type=Path, required=True, help="a joint-labelled robot dataset")
    j.add_argument("--out", type=Path, required=True, help="where to write the judge checkpoint (.pt)")
    j.add_argument("--held-out", type=Path, default=None,
                   help="another robot dataset of the same scene to score it on (default: every 5th episode)")
    j.add_argument("--steps", type=int, default=1500)
    j.add_argument("--precision", default="auto", choices=["auto", "bf16", "fp32"],
                   help="auto: bf16 where this CPU runs it natively (AMX, AVX512-BF16), else fp32")
    j.add_argument("--workspace-crop", action="store_true",
                   help="read the fixed box around the table workspace (sim.camera.workspace_crop) of full frames")
    j.add_argument("--quiet", action="store_true")
    args = parser.parse_args(argv)

    compute.configure()  # torch's threads: H2R_THREADS, else the cores this process may use

    try:
        # One writer per output, and a folder that cannot be written is refused before any work.
        out = args.out
        if args.command == "judge":  # a file: refused before training when a folder is in its place
            fmt.check_output_file(out, "--out")
        else:
            fmt.check_writable(out)
        if args.command == "cycleae" and args.save_model is not None:
            fmt.check_output_file(args.save_model, "--save-model")
        with output_lock(out, f"evaluate.py {args.command}"):
            if args.command == "report":
                return cmd_report(args)
            if args.command == "judge":
                return cmd_judge(args)
            return cmd_cycleae(args)
    except (DatasetFormatError, ProtocolError, CheckpointError, VideoError, ValueError, OutputLocked,
            PermissionError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not fmt.out_of_space(exc):
            raise
        print(f"error: {fmt.no_space_message(args.out, exc=exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
