"""`evaluate.py report`: load and check every input, evaluate each model, write the report folder atomically."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from h2r.checkpoints import CheckpointError
from h2r.conversion.inference import Translator, check_robot
from h2r.conversion.outputs import atomic_folder
from h2r.conversion.robot import scene_config
from h2r.conversion.routes import RouteSpec, build, camera_for, parse_report_route
from h2r.datasets import format as fmt
from h2r.datasets.format import dataset_scene
from h2r.datasets.transforms import MEDIAN_MIN_FRAMES
from h2r.evaluation import report as rep
from h2r.evaluation.artifacts import evaluate_model, evaluate_route, load_demos, make_context, reference_floor
from h2r.evaluation.judge import Judge, train_judge
from h2r.sim.stage import RobotStage
from h2r.typed_config import ConfigError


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
    routes: tuple[str, ...] = ()  # pose routes, each [NAME=]pose:ESTIMATOR:MAPPING (parse_routes)
    estimator_checkpoint: Path | None = None  # the synthetic pose estimator
    cycleae_checkpoint: Path | None = None  # the CycleAutoencoder of `pose:*:cycleae` (default: the built-in one)
    camera: Path | None = None  # camera file for the pose routes (default: the demos dataset's manifest)
    # The empty scene a silhouette J_E reads against: None (the render stored in its checkpoint), "median" (each
    # demo's own, `datasets.transforms.median_background`, as `convert.py --background median`) or an image file.
    background: str | None = None

    def __post_init__(self) -> None:
        if self.max_frames is not None and self.max_frames < 1:
            raise ConfigError(f"--max-frames: expected a number of frames of at least 1 (leave it out for all of "
                              f"them), found {self.max_frames}")
        for key, least in (("videos", 0), ("grid_frames", 1), ("judge_steps", 1)):
            if getattr(self, key) < least:
                raise ConfigError(f"--{key.replace('_', '-')}: expected a whole number of at least {least}, found "
                                  f"{getattr(self, key)}")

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


def parse_routes(specs: list[str] | tuple[str, ...], taken: set[str], opts: ReportOptions | None = None
                 ) -> list[tuple[str, RouteSpec]]:
    """[NAME=]pose:ESTIMATOR:MAPPING -> (name, the route's RouteSpec, as convert.py would build it with the report's
    estimator checkpoint, CycleAutoencoder and camera); the name defaults to pose_ESTIMATOR_MAPPING."""
    opts = opts or ReportOptions()
    out = []
    for text in specs:
        name, spec = parse_report_route(text)
        spec = replace(spec, estimator_checkpoint=opts.estimator_checkpoint, camera=opts.camera, device=opts.device,
                       checkpoint=opts.cycleae_checkpoint if spec.mapping == "cycleae" else None).resolved()
        base = name or f"pose_{spec.estimator}_{spec.mapping}"
        name, k = base, 2
        while name in taken:
            name, k = f"{base}_{k}", k + 1
        taken.add(name)
        out.append((name, spec))
    return out


def check_same_robot(models: list[tuple[str, Translator]]) -> None:
    first_name, first = models[0]
    for name, m in models[1:]:
        a = (first.robot, first.joint_names if "joints" in first.ckpt else [])
        b = (m.robot, m.ckpt.joint_names)
        if a != b:
            raise CheckpointError(
                f"{m.path}: model '{name}' is for the robot '{b[0]}' with joints {b[1]}, but '{first_name}' "
                f"({first.path}) is for '{a[0]}' with joints {a[1]}: one report compares models of one robot")


def run(specs: list[str], demos_path: Path, out: Path, opts: ReportOptions) -> Path:
    t0 = time.perf_counter()
    named = parse_models(specs)
    routes = parse_routes(opts.routes, {n for n, _ in named}, opts)
    if not named and not routes:
        raise ConfigError("give --checkpoints, --routes or both: there is nothing to compare")
    models = [(name, Translator.load(path, opts.device, need_joints=False, check=False)) for name, path in named]
    if models:
        check_same_robot(models)
        check_robot(models[0][1].ckpt, models[0][1].path, None)
    demos, notes = load_demos(demos_path, opts.split, opts.max_frames)
    median = _use_background(models, demos, opts.background, notes)
    first = models[0][1] if models else None
    if first is not None:
        rcfg, scene_from = scene_config(first.ckpt)
    else:
        rcfg, scene_from = dataset_scene(demos_path)
    robot_dir = (first.cfg.data.robot or None) if first is not None else None
    if routes:  # the pose routes' camera, refused before any model is scored
        camera_for(routes[0][1], demos_path)
    if opts.judge is not None and opts.judge.is_file():
        judge = Judge.load(opts.judge)
    elif not models:  # the pose routes draw no robot image: nothing for a judge to read
        judge = None
        notes["judge"] = "no judge: the pose routes draw no robot image G(x) for it to read"
    else:
        if not robot_dir or not (Path(robot_dir) / fmt.MANIFEST).is_file():
            raise fmt.DatasetFormatError(f"training the judge needs the robot dataset the models were trained on "
                                         f"({robot_dir or 'none recorded'}); give --judge JUDGE.pt")
        judge = train_judge(Path(robot_dir), steps=opts.judge_steps, progress=opts.progress)
        if opts.judge is not None:
            judge.save(opts.judge)
    if judge is not None and first is not None and "joints" in first.ckpt and judge.names != first.joint_names:
        raise CheckpointError(f"{opts.judge}: the judge reads joints {judge.names}, the models have "
                              f"{first.joint_names}")
    size = max((m.preprocess.crop_size for _, m in models), default=64)
    with RobotStage(rcfg) as stage:
        built = [(name, build(spec, demos_path, stage=stage, quiet=True).route) for name, spec in routes]
        for name, spec in routes:
            if spec.mapping == "body":  # its centimetres to the hand measure a shape fitted elsewhere
                notes[f"body {name}"] = (f"{name}: the body mapping gives the motion's shape in the robot's workspace, "
                                         "not the hand's place in the room; its TCP-to-hand error is not a miss of "
                                         "the hand's place")
        ctx = make_context(stage, judge, size, robot_dir, demos)
        entries = []
        for name, m in models:
            metrics, absent, results = evaluate_model(m, demos, ctx, notes, progress=opts.progress, label=name,
                                                      median_background=median and m.silhouette is not None)
            entries.append({"name": name, "checkpoint": str(m.path), "mode": m.mode, "step": m.ckpt.step,
                            "empty_scene": _empty_scene(m, median),
                            "metrics": metrics, "absent": absent, "results": results})
            if entries[-1]["empty_scene"]:
                notes[f"empty scene {name}"] = f"{name}'s J_E read silhouettes against {entries[-1]['empty_scene']}"
        for name, route in built:
            metrics, absent, results = evaluate_route(route, demos, ctx, notes, progress=opts.progress, label=name)
            identity = route.identity()
            entries.append({"name": name, "checkpoint": identity.get("estimator_checkpoint", "(in the package)"),
                            "mode": route.name, "step": 0, "route": identity, "metrics": metrics,
                            "absent": absent, "results": results})
        reference, _ = reference_floor(demos, ctx)
    with atomic_folder(out) as tmp:
        pictures = {"plots": [], "grids": [], "videos": []}
        rep.plot_bars(tmp / "metrics.png", entries, reference)
        pictures["plots"].append(("metrics.png", "Key metrics across models (dashed: the reference renders)."))
        if rep.plot_trajectories(tmp / "trajectories.png", entries, 0, stage.names):
            pictures["plots"].append(("trajectories.png", f"Per-joint trajectories on {demos[0].name}: each "
                                      "model's trajectory (solid: J_E's, or the pose route's) and the judge's "
                                      "reading of its G(x) (dotted), against the reference (black)."))
        if rep.plot_ee_error(tmp / "ee_error.png", entries):
            pictures["plots"].append(("ee_error.png", "End-effector error over time, demos one after another."))
        n0 = len(demos[0].frames)
        frames = sorted({int(round(v)) for v in np.linspace(0, n0 - 1, min(opts.grid_frames, n0))})
        (tmp / "videos").mkdir()
        demo_stems = rep.unique_slugs([d.name for d in demos])  # "a b" and "a_b" get files of their own
        for e, stem in zip(entries, rep.unique_slugs([e["name"] for e in entries]), strict=True):
            src = f"grid_{stem}.png"
            rep.image_grid(tmp / src, demos[0], e["results"][0], frames)
            pictures["grids"].append((src, f"{e['name']} on {demos[0].name}, frames {frames}: input (with the "
                                      "pose route's landmarks) | G(x) | J(x) | re-render | reference (as "
                                      "available)."))
            for d, r, d_stem in list(zip(demos, e["results"], demo_stems, strict=True))[:opts.videos]:
                src = f"videos/{stem}_{d_stem}.mp4"
                rep.demo_video(tmp / src, d, r)
                pictures["videos"].append((src, rep.video_caption(e["name"], d.name, r.figures)))
                replay = f"videos/{stem}_{d_stem}_replay.mp4"
                if rep.replay_video(tmp / replay, d, r):
                    outcome = "the task done" if r.replay["success"] else f"failed: {r.replay['why']}"
                    pictures["videos"].append((replay, f"{e['name']} on {d.name}: the physics replay (the UR10 "
                                               f"executing the demonstration, the block free, gravity on): {outcome}"))
        info = {"generated": f"h2r artifact report, {datetime.now(UTC).strftime('%Y-%m-%d')}",
                "demos": str(demos_path), "frames": int(sum(len(d.frames) for d in demos)),
                "demo_count": len(demos), "size": size,
                "judge": (f"held-out joint RMSE {judge.info.get('held_out_joint_rmse_rad_mean', float('nan')):.3f} "
                          f"rad on robot renders ({judge.info.get('robot_dataset', '?')})") if judge is not None
                else "none (the pose routes draw no robot image)",
                "notes": list(dict.fromkeys(notes.values())) + [f"scene for the re-renders: {scene_from}"]}
        rep.write_html(tmp / "index.html", "Artifact evaluation", entries, reference, info, pictures)
        rep.write_csv(tmp / "metrics.csv", entries, reference)
        fmt.write_json_atomic(tmp / "metrics.json", {
            "models": [{k: v for k, v in e.items() if k != "results"} for e in entries],
            "reference_renders": reference, "demos": [{"name": d.name, "frames": len(d.frames),
                                                       "ground_truth": d.truth is not None,
                                                       "reference_renders": d.reference is not None}
                                                      for d in demos],
            "judge": judge.info if judge is not None else None, "notes": notes, "image_size": size,
            "seconds": time.perf_counter() - t0,
            "metric_labels": {k: label for k, label, *_ in rep.METRICS}})
    return out / "index.html"


def _use_background(models: list[tuple[str, Translator]], demos: list, background: str | None,
                    notes: dict) -> bool:
    """Give the models whose J_E reads silhouettes `background` (ReportOptions.background); True for "median",
    which `evaluate_model` estimates per demo. Refused before anything is scored: a background and no such model,
    and "median" for a demo too short to estimate it."""
    if background is None:
        return False
    readers = [m for _, m in models if m.silhouette is not None]
    if not readers:
        raise ConfigError(f"--background {background}: a background is for a J_E that reads silhouettes, and no "
                          "checkpoint given has one (model.encoder_input: silhouette)")
    for name, m in models:
        if m.silhouette is None:
            notes[f"background {name}"] = f"--background does not apply to {name}: its J_E reads the frames"
    if background != "median":
        for m in readers:
            m.use_background(Path(background))
        return False
    short = [d for d in demos if len(d.frames) < MEDIAN_MIN_FRAMES]
    if short:
        raise ConfigError(f"{short[0].name}: --background median estimates each demo's empty scene from its frames "
                          f"and needs at least {MEDIAN_MIN_FRAMES}, found {len(short[0].frames)}; give an image of "
                          "the empty scene instead (--background FILE)")
    return True


def _empty_scene(m: Translator, median: bool) -> str | None:
    """What a model's silhouettes were computed against, for the report (None: its J_E reads the frames)."""
    if m.silhouette is None:
        return None
    return "the median of each demo's frames" if median else m.empty_scene



