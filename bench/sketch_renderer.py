"""How well the joint run's G can draw the robot from the arm sketch when nothing else teaches it: G's ceiling as a
renderer, beside J_D's (bench/decoder_fidelity.py).

    .venv/bin/python bench/sketch_renderer.py [--config configs/quick_joint.yaml] \
        [--decoder runs/quick_joint_decoder/checkpoints/final.pt] [--steps 1000] [--batch 8] \
        [--run runs/bench/sketch_renderer] [--joint runs/quick_joint/checkpoints/final.pt] \
        [--out bench/results/sketch_renderer.json]

G as the config builds it (its arm sketch at the robot frames' joints beside a human frame, drawn over the empty
scene when the config composites) is trained on the robot frames as pairs alone (`robot_pair_loss`: |G(x, c(y)) - y|,
L1 weighted where the arm is, `--batch` robot frames a step, each beside a human frame of the config's data), with
no GAN, cycle or L_diff; Adam at the config's learning rate, constant. The run is kept as a joint checkpoint
(RUN/final.pt; its J_D is --decoder's, its J_E untrained) and scored as decoder_fidelity scores a G told the test
demos' true joints: the report's silhouette IoU against the reference renders' robot masks, beside J_D's and the
renders' own.
With `--joint` (a joint run's checkpoint of the same config), that run's G is replaced by this one (RUN/with_joint.pt:
the joint run's J_E, G the sketch renderer drawing at J_E(x)'s sketch) and both are scored by `evaluate.py report` on
the test demos with `--judge`: G(x)'s IoU and the judge's reading of G(x) against the trajectory, beside its floor.
A second call with the checkpoint there only scores it. Prints a table and writes JSON (atomically).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import torch
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import typed_config
from bench.decoder_fidelity import decoder_iou, generator_iou, render_iou
from bench.machine import cpu_name
from conversion.inference import Translator
from datasets.format import dataset_scene, write_json_atomic
from evaluation.artifacts import load_demos
from sim.stage import RobotStage
from translation import checkpoint as ckpt_io
from translation.train_config import TrainConfig
from translation.trainer import Trainer


def train(cfg: TrainConfig, run: Path) -> tuple[Path, float]:
    """G trained on robot pairs alone for cfg.optim.steps; (checkpoint, seconds)."""
    trainer = Trainer(cfg, run)
    model = trainer.model
    params = [p for p in model.nets["G"].parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=cfg.optim.lr, betas=(cfg.optim.beta1, 0.999))
    t0 = time.perf_counter()
    bar = tqdm(range(cfg.optim.steps), desc="sketch renderer", unit="step", file=sys.stderr)
    for step in bar:
        batch = trainer.data.batch(step)
        with model.autocast():
            loss = model.robot_pair_loss(batch, model.prepare_images(batch["human"]))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step % 25 == 0:
            bar.set_postfix(l1=f"{float(loss):.4f}", refresh=False)
    seconds = time.perf_counter() - t0
    trainer.step = cfg.optim.steps
    return trainer.save(trainer.ckpt_dir / "final.pt"), seconds


def with_joint(renderer: Path, joint: Path, out: Path) -> Path:
    """The joint checkpoint `joint` with its G replaced by the sketch renderer's, written to `out`."""
    theirs, ours = ckpt_io.load(joint), ckpt_io.load(renderer)
    g, g_joint = ours["networks"]["G"], theirs["networks"]["G"]
    if {k: tuple(v.shape) for k, v in g.items()} != {k: tuple(v.shape) for k, v in g_joint.items()}:
        raise SystemExit(f"{joint}: its G is not the sketch renderer's network (another config?)")
    theirs["networks"]["G"] = g
    return ckpt_io.save(out, theirs)


def report(ckpt: Path, demos: Path, judge: Path, out: Path) -> dict:
    """evaluate.py report's figures of `ckpt` on the test demos."""
    subprocess.run([sys.executable, "evaluate.py", "report", "--checkpoints", str(ckpt), "--demos", str(demos),
                    "--judge", str(judge), "--out", str(out), "--videos", "0", "--quiet"], check=True, cwd=ROOT)
    m = json.loads((out / "metrics.json").read_text())["models"][0]["metrics"]
    return {k: m[k] for k in ("iou_G", "judge_to_trajectory_cm_median", "judge_render_to_trajectory_cm_median", "kid")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", type=Path, default=ROOT / "configs/quick_joint.yaml")
    p.add_argument("--decoder", type=Path, default=ROOT / "runs/quick_joint_decoder/checkpoints/final.pt")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--batch", type=int, default=8, help="robot frames a step")
    p.add_argument("--demos", type=Path, default=ROOT / "data/demo/human")
    p.add_argument("--run", type=Path, default=ROOT / "runs/bench/sketch_renderer")
    p.add_argument("--joint", type=Path, help="a joint run's checkpoint to pair the sketch renderer with")
    p.add_argument("--judge", type=Path, default=ROOT / "runs/judge/judge.pt")
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/sketch_renderer.json")
    args = p.parse_args()
    cfg = typed_config.load(TrainConfig, args.config, [
        f"--model.joint_decoder={args.decoder}", "--loss.lambda_robot_pair=1", f"--loss.robot_pair_batch={args.batch}",
        f"--optim.steps={args.steps}", "--optim.decay_steps=0"])
    if cfg.model.generator_condition == "none":
        raise SystemExit(f"{args.config}: its G reads no condition (model.generator_condition: none)")
    ckpt, seconds = args.run / "checkpoints/final.pt", None
    if not ckpt.is_file():
        ckpt, seconds = train(cfg, args.run)
    elif args.out.is_file():  # only scored again: the training time is the first call's
        seconds = json.loads(args.out.read_text()).get("train_s")
    model = Translator.load(ckpt, device="cpu")
    demos, _ = load_demos(args.demos)
    with RobotStage(dataset_scene(model.cfg.data.robot)[0]) as stage:
        empty_full = stage.render_empty()
    size = 64
    rows = {
        "reference renders (the silhouette method's ceiling)": render_iou(demos, empty_full, size),
        f"J_D ({args.decoder}) at the true joints": decoder_iou(model, demos, empty_full, size),
        f"G trained on robot pairs alone ({args.steps} steps of {args.batch}), told the true joints":
            generator_iou(model, demos, empty_full, size)}
    print(f"\nsilhouette IoU against the reference masks ({args.demos}; CPU: {cpu_name()})\n")
    print("| renderer | IoU |\n|---|---|")
    for name, v in rows.items():
        print(f"| {name} | {v:.3f} |")
    paired = {}
    if args.joint is not None:
        swapped = with_joint(ckpt, args.joint, args.run / "with_joint.pt")
        paired = {str(args.joint): report(args.joint, args.demos, args.judge, args.run / "report_joint"),
                  "the same, G the sketch renderer": report(swapped, args.demos, args.judge,
                                                            args.run / "report_with_joint")}
        print("\n| G of | G(x) IoU | judge on G(x) to the trajectory, median cm (floor) | KID |\n|---|---|---|---|")
        for name, m in paired.items():
            print(f"| {name} | {m['iou_G']:.3f} | {m['judge_to_trajectory_cm_median']:.1f} "
                  f"({m['judge_render_to_trajectory_cm_median']:.1f}) | {m['kid']:.2f} |")
    write_json_atomic(args.out, {"cpu": cpu_name(), "demos": str(args.demos), "config": str(args.config),
                                 "steps": args.steps, "batch": args.batch, "train_s": seconds, "iou": rows,
                                 "with_joint": paired})


if __name__ == "__main__":
    main()
