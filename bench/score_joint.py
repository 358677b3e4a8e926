"""A probe: joint-route checkpoints' J_E(x) scored in TCP centimetres against the person's hand, on the built-in
test demos and on a second demo set (all demos of `data/bench/demos_seed1`), next to the constant at the train
demos' mean hand position through the IK; plus the share of frames within limits and free of collision.
`--background median`: a silhouette J_E reads each demo against the median of its own frames
(`convert.py --background median`) instead of the empty scene stored in the checkpoint. `--ensemble` adds a row for
the mean of the checkpoints' J_E(x) in normalised joints (an ensemble of training seeds).
`--reference`: J_E reads the demos' reference renders (the robot at the person's poses, in the person's scene: a
perfect translation of each frame) instead of the person's frames, against the same hands: J_E's floor on the demos.

    .venv/bin/python bench/score_joint.py runs/quick_joint/checkpoints/final.pt [B.pt ...] [--background median]
        [--ensemble] [--reference]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from conversion.inference import Translator
from datasets.format import dataset_scene
from datasets.transforms import median_background
from evaluation.artifacts import load_demos
from evaluation.metrics import tcp_error_cm
from robot.joint_space import JointSpace
from sim.stage import RobotStage

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(paths: list[str], background: str | None = None, ensemble: bool = False, reference: bool = False) -> None:
    import torch

    from bench.joint_ceiling import SEED1, hand_constant

    if reference and background:
        raise SystemExit("--reference reads the robot's reference renders against the checkpoint's empty scene; "
                         "--background median is for the person's frames")
    torch.set_num_threads(2)
    demos = ROOT / "data/demo/human"
    scene, _ = dataset_scene(demos)
    sets = {"test": load_demos(demos, "test")[0], "seed 1": load_demos(ROOT / SEED1, "all")[0]}
    if reference and any(d.reference is None for ds in sets.values() for d in ds):
        raise SystemExit("--reference: expected every demo to hold its reference renders, found demos rendered "
                         "without them (--reference=false)")
    with RobotStage(scene) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
        space = JointSpace.from_limits(stage.names, list(zip(*stage.task_limits, strict=True)))
        q_const = hand_constant(demos, base, space, offset)
        for name, ds in sets.items():
            hand = np.concatenate([d.truth["hand_position"] for d in ds])
            e = tcp_error_cm(np.tile(q_const, (len(hand), 1)), hand, base, offset)
            print(f"constant (mean train hand through IK), {name}: median {np.median(e):.1f} cm, "
                  f"p90 {np.percentile(e, 90):.1f}")
        readings, limits = {}, None
        for path in paths:
            model = Translator.load(path, device="cpu")
            lo, hi = (np.asarray(v, float) for v in model.joint_limits)
            if limits is not None and not (np.allclose(lo, limits[0]) and np.allclose(hi, limits[1])):
                raise SystemExit(f"{path}: expected the joint limits of {paths[0]}, found others: the checkpoints "
                                 f"must read the same robot to be scored (or averaged) alike")
            limits = lo, hi
            for name, ds in sets.items():
                z = []
                for d in ds:
                    if background == "median":
                        model.use_background(median_background(iter(d.frames), len(d.frames), d.name))
                    z.append(model.infer(d.reference if reference else d.frames, images=False)["joints"])
                readings[path, name] = np.concatenate(z)
        rows = [(p, [p]) for p in paths] + ([(f"ensemble of {len(paths)}", paths)] if ensemble else [])
        hands = {name: np.concatenate([d.truth["hand_position"] for d in ds]) for name, ds in sets.items()}
        lo, hi = limits
        for label, keys in rows:
            for name in sets:
                z = np.mean([readings[k, name] for k in keys], axis=0)
                q = lo + z * (hi - lo)
                e = tcp_error_cm(q, hands[name], base, offset)
                flags = stage.collision_flags(q, 0.0)
                free = 1 - np.mean(np.any(np.stack(list(flags.values())), axis=0))
                print(f"{label}{' (median background)' if background else ''}"
                      f"{' (reference renders)' if reference else ''}, {name}: median {np.median(e):.1f} cm, "
                      f"p90 {np.percentile(e, 90):.1f}, spread {z.std(0).mean():.3f}, collision-free {free:.0%}",
                      flush=True)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--background", choices=["median"])
    p.add_argument("--ensemble", action="store_true")
    p.add_argument("--reference", action="store_true")
    a = p.parse_args()
    main(a.checkpoints, a.background, a.ensemble, a.reference)
