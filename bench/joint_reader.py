"""J_E alone, as `make demo` trains it (model.encoder_alone), scored: a fast bench for the joint route's trajectory.

In `configs/quick_joint.yaml` J_E has one teacher, the robot frames' own joints (`loss.lambda_robot_label`, with the
person prior's frames among them): L_diff goes into G only (`diff_into: generator`), and the joint cycle, L_real and
L_seq are off. So the trajectory J_E(x) does not depend on the CycleGAN beside it, and `model.encoder_alone`
(translation/encoder_stage.py) trains J_E with that loss alone: its J_E is the full joint run's up to floating-point
rounding (tests/translation/test_encoder_stage.py), which 2,000 steps amplify into a seed's worth of spread (seed 0
read the test / seed-1 demos at 11.2 / 10.5 cm, its full run's J_E at 10.9 / 9.7). A config whose J_E learns from
anything else is refused.

    .venv/bin/python bench/joint_reader.py --run runs/bench/reader [--config configs/quick_joint.yaml] \
        [--seed 0] [--steps N] [--section.key=value ...]

It writes RUN/checkpoints/final.pt, a joint checkpoint whose G, F and discriminators are untrained (score its J_E,
never its G), then scores J_E (`bench/score_joint.py`) on the test demos, the seed-1 demos and the other person, and on
its own teacher's frames: robot frames as they are and as the person prior draws them. Each as the TCP's median
distance from the hand, and that miss split by the camera's ray through the hand (along it: the depth one view does
not show; across it: what the image shows); where the demos have depth, also with J_E's TCP moved along the ray to
the depth at its pixel (conversion.route.along_ray, as convert.py does with depth). A table on stdout;
RUN/test_demos.png (the hand and the TCP J_E reads, per test demo and world axis); RUN/reader.json (config overrides,
steps, seconds, CPU, the figures). A RUN that holds its final.pt is scored again, not retrained.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import matplotlib
import numpy as np
import torch

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion.inference import Translator
from h2r.datasets.format import dataset_scene, write_json_atomic
from h2r.evaluation.artifacts import load_demos
from h2r.evaluation.metrics import ray_split_cm
from h2r.robot.ur_ik import tcp_position
from h2r.sim.stage import RobotStage
from h2r.translation import checkpoint as ckpt_io
from h2r.translation.model_base import build_encoder
from h2r.translation.train_config import TrainConfig
from h2r.translation.train_data import TrainingData
from h2r.translation.trainer import Trainer

from bench import score_joint
from bench.joint_ceiling import SEED1
from bench.machine import cpu_name
from h2r import typed_config

# Beside the built-in test demos, J_E is scored on a second demo set (seed 1) and on a person unlike every
# demonstrator the models saw; bench/joint_route.py renders both when missing.
OTHER = "data/bench/demos_other_person"


def train_reader(cfg: TrainConfig, run: Path, progress: bool = True) -> Path:
    """J_E alone (model.encoder_alone: translation/encoder_stage.py; TrainConfig refuses a config whose J_E has
    another teacher) into RUN; its final checkpoint."""
    cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, encoder_alone=True))
    trainer = Trainer(cfg, run)
    try:
        return trainer.run(progress=progress)
    finally:
        trainer.close()


def own_frames(cfg: TrainConfig, checkpoint: Path, count: int = 300, seed: int = 5) -> dict:
    """J_E of `checkpoint` on `count` of the robot frames it learns from, as they are and as the person prior draws
    them (TCP to the frame's TCP, median cm, and that miss split by the camera's ray): how well J_E reads its own
    teacher's frames, to put beside the person's."""
    data = TrainingData(cfg)
    enc = build_encoder(cfg, len(data.joint_names))
    enc.load_state_dict(ckpt_io.Checkpoint.read(checkpoint).network("J_E"))
    enc.eval()
    rng = np.random.default_rng(seed)
    picks = rng.choice(len(data.robot), min(count, len(data.robot)), replace=False)
    lower, upper = (np.asarray(v, float) for v in data.joint_limits)
    camera, base, offset = data.robot_geometry
    truth = tcp_position(np.asarray(data.robot.labels["joints_rad"], float)[picks], base, offset)
    out = {}
    for kind in ("robot", "person prior") if data.person is not None else ("robot",):
        frames = [data.label_frame(int(i), rng, as_person=kind != "robot") for i in picks]
        with torch.no_grad():
            z = enc(torch.stack(frames)).float().numpy()
        tcp = tcp_position(lower + z * (upper - lower), base, offset)
        along, across = ray_split_cm(tcp, truth, camera.extrinsics())
        out[kind] = {"median_cm": float(np.median(100 * np.linalg.norm(tcp - truth, axis=1))),
                     "along_ray_cm": float(np.median(np.abs(along))), "across_ray_cm": float(np.median(across))}
    return out


def plot_test_demos(checkpoint: Path, out: Path, demos: Path = ROOT / "data/demo/human") -> Path:
    """out (PNG): for each test demo, the hand's world x, y and z over its frames beside the TCP of J_E's raw reading
    (and the reading of the demo's reference renders, the robot at the person's poses): where the miss lies."""
    model = Translator.load(checkpoint, device="cpu")
    lower, upper = (np.asarray(v, float) for v in model.joint_limits)
    shown, _ = load_demos(demos, "test")
    with RobotStage(dataset_scene(demos)[0]) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
    fig, axes = plt.subplots(len(shown), 3, figsize=(11, 2.2 * len(shown)), squeeze=False, sharex="row")
    for row, d in zip(axes, shown, strict=True):
        hand = d.truth["hand_position"]
        reads = {"J_E(x)": (d.frames, d.depth)}
        if d.reference is not None and not model.reads_depth:  # the reference renders have no depth
            reads["J_E(reference render)"] = (d.reference, None)
        for label, (frames, depth) in reads.items():
            z = model.infer(frames, images=False, depth=depth)["joints"]
            tcp = tcp_position(lower + z * (upper - lower), base, offset)
            for k, ax in enumerate(row):
                ax.plot(tcp[:, k], lw=1.2, alpha=0.8 if label == "J_E(x)" else 0.5, label=label)
        for k, ax in enumerate(row):
            ax.plot(hand[:, k], "k", lw=1.5, label="the hand")
            ax.set_ylabel(f"{d.name}\n{'xyz'[k]} (m)" if k == 0 else f"{'xyz'[k]} (m)", fontsize=8)
            ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("frame", fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"J_E alone ({checkpoint}) on the test demos: the TCP it reads against the hand, world metres",
                 fontsize=9)
    fig.tight_layout()
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}.png")
    fig.savefig(tmp, dpi=80)
    plt.close(fig)
    tmp.replace(out)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, default=ROOT / "configs/quick_joint.yaml")
    p.add_argument("--run", type=Path, required=True)
    p.add_argument("--seed", type=int, default=0, help="the training seed (runtime.seed)")
    p.add_argument("--steps", type=int, help="optim.steps (default: the config's)")
    p.add_argument("--demos", type=Path, default=ROOT / "data/demo/human",
                   help="the demos dataset whose test split is scored (and plotted)")
    p.add_argument("--seed1", type=Path, default=ROOT / SEED1, help="the second demo set (all its demos)")
    p.add_argument("--other", type=Path, default=ROOT / OTHER, help="the other person's demo set")
    args, overrides = p.parse_known_args()
    extra = [f"--runtime.seed={args.seed}"] + ([f"--optim.steps={args.steps}"] if args.steps else [])
    cfg = typed_config.load(TrainConfig, args.config, [*extra, *overrides])
    path, seconds = args.run / "checkpoints/final.pt", None
    if not path.is_file():
        t0 = time.perf_counter()
        path = train_reader(cfg, args.run)
        seconds = time.perf_counter() - t0
    elif (args.run / "reader.json").is_file():  # only scored again: the training time is the first call's
        seconds = json.loads((args.run / "reader.json").read_text()).get("train_s")
    own = own_frames(cfg, path)
    people = {}
    for name, demos in (("seed-1 demos", args.seed1), ("other person", args.other)):
        rows = score_joint.main([str(path)], demos=args.demos, second=demos)["rows"]
        for suffix, label in (("", ""), (" + depth along the ray", ", depth along the ray")):
            mine = [r for r in rows if r["row"] == f"{path}{suffix}"]
            for key, where in (("test demos", "test"), (name, "second set")):
                row = next((r for r in mine if r["set"] == where), None)
                if row is not None:  # (the depth rows where the demos have depth)
                    people.setdefault(f"{key}{label}", row)
    print(f"\nJ_E trained alone ({args.run}; CPU: {cpu_name()}), TCP to hand, median cm (along / across the ray)\n")
    print("| frames | median | along the ray | across it |\n|---|---|---|---|")
    for name, r in {**{f"its own {k} frames": v for k, v in own.items()}, **people}.items():
        print(f"| {name} | {r['median_cm']:.1f} | {r['along_ray_cm']:.1f} | {r['across_ray_cm']:.1f} |")
    print(f"trajectories: {plot_test_demos(path, args.run / 'test_demos.png', args.demos)}")
    write_json_atomic(args.run / "reader.json", {"cpu": cpu_name(), "config": str(args.config), "seed": args.seed,
                                                 "demos": [str(args.demos), str(args.seed1), str(args.other)],
                                                 "steps": cfg.optim.steps, "overrides": overrides,
                                                 "train_s": seconds, "checkpoint": str(path), "own_frames": own,
                                                 "people": people})


if __name__ == "__main__":
    main()
