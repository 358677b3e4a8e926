"""`evaluate.py report`: load and check every input, evaluate each model, write the report folder atomically."""

from __future__ import annotations

import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from conversion.inference import Translator, check_robot
from conversion.outputs import atomic_folder
from conversion.robot import RobotStage, scene_config
from datasets import format as fmt
from evaluation import report as rep
from evaluation.artifacts import evaluate_model, load_demos, make_context, reference_floor
from evaluation.judge import Judge, train_judge
from translation.checkpoint import CheckpointError


@dataclass
class ReportOptions:
    split: str = "test"
    max_frames: int | None = None
    videos: int = 2  # demos per model with an embedded video
    grid_frames: int = 4
    judge: Path | None = None  # a judge checkpoint; trained (and saved there) when missing
    judge_steps: int = 1500
    device: str = "auto"
    progress: bool = True


def parse_models(specs: list[str]) -> list[tuple[str, Path]]:
    """NAME=PATH or PATH (named after its run folder: runs/NAME/checkpoints/final.pt -> NAME)."""
    out, seen = [], set()
    for spec in specs:
        name, sep, path = spec.partition("=")
        if not sep:
            p = Path(spec)
            name = p.parent.parent.name if p.parent.name == "checkpoints" else p.stem
            path = spec
        base, k = name, 2
        while name in seen:
            name, k = f"{base}_{k}", k + 1
        seen.add(name)
        out.append((name, Path(path)))
    return out


def check_same_robot(models: list[tuple[str, Translator]]) -> None:
    first_name, first = models[0]
    for name, m in models[1:]:
        a = (first.robot, first.joint_names if "joints" in first.ckpt else [])
        b = (m.robot, m.joint_names if "joints" in m.ckpt else [])
        if a != b:
            raise CheckpointError(
                f"{m.path}: model '{name}' is for the robot '{b[0]}' with joints {b[1]}, but '{first_name}' "
                f"({first.path}) is for '{a[0]}' with joints {a[1]}: one report compares models of one robot")


def run(specs: list[str], demos_path: Path, out: Path, opts: ReportOptions) -> Path:
    t0 = time.perf_counter()
    named = parse_models(specs)
    models = [(name, Translator.load(path, opts.device, need_joints=False, check=False)) for name, path in named]
    check_same_robot(models)
    check_robot(models[0][1].ckpt, models[0][1].path, None)
    demos, notes = load_demos(demos_path, opts.split, opts.max_frames)
    first = models[0][1]
    rcfg, scene_from = scene_config(first.ckpt)
    robot_dir = first.cfg.data.robot or None
    if opts.judge is not None and opts.judge.is_file():
        judge = Judge.load(opts.judge)
    else:
        if not robot_dir or not (Path(robot_dir) / fmt.MANIFEST).is_file():
            raise fmt.DatasetFormatError(f"training the judge needs the robot dataset the models were trained on "
                                         f"({robot_dir or 'none recorded'}); give --judge JUDGE.pt")
        judge = train_judge(Path(robot_dir), steps=opts.judge_steps, progress=opts.progress)
        if opts.judge is not None:
            judge.save(opts.judge)
    if "joints" in first.ckpt and judge.names != first.joint_names:
        raise CheckpointError(f"{opts.judge}: the judge reads joints {judge.names}, the models have "
                              f"{first.joint_names}")
    size = max(m.preprocess.crop_size for _, m in models)
    with RobotStage(rcfg) as stage:
        ctx = make_context(stage, judge, size, robot_dir, demos)
        entries = []
        for name, m in models:
            metrics, absent, results = evaluate_model(m, demos, ctx, notes, progress=opts.progress, label=name)
            entries.append({"name": name, "checkpoint": str(m.path), "mode": m.mode, "step": int(m.ckpt["step"]),
                            "metrics": metrics, "absent": absent, "results": results})
        reference, _ = reference_floor(demos, ctx)
    with atomic_folder(out) as tmp:
        pictures = {"plots": [], "grids": [], "videos": []}
        rep.plot_bars(tmp / "metrics.png", entries, reference)
        pictures["plots"].append(("metrics.png", "Key metrics across models (dashed: the reference renders)."))
        if rep.plot_trajectories(tmp / "trajectories.png", entries, 0, first.joint_names):
            pictures["plots"].append(("trajectories.png", f"Per-joint trajectories on {demos[0].name}: each "
                                      "model's J_E trajectory (solid) and the judge's reading of its G(x) (dotted), "
                                      "against the reference (black)."))
        if rep.plot_ee_error(tmp / "ee_error.png", entries):
            pictures["plots"].append(("ee_error.png", "End-effector error over time, demos one after another."))
        n0 = len(demos[0].frames)
        frames = sorted({int(round(v)) for v in np.linspace(0, n0 - 1, min(opts.grid_frames, n0))})
        (tmp / "videos").mkdir()
        for e in entries:
            src = f"grid_{rep.slug(e['name'])}.png"
            rep.image_grid(tmp / src, demos[0], e["results"][0], frames)
            pictures["grids"].append((src, f"{e['name']} on {demos[0].name}, frames {frames}: input | G(x) | "
                                      "J(x) | re-render | reference (as available)."))
            for d, r in list(zip(demos, e["results"], strict=True))[:opts.videos]:
                src = f"videos/{rep.slug(e['name'])}_{rep.slug(d.name)}.mp4"
                rep.demo_video(tmp / src, d, r)
                pictures["videos"].append((src, f"{e['name']} on {d.name}"))
        info = {"generated": f"h2r artifact report, {datetime.now(UTC).strftime('%Y-%m-%d')}",
                "demos": str(demos_path), "frames": int(sum(len(d.frames) for d in demos)),
                "demo_count": len(demos), "size": size,
                "judge": f"held-out joint RMSE {judge.info.get('held_out_joint_rmse_rad_mean', float('nan')):.3f} "
                         f"rad on robot renders ({judge.info.get('robot_dataset', '?')})",
                "notes": list(dict.fromkeys(notes.values())) + [f"scene for the re-renders: {scene_from}"]}
        rep.write_html(tmp / "index.html", "Artifact evaluation", entries, reference, info, pictures)
        rep.write_csv(tmp / "metrics.csv", entries, reference)
        fmt.write_json_atomic(tmp / "metrics.json", {
            "models": [{k: v for k, v in e.items() if k != "results"} for e in entries],
            "reference_renders": reference, "demos": [{"name": d.name, "frames": len(d.frames),
                                                       "ground_truth": d.truth is not None,
                                                       "reference_renders": d.reference is not None}
                                                      for d in demos],
            "judge": judge.info, "notes": notes, "image_size": size, "seconds": time.perf_counter() - t0,
            "metric_labels": {k: label for k, label, *_ in rep.METRICS}})
    return out / "index.html"
