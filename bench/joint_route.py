"""The joint route's accuracy and its robot frames, trained and scored on this machine: the joint-route bench table.

    .venv/bin/python bench/joint_route.py --row quick=runs/quick_joint/checkpoints/final.pt \
        --row bench=configs/bench_joint.yaml [--seeds 0,1,2] [--runs runs/bench] [--out bench/results/joint_route.json]

A row is NAME=CONFIG.yaml, trained by `train.py` into RUNS/NAME (RUNS/NAME_seedN with --seeds, one run per training
seed) unless its checkpoints/final.pt is already there (a second run only scores it; training's wall and CPU minutes
are kept in bench_train.json beside it), or NAME=CHECKPOINT.pt[,CHECKPOINT.pt...], scored as they are (one per
training seed). A config may be followed by train.py's overrides, in the same argument:
`--row "no_prior=configs/quick_joint.yaml --loss.robot_label_person=0"` (a lever taken away). A row of several runs
shows each figure as their mean ±sd.

Every run is scored by `evaluate.py report` (the report's own figures, the judge `runs/judge/judge.pt`, made by
`make demo`) on three demo sets: the built-in test demos, all demos of a second set rendered with seed 1
(`data/bench/demos_seed1`), and all demos of a third whose person differs in build and clothing from every
demonstrator the models saw (`data/bench/demos_other_person`, RENDER below); both are rendered when missing. Figures:
the TCP-to-hand error, median and p90 in cm, the wrapped joint RMSE, the share of frames within the joint limits
and free of self-collision; G(x)'s and J(x)'s silhouette IoU against the reference renders; the judge's reading of
G(x) against the trajectory (TCP distance, median: does G(x) show the robot where the trajectory puts it?) beside
the judge's reading of the trajectory's own re-render (the judge's floor on that figure). Then J_E's median error
in cm on robot frames it never trained on (the judge's episodes), read directly and translated to the person's
domain by F first (J_E on F(y) against on y), and on the test demos' reference renders (the robot at the person's
poses: a perfect translation, J_E's floor on those demos, so that its error on the person splits into reading the
robot and crossing to the person). A checkpoint without the joint branch (plain CycleGAN) is scored by the judge
reading its G(x), R(G(x)), the median only. Baselines: the train demos' mean hand position through the IK, and the
robot data's mean pose (`data/demo/robot`). Prints a table and writes JSON (atomically).
"""

from __future__ import annotations

import argparse
import functools
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion.inference import Translator
from h2r.datasets.format import dataset_scene, write_json_atomic
from h2r.datasets.robot_frames import RobotFrames
from h2r.datasets.transforms import Silhouette, to_uint8
from h2r.evaluation.metrics import tcp_error_cm
from h2r.robot.joint_space import JointSpace
from h2r.robot.ur_ik import tcp_position
from h2r.sim.stage import RobotStage
from h2r.translation.model_base import build_generator

from bench.joint_ceiling import frames_and_truth, hand_constant
from bench.machine import cpu_name

PY = sys.executable
SETS = {"test": ("data/demo/human", "test"), "seed 1": ("data/bench/demos_seed1", "all"),
        "other person": ("data/bench/demos_other_person", "all")}
# How each set is rendered when missing. The third is a person unlike every demonstrator the models trained on (or
# were tested on): taller than any of them (1.93-1.98 m against 1.60-1.88) and dressed in a near-white shirt and
# khaki trousers (the drawn demonstrators wear shirts of any colour and dark blue trousers). The joint models'
# person prior draws generic figures from the robot's labels, not this renderer's body; this set shows whether
# what they learnt fits one person.
RENDER = {"seed 1": ["--demos", "10", "--seed", "1"],
          "other person": ["--demos", "8", "--seed", "2", "--human.height_range=[1.93,1.98]",
                           "--human.shirt=[0.92,0.92,0.90]", "--human.trousers=[0.72,0.62,0.42]"]}
# The report's figures each row keeps, per set.
KEPT = ("ee_error_cm_median", "ee_error_cm_p90", "joint_rmse_rad", "within_limits", "free_of_self_collision", "iou_G",
        "iou_J", "judge_to_trajectory_cm_median", "judge_render_to_trajectory_cm_median", "judge_ee_error_cm_median")


