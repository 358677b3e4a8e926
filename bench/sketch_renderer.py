"""The renderer stage (configs/quick_renderer.yaml, `model.renderer_of`) as a bench: how well its G draws the robot
where it is told, and what it gives the route's robot frames.

    .venv/bin/python bench/sketch_renderer.py [--joint runs/quick_joint/checkpoints/final.pt] \
        [--config configs/quick_renderer.yaml] [--init joint_run|fresh] [--steps 2000] [--batch 8] [--seed 0] \
        [--run runs/bench/renderer] [--judge runs/judge/judge.pt] [--out bench/results/sketch_renderer.json] \
        [--section.key=value ...]

The stage is trained from `--joint` (a finished joint run of the config's model and data) into RUN, exactly as
`make demo` trains it (train.py's Trainer, the config with `--steps`, `--batch`, `--init`, `--seed` and any
`--section.key=value` set), unless
RUN/checkpoints/final.pt is there already (then it is only scored, and the training time is the first call's). Then:
- G told the test demos' true joints, scored as decoder_fidelity scores it (the report's silhouette IoU against the
  reference renders' robot masks), beside the joint run's G, J_D and the reference renders themselves;
- `evaluate.py report` on the test demos, with `--judge`, for the joint run and for the stage's checkpoint (the joint
  run's J_E, G the renderer's): G(x)'s IoU, KID, and the judge's reading of G(x) against the trajectory beside its
  floor (the judge on the trajectory's re-render).
Prints a table and writes JSON (atomically). bench/joint_route.py scores the stage's checkpoint on every demo set.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion.inference import Translator
from h2r.datasets.format import dataset_scene, write_json_atomic
from h2r.evaluation.artifacts import load_demos
from h2r.sim.stage import RobotStage
from h2r.translation.train_config import TrainConfig
from h2r.translation.trainer import Trainer

from bench.decoder_fidelity import decoder_iou, generator_iou, render_iou
from bench.machine import cpu_name
from h2r import typed_config


def report(ckpt: Path, demos: Path, judge: Path, out: Path) -> dict:
    """evaluate.py report's figures of `ckpt` on the test demos."""
    subprocess.run([sys.executable, "evaluate.py", "report", "--checkpoints", str(ckpt), "--demos", str(demos),
                    "--judge", str(judge), "--out", str(out), "--videos", "0", "--quiet"], check=True, cwd=ROOT)
    m = json.loads((out / "metrics.json").read_text())["models"][0]["metrics"]
    return {k: m[k] for k in ("iou_G", "judge_to_trajectory_cm_median", "judge_render_to_trajectory_cm_median", "kid")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--joint", type=Path, default=ROOT / "runs/quick_joint/checkpoints/final.pt",
                   help="the joint run the stage starts from")
    p.add_argument("--config", type=Path, default=ROOT / "configs/quick_renderer.yaml")
    p.add_argument("--init", choices=["joint_run", "fresh"], default="fresh", help="where G starts")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--batch", type=int, default=8, help="robot frames a step")
    p.add_argument("--seed", type=int, default=0, help="the training seed (runtime.seed)")
    p.add_argument("--demos", type=Path, default=ROOT / "data/demo/human")
    p.add_argument("--run", type=Path, default=ROOT / "runs/bench/renderer")
    p.add_argument("--judge", type=Path, default=ROOT / "runs/judge/judge.pt")
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/sketch_renderer.json")
    args, overrides = p.parse_known_args()
    cfg = typed_config.load(TrainConfig, args.config, [
        f"--model.renderer_of={args.joint}", f"--model.renderer_init={args.init}",
        f"--loss.robot_pair_batch={args.batch}", f"--optim.steps={args.steps}", f"--runtime.seed={args.seed}",
        *overrides])
    ckpt, seconds = args.run / "checkpoints/final.pt", None
    if not ckpt.is_file():
        trainer = Trainer(cfg, args.run, resume=None)
        t0 = time.perf_counter()
        ckpt = trainer.run()
        seconds = time.perf_counter() - t0
        trainer.close()
    elif args.out.is_file():  # only scored again: the training time is the first call's
        seconds = json.loads(args.out.read_text()).get("train_s")
    stage, joint = Translator.load(ckpt, device="cpu"), Translator.load(args.joint, device="cpu")
    demos, _ = load_demos(args.demos)
    with RobotStage(dataset_scene(stage.cfg.data.robot)[0]) as scene:
        empty_full = scene.render_empty()
    size = 64
    told = f"told the true joints ({args.demos})"
    rows = {"reference renders (the silhouette method's ceiling)": render_iou(demos, empty_full, size),
            f"J_D, {told}": decoder_iou(stage, demos, empty_full, size),
            f"the joint run's G, {told}": generator_iou(joint, demos, empty_full, size),
            f"the renderer stage's G ({args.init}, {args.steps} steps of {args.batch}), {told}":
                generator_iou(stage, demos, empty_full, size)}
    print(f"\nsilhouette IoU against the reference masks ({args.demos}; CPU: {cpu_name()})\n")
    print("| renderer | IoU |\n|---|---|")
    for name, v in rows.items():
        print(f"| {name} | {v:.3f} |")
    paired = {f"the joint run ({args.joint})": report(args.joint, args.demos, args.judge, args.run / "report_joint"),
              "the renderer stage (its J_E, G the renderer)": report(ckpt, args.demos, args.judge,
                                                                     args.run / "report_stage")}
    print("\n| model | G(x) IoU | judge on G(x) to the trajectory, median cm (floor) | KID |\n|---|---|---|---|")
    for name, m in paired.items():
        print(f"| {name} | {m['iou_G']:.3f} | {m['judge_to_trajectory_cm_median']:.1f} "
              f"({m['judge_render_to_trajectory_cm_median']:.1f}) | {m['kid']:.2f} |")
    write_json_atomic(args.out, {"cpu": cpu_name(), "demos": str(args.demos), "config": str(args.config),
                                 "joint": str(args.joint), "init": args.init, "steps": args.steps,
                                 "batch": args.batch, "seed": args.seed, "overrides": overrides,
                                 "train_s": seconds, "iou": rows,
                                 "reports": paired})


if __name__ == "__main__":
    main()
