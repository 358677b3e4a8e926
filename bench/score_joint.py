"""Joint-route checkpoints' raw J_E(x) scored in TCP centimetres against the person's hand, on the built-in test
demos and on a second demo set (all demos of `--second`), next to the constant at the train demos' mean hand
position through the IK; with the spread of the normalised joints over the frames (0: a collapsed J_E) and the share
of frames free of collision, and the miss split by the camera's ray through the hand (median cm along it: the depth
one view does not show; across it: what the image shows). Prints a table and writes JSON (`--out`).

- `--background median`: a silhouette J_E reads each demo against the median of its own frames
  (`convert.py --background median`) instead of the empty scene stored in the checkpoint.
- `--ensemble`: a row for the mean of the checkpoints' J_E(x) in normalised joints (an ensemble of training seeds).
- `--reference`: J_E reads the demos' reference renders (the robot at the person's poses, in the person's scene: a
  perfect translation of each frame) instead of the person's frames, against the same hands: J_E's floor.
- A demo set rendered with depth (`--depth=true`) gets a second row per checkpoint, "depth along the ray": J_E's
  TCP moved along the camera's ray to the depth at its pixel, then onto the person's surface there
  (conversion.route.along_ray, what `convert.py` does with depth), with the share of frames it moved.

    .venv/bin/python bench/score_joint.py runs/quick_joint/checkpoints/final.pt [B.pt ...] [--background median]
        [--ensemble] [--reference] [--demos data/demo/human] [--second data/bench/demos_seed1] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion.inference import Translator
from h2r.conversion.route import along_ray
from h2r.datasets.camera_file import from_manifest
from h2r.datasets.format import dataset_scene, write_json_atomic
from h2r.datasets.transforms import median_background
from h2r.evaluation.artifacts import load_demos
from h2r.evaluation.metrics import p90, ray_split_cm, tcp_error_cm
from h2r.robot.joint_space import JointSpace
from h2r.robot.ur_ik import tcp_position
from h2r.sim.stage import RobotStage

from bench.joint_ceiling import SEED1, hand_constant
from bench.machine import cpu_name


def main(paths: list[str], background: str | None = None, ensemble: bool = False, reference: bool = False,
         demos: Path = ROOT / "data/demo/human", second: Path = ROOT / SEED1, out: Path | None = None) -> dict:
    if reference and background:
        raise SystemExit("--reference reads the robot's reference renders against the checkpoint's empty scene; "
                         "--background median is for the person's frames")
    torch.set_num_threads(2)
    scene, _ = dataset_scene(demos)
    sets = {"test": load_demos(demos, "test")[0], "second set": load_demos(second, "all")[0]}
    result = {"machine": cpu_name(), "demos": str(demos), "second": str(second), "background": background,
              "reference": reference, "rows": []}

    def row(label: str, name: str, e: np.ndarray, **extra) -> None:
        result["rows"].append({"row": label, "set": name, "frames": int(len(e)), "median_cm": float(np.median(e)),
                               "p90_cm": p90(e), **extra})
        more = "".join(f", {k} {v:.3f}" for k, v in extra.items())
        print(f"{label}, {name}: median {np.median(e):.1f} cm, p90 {p90(e):.1f}{more}", flush=True)

    if reference and any(d.reference is None for ds in sets.values() for d in ds):
        raise SystemExit("--reference: expected every demo to hold its reference renders, found demos rendered "
                         "without them (--reference=false)")
    with RobotStage(scene) as stage:
        base, offset = stage.base_pose(), stage.tcp_offset
        space = JointSpace.from_limits(stage.names, list(zip(*stage.task_limits, strict=True)))
        q_const = hand_constant(demos, base, space, offset)
        for name, ds in sets.items():
            hand = np.concatenate([d.truth["hand_position"] for d in ds])
            row("constant (mean train hand through IK)", name,
                tcp_error_cm(np.tile(q_const, (len(hand), 1)), hand, base, offset))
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
                    if reference and model.reads_depth:
                        raise SystemExit(f"{path}: its J_E reads depth, and the reference renders have none")
                    z.append(model.infer(d.reference if reference else d.frames, images=False,
                                         depth=None if reference else d.depth)["joints"])
                readings[path, name] = np.concatenate(z)
        rows = [(p, [p]) for p in paths] + ([(f"ensemble of {len(paths)}", paths)] if ensemble else [])
        hands = {name: np.concatenate([d.truth["hand_position"] for d in ds]) for name, ds in sets.items()}
        extrinsics = {name: np.concatenate([d.truth["camera_extrinsics"] for d in ds]) for name, ds in sets.items()}
        lo, hi = limits
        cameras = {"test": from_manifest(demos), "second set": from_manifest(second)}
        for label, keys in rows:
            for name, ds in sets.items():
                z = np.mean([readings[k, name] for k in keys], axis=0)
                q = lo + z * (hi - lo)
                text = (f"{label}{' (median background)' if background else ''}"
                        f"{' (reference renders)' if reference else ''}")
                variants = [(text, q, {})]
                if not reference and all(d.depth is not None for d in ds):
                    moved = np.split(np.zeros(len(q)), np.cumsum([len(d.frames) for d in ds])[:-1])
                    parts = np.split(q, np.cumsum([len(d.frames) for d in ds])[:-1])
                    for j, d in enumerate(ds):
                        person = model.person_masks(d.frames, d.name)  # (the last model's empty scene: one robot's)
                        parts[j], moved[j] = along_ray(parts[j], d.depth, cameras[name], stage, person)
                    variants.append((f"{text} + depth along the ray", np.concatenate(parts),
                                     {"moved": float(np.concatenate(moved).mean())}))
                for what, qv, extra in variants:
                    e = tcp_error_cm(qv, hands[name], base, offset)
                    along, across = ray_split_cm(tcp_position(qv, base, offset), hands[name], extrinsics[name])
                    flags = stage.collision_flags(qv, 0.0)
                    free = 1 - np.mean(np.any(np.stack(list(flags.values())), axis=0))
                    row(what, name, e, spread=float(z.std(0).mean()), collision_free=float(free),
                        along_ray_cm=float(np.median(np.abs(along))), across_ray_cm=float(np.median(across)),
                        **extra)
    if out is not None:
        write_json_atomic(out, result)
        print(f"wrote {out}")
    return result


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--background", choices=["median"])
    p.add_argument("--ensemble", action="store_true")
    p.add_argument("--reference", action="store_true")
    p.add_argument("--demos", type=Path, default=ROOT / "data/demo/human", help="a demos dataset (its test split)")
    p.add_argument("--second", type=Path, default=ROOT / SEED1, help="a second demos dataset (all its demos)")
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/score_joint.json")
    a = p.parse_args()
    main(a.checkpoints, a.background, a.ensemble, a.reference, a.demos, a.second, a.out)