def child_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def train(name: str, config: Path, runs: Path, overrides: list[str] = ()) -> tuple[Path, dict]:
    """RUNS/NAME/checkpoints/final.pt, trained from `config` (with train.py's `overrides`) when missing; and its
    training's cost."""
    out = runs / name
    ckpt, cost_file = out / "checkpoints" / "final.pt", out / "bench_train.json"
    if not ckpt.is_file():
        t0, c0 = time.perf_counter(), child_cpu_s()
        subprocess.run([PY, "train.py", "--config", str(config), "--out", str(out), "--resume", "auto", *overrides],
                       check=True, cwd=ROOT)  # a killed row goes on from its last step checkpoint

        write_json_atomic(cost_file, {"config": str(config), "overrides": list(overrides),
                                      "wall_min": (time.perf_counter() - t0) / 60,
                                      "cpu_min": (child_cpu_s() - c0) / 60})
    cost = json.loads(cost_file.read_text()) if cost_file.is_file() else {}
    return ckpt, cost


def report(ckpt: Path, out: Path) -> tuple[dict, int]:
    """({set name: the joint model's metrics} of `evaluate.py report` on each of SETS, the checkpoint's step)."""
    scores, step = {}, 0
    for name, (demos, split) in SETS.items():
        folder = out / ("report_" + name.replace(" ", ""))
        subprocess.run([PY, "evaluate.py", "report", "--checkpoints", str(ckpt), "--demos", demos, "--split", split,
                        "--judge", "runs/judge/judge.pt", "--out", str(folder), "--videos", "0"], check=True,
                       cwd=ROOT, stdout=subprocess.DEVNULL)
        metrics = json.loads((folder / "metrics.json").read_text())
        model = metrics["models"][0]  # the one checkpoint named
        scores[name], step = dict(model["metrics"]), int(model.get("step") or 0)
        if model["mode"] != "joint":  # no J_E (plain CycleGAN): the judge reading G(x), R(G(x)), is its trajectory
            scores[name]["ee_error_cm_median"] = scores[name].get("judge_ee_error_cm_median")
    return scores, step


@functools.cache
def robot_frame() -> tuple[np.ndarray, float, object]:
    """The demos' robot: its base pose, TCP offset and task joint space (robot.joint_space.JointSpace); the stage is
    opened once per run, not once per row."""

    scene, _ = dataset_scene(ROOT / SETS["test"][0])
    with RobotStage(scene) as stage:
        return (stage.base_pose(), stage.tcp_offset,
                JointSpace.from_limits(stage.names, list(zip(*stage.task_limits, strict=True))))


def robot_readings(ckpt: Path, frames: int = 300) -> dict | None:
    """J_E's TCP error on robot frames, median in cm, against y's own TCP: {"y": reading the frames themselves,
    "F(y)": reading them translated to the person's domain by the checkpoint's F} (None without a J_E). The frames
    are `frames` of the judge's episodes (`data/demo/judge`, which no joint model trains on) whose TCP lies in the
    joint models' robot data's workspace box (`data/demo/robot`; the judge's goes higher). A J_E that reads
    silhouettes reads F(y)'s against the empty scene at J_E's input size (F(y) is drawn there), not at the frame's
    size and resized, as a video's are."""

    model = Translator.load(ckpt, device="cpu", need_joints=False)
    if not model.has_joints:
        return None
    f = build_generator(model.cfg)
    f.load_state_dict(model.ckpt.network("F"))
    f.eval()
    data = RobotFrames(ROOT / "data/demo/judge")
    base, offset, _ = robot_frame()
    tcp = tcp_position(np.asarray(data.labels["joints_rad"]), base, offset)
    box = np.asarray(RobotFrames(ROOT / "data/demo/robot").manifest["config"]["motion"]["workspace_box"], float)
    inside = np.flatnonzero(np.all((tcp >= box[:, 0]) & (tcp <= box[:, 1]), axis=1))
    pick = inside[np.linspace(0, len(inside) - 1, min(frames, len(inside))).round().astype(int)]
    ys = [data.rgb(int(i)) for i in pick]
    with torch.inference_mode(), model.autocast():
        fy = f(model.prepare(ys)).float()
        if model.silhouette is not None:
            sil = Silhouette(to_uint8(model.preprocess(model.silhouette.background)), model.silhouette.threshold)
            fy = torch.stack([torch.from_numpy(sil(img)).permute(2, 0, 1).float() / 127.5 - 1 for img in to_uint8(fy)])
        z_fy = model.nets["J_E"](fy, fp32_head=True).float().numpy()
    lo, hi = (np.asarray(v, float) for v in model.joint_limits)
    out = {k: float(np.median(tcp_error_cm(lo + z * (hi - lo), tcp[pick], base, offset)))
           for k, z in (("y", model.infer(ys, images=False)["joints"]), ("F(y)", z_fy))}
    # The demos' reference renders: the robot at the person's own poses, in the person's scene, which is what a
    # perfect translation of each frame would be. J_E's error there is its floor on those demos; what it adds on
    # the person's frames is the cost of crossing from the robot to the person.
    out["reference"] = {}
    for name, (reference, hand) in reference_sets().items():
        z = model.infer(list(reference), images=False)["joints"]
        out["reference"][name] = float(np.median(tcp_error_cm(lo + z * (hi - lo), hand, base, offset)))
    return out


