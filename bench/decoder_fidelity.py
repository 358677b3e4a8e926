"""How faithfully J_D draws the robot: its render at the test demos' true joints, scored by the report's silhouette
IoU against the reference renders' robot masks (the ceiling of anything taught by J(x) = J_D(J_E(x))), beside the
reference renders themselves (the silhouette method's own ceiling); and, for a G that reads a condition beside x
(model.generator_condition), G given the true joints' condition: how well G draws the robot where it is told, apart
from J_E's error.

    .venv/bin/python bench/decoder_fidelity.py runs/quick_joint/checkpoints/final.pt \
        [--decoder runs/X/checkpoints/final.pt ...] [--generator runs/Y/checkpoints/final.pt ...] \
        [--demos data/demo/human] [--out bench/results/decoder_fidelity.json]

The joint checkpoint gives the preprocessing (the workspace cut) and its own J_D (and its G, when conditioned); each
`--decoder` (a joint_decoder run's checkpoint at the same size and cut) is scored in its place, and each
`--generator` (a joint run's with a conditioned G) is scored whole. Prints a table and writes JSON (atomically).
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
from h2r.datasets.format import dataset_scene, write_json_atomic
from h2r.datasets.transforms import silhouette, to_uint8
from h2r.evaluation import images as im
from h2r.evaluation.artifacts import load_demos
from h2r.sim.stage import RobotStage
from h2r.translation.checkpoint import Checkpoint

from bench.machine import cpu_name


def render_iou(demos, empty_full: np.ndarray, size: int = 64) -> float:
    """Mean silhouette IoU of the demos' reference renders against their robot masks: the method's own ceiling."""
    empty = im.resize(empty_full[None], size)[0]
    return float(np.mean(np.concatenate([im.iou(silhouette(im.resize(d.reference, size), empty),
                                                im.resize(d.reference_mask, size, nearest=True)) for d in demos])))


def decoder_iou(model: Translator, demos, empty_full: np.ndarray, size: int = 64) -> float:
    """Mean silhouette IoU of model's J_D at each demo frame's true joints against its reference mask, the images
    pasted back into full frames and scored at `size` as the report scores G(x)."""
    lo, hi = model.joint_limits
    ious = []
    for d in demos:
        z = (d.truth["robot_joints_rad"] - lo) / (hi - lo)
        with torch.inference_mode():
            img = to_uint8(model.nets["J_D"](torch.as_tensor(z, dtype=torch.float32)))
        background = im.resize(empty_full[None], d.frames.shape[1])[0]
        full = im.paste_box(img, model.preprocess.box, background)
        empty = im.round_trip(background, model.preprocess, size)  # the empty scene as J_D's frames give it back
        ious.append(im.iou(silhouette(im.resize(full, size), empty), im.resize(d.reference_mask, size, nearest=True)))
    return float(np.mean(np.concatenate(ious)))


def generator_iou(model: Translator, demos, empty_full: np.ndarray, size: int = 64, chunk: int = 64) -> float:
    """Mean silhouette IoU of model's G given each demo frame x and the condition of its true joints (their arm
    sketch, or J_D of them), against the reference mask, scored as `decoder_iou` scores J_D."""
    lo, hi = model.joint_limits
    sketch = model.cfg.model.generator_condition == "sketch"
    ious = []
    for d in demos:
        z_all = torch.as_tensor((d.truth["robot_joints_rad"] - lo) / (hi - lo), dtype=torch.float32)
        drawn = []
        for at in range(0, len(d.frames), chunk):
            x, z = model.prepare(list(d.frames[at:at + chunk])), z_all[at:at + chunk]
            with torch.inference_mode(), model.autocast():
                drawn.append(to_uint8(model.nets["G"](x, z if sketch else model.nets["J_D"](z))))
        background = im.resize(empty_full[None], d.frames.shape[1])[0]
        full = im.paste_box(np.concatenate(drawn), model.preprocess.box, background)
        empty = im.round_trip(background, model.preprocess, size)
        ious.append(im.iou(silhouette(im.resize(full, size), empty), im.resize(d.reference_mask, size, nearest=True)))
    return float(np.mean(np.concatenate(ious)))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path, help="a joint checkpoint (its preprocessing, and its J_D)")
    p.add_argument("--decoder", type=Path, action="append", default=[], help="a joint_decoder checkpoint to score")
    p.add_argument("--generator", type=Path, action="append", default=[],
                   help="a joint checkpoint whose conditioned G to score at the true joints")
    p.add_argument("--demos", type=Path, default=ROOT / "data/demo/human")
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/decoder_fidelity.json")
    args = p.parse_args()
    model = Translator.load(args.checkpoint, device="cpu")
    demos, _ = load_demos(args.demos)
    with RobotStage(dataset_scene(model.cfg.data.robot)[0]) as stage:
        empty_full = stage.render_empty()
    size = 64
    rows = {"reference renders (the silhouette method's ceiling)": render_iou(demos, empty_full, size)}
    rows[f"J_D of {args.checkpoint}"] = decoder_iou(model, demos, empty_full, size)
    for path in args.decoder:
        model.nets["J_D"].load_state_dict(Checkpoint.read(path).network("J_D"))
        rows[f"J_D of {path}"] = decoder_iou(model, demos, empty_full, size)
    for path in args.generator:
        g_model = Translator.load(path, device="cpu")
        if not g_model.conditioned:
            raise SystemExit(f"{path}: its G reads no condition (model.generator_condition: none), so it cannot be "
                             "told the true joints")
        rows[f"G of {path}, told the true joints"] = generator_iou(g_model, demos, empty_full, size)
    print(f"J_D at the true joints, silhouette IoU against the reference masks ({args.demos}; CPU: {cpu_name()})\n")
    print("| renderer | IoU |\n|---|---|")
    for name, v in rows.items():
        print(f"| {name} | {v:.3f} |")
    write_json_atomic(args.out, {"cpu": cpu_name(), "demos": str(args.demos), "iou": rows})


if __name__ == "__main__":
    main()