@functools.cache
def reference_sets() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{set name: (its demos' reference renders [N, H, W, 3], the person's hands [N, 3])}, read once per run."""

    out = {}
    for name, (demos, split) in SETS.items():
        _, reference, hand, _ = frames_and_truth(ROOT / demos, split)
        if reference is None:
            raise SystemExit(f"{demos}: expected its demos' reference renders, found demos rendered without them "
                             f"(--reference=false)")
        out[name] = reference, hand
    return out


def constants() -> dict:
    """{baseline name: {set name: {median, p90}}}: one pose for every frame."""

    base, offset, space = robot_frame()
    bank = np.asarray(RobotFrames(ROOT / "data/demo/robot").labels["joints_rad"])
    poses = {"constant: the train demos' mean hand through the IK": hand_constant(ROOT / SETS["test"][0], base, space,
                                                                                  offset),
             "constant: the robot data's mean pose": bank.mean(0)}
    hands = {name: hand for name, (_, hand) in reference_sets().items()}  # read once per run
    out = {}
    for label, q in poses.items():
        out[label] = {}
        for name, hand in hands.items():
            e = tcp_error_cm(np.tile(q, (len(hand), 1)), hand, base, offset)
            out[label][name] = {"median": float(np.median(e)), "p90": float(np.percentile(e, 90))}
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--row", action="append", required=True,
                   metavar="'NAME=CONFIG.yaml [--section.key=value ...]'|NAME=CHECKPOINT.pt")
    p.add_argument("--runs", type=Path, default=ROOT / "runs" / "bench")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "joint_route.json")
    p.add_argument("--seeds", default="", metavar="0,1,2",
                   help="train every CONFIG row once per training seed (--runtime.seed) and report mean ±sd; "
                        "default: once, at the config's seed")
    args = p.parse_args()
    try:
        seeds = [int(v) for v in args.seeds.split(",")] if args.seeds else [None]
    except ValueError:
        raise SystemExit(f"--seeds: expected training seeds like 0,1,2, found {args.seeds!r}") from None
    rows = []
    for spec in args.row:
        head, *overrides = spec.split()
        name, sep, path = head.partition("=")
        paths = [Path(v) for v in path.split(",")]
        yaml = len(paths) == 1 and paths[0].suffix == ".yaml"
        if (not sep or not name or not (yaml or all(v.suffix == ".pt" for v in paths))
                or (overrides and not yaml) or any(not o.startswith("--") or "=" not in o for o in overrides)):
            raise SystemExit(f"--row: expected 'NAME=CONFIG.yaml [--section.key=value ...]' or "
                             f"NAME=CHECKPOINT.pt[,CHECKPOINT.pt...] (one per training seed), found {spec!r}")
        rows.append((name, [(s, paths[0]) for s in seeds] if yaml else [(None, v) for v in paths], overrides))
    for name, args_ in RENDER.items():
        if not (ROOT / SETS[name][0] / "dataset.json").is_file():
            subprocess.run([PY, "-m", "render", "human-demos", "--out", SETS[name][0], "--random-frames", "0",
                            "--size", "128", "--workers", "2", "--quiet", *args_], check=True, cwd=ROOT)

    results = []
    for name, paths, overrides in rows:
        runs = []
        for seed, path in paths:
            if path.suffix == ".yaml":
                run_name = name if seed is None else f"{name}_seed{seed}"
                extra = [] if seed is None else [f"--runtime.seed={seed}"]
                ckpt, cost = train(run_name, path, args.runs, [*overrides, *extra])
            else:
                ckpt, cost = path, {}
            scores, steps = report(ckpt, args.runs / (name if len(paths) == 1 else f"{name}_{len(runs)}"))
            runs.append({"checkpoint": str(ckpt), "seed": seed, "steps": steps, **cost,
                         "robot_frames_cm": robot_readings(ckpt),
                         "sets": {s: {k: scores[s].get(k) for k in KEPT} for s in SETS}})
        results.append({"name": name, "source": " ".join([",".join(str(p) for _, p in paths), *overrides]),
                        "runs": runs})
    base = constants()
    print(table(results, base))
    write_json_atomic(args.out, {"cpu": cpu_name(), "rows": results, "constants": base})


def spread(values: list, fmt: str = "{:.1f}") -> str:
    """One run's value, or the runs' mean ± their standard deviation; '' where a run has none."""
    if not values or any(v is None for v in values):
        return ""
    mean, sd = fmt.format(float(np.mean(values))), fmt.format(float(np.std(values)))
    return mean if len(values) == 1 or sd == fmt.format(0.0) else f"{mean} ±{sd}"


def table(results: list[dict], base: dict) -> str:
    """The bench table: one line per row (over its runs: one per training seed)."""

    def col(r, path, fmt="{:.1f}"):
        values = []
        for run in r["runs"]:
            v = run
            for k in path:
                v = None if v is None else v.get(k)
            values.append(v)
        return spread(values, fmt)

    def per_set(r, key, fmt="{:.1f}"):
        return " / ".join(col(r, ("sets", s, key), fmt) for s in SETS)

    names = " / ".join(SETS)
    lines = [f"Joint route, TCP-to-hand error in cm; several runs: mean ±sd over training seeds (CPU: {cpu_name()})",
             "", f"| row | runs | median, {names} | p90, test | joint RMSE, rad (test) | within limits / "
             f"collision-free (test) | G(x) IoU, {names} | J(x) IoU (test) | judge on G(x) to the trajectory, median "
             f"(test) | judge on the re-render to the trajectory (test) | J_E on y / on F(y) | J_E on the reference "
             "renders, test | steps | training, wall / CPU min |", "|" + "---|" * 14]
    for r in results:
        first = r["runs"][0]["sets"]["test"]
        name = r["name"] + ("" if first.get("joint_rmse_rad") is not None else ", R(G(x))")
        lines.append(
            f"| {name} | {len(r['runs'])} | {per_set(r, 'ee_error_cm_median')} | "
            f"{col(r, ('sets', 'test', 'ee_error_cm_p90'))} | {col(r, ('sets', 'test', 'joint_rmse_rad'), '{:.3f}')} | "
            f"{col(r, ('sets', 'test', 'within_limits'), '{:.0%}')} / "
            f"{col(r, ('sets', 'test', 'free_of_self_collision'), '{:.0%}')} | {per_set(r, 'iou_G', '{:.3f}')} | "
            f"{col(r, ('sets', 'test', 'iou_J'), '{:.3f}')} | "
            f"{col(r, ('sets', 'test', 'judge_to_trajectory_cm_median'))} | "
            f"{col(r, ('sets', 'test', 'judge_render_to_trajectory_cm_median'))} | "
            f"{col(r, ('robot_frames_cm', 'y'))} / {col(r, ('robot_frames_cm', 'F(y)'))} | "
            f"{col(r, ('robot_frames_cm', 'reference', 'test'))} | {r['runs'][0]['steps']} | "
            f"{col(r, ('wall_min',))} / {col(r, ('cpu_min',))} |")
    for label, v in base.items():
        medians = " / ".join(f"{v[s]['median']:.1f}" for s in SETS)
        lines.append(f"| {label} | | {medians} | {v['test']['p90']:.1f} |" + " |" * 10)
    return "\n".join(lines)


if __name__ == "__main__":
    main()
