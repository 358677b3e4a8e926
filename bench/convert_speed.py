"""Conversion speed: J_E inference alone, and convert.py end to end, with and without the robot videos.

    .venv/bin/python bench/convert_speed.py --out bench/results/convert_speed.json
    .venv/bin/python bench/convert_speed.py --checkpoint runs/quick_joint/checkpoints/final.pt

The 128 px model is the quick joint config (configs/quick_joint.yaml) built at 128 x 128 with fresh weights:
speed does not depend on what the weights are, and it needs no training run. With --checkpoint (default: the
`make demo` run, when it exists) that trained model is timed as well, at its own size. The input is one H.264
video at 128 x 128 made of the built-in human demos (rendered first if missing), as a user's video would be.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion.inference import Translator
from h2r.conversion.pipeline import ConvertOptions, convert_sequence
from h2r.conversion.routes import BuiltRoute, RouteSpec, build
from h2r.datasets.sequences import open_sequences
from h2r.datasets.transforms import Silhouette
from h2r.datasets.video import write_video
from h2r.robot.assets import robot_spec
from h2r.sim.config import RenderConfig
from h2r.sim.stage import RobotStage
from h2r.translation import checkpoint as ckpt_io
from h2r.translation.model_base import build_decoder, build_encoder, build_generator
from h2r.translation.train_config import TrainConfig

from h2r import typed_config


def fresh_checkpoint(size: int, folder: Path) -> Path:
    """A joint checkpoint of the quick config at `size` px with freshly initialised weights."""
    # G without its levers: the sketch and the composite need a trained run's geometry and empty scene
    cfg = typed_config.load(TrainConfig, ROOT / "configs/quick_joint.yaml",
                            [f"--data.load_size={size}", f"--data.crop_size={size}",
                             "--model.generator_condition=none", "--model.generator_composite=false"])
    spec = robot_spec("ur10")
    rc = RenderConfig()
    lower, upper = zip(*rc.robot.joint_limits, strict=True)
    torch.manual_seed(0)
    nets = {"G": build_generator(cfg, robot_side=True), "J_E": build_encoder(cfg, 6), "J_D": build_decoder(cfg, 6)}
    with RobotStage(rc) as stage:  # the empty scene a silhouette J_E reads against, as a trained one stores it
        empty = stage.render_empty()
    silhouettes = {"kind": "silhouette", "threshold": Silhouette.threshold, "background": torch.from_numpy(empty)} \
        if cfg.model.encoder_input == "silhouette" else None
    return ckpt_io.save(folder / f"fresh_{size}.pt", {
        "mode": "joint", "step": 0, "config": typed_config.to_dict(cfg), "robot": "ur10",
        "joints": {"names": list(spec.joint_names), "lower": list(lower), "upper": list(upper)},
        "preprocess": {"load_size": size, "crop_size": size, "square": "center_crop", "interpolation": "area",
                       "range": [-1, 1]},
        "render_config": typed_config.to_dict(rc), "networks": {k: v.state_dict() for k, v in nets.items()},
        **({"encoder_input": silhouettes} if silhouettes else {})})


def input_video(folder: Path, frames: int, demos: Path) -> Path:
    seqs = open_sequences(demos, split="all", random_frames=False)
    pool = [s.frame(i) for s in seqs for i in range(len(s))]
    path = folder / "demo_128.mp4"
    write_video(path, [pool[i % len(pool)] for i in range(frames)], fps=15)
    return path


def time_encoder(model: Translator, video: Path, batch: int, repeats: int) -> dict:
    """J_E alone on preprocessed frames (no decoding), frames/s: the median of `repeats` passes."""
    frames = list(open_sequences(video, decode=True)[0].frames())
    x = [model.prepare(frames[i:i + batch]) for i in range(0, len(frames), batch)]
    enc = model.nets["J_E"]
    rates = []
    with torch.inference_mode(), model.autocast():
        enc(x[0], fp32_head=True)  # warm-up
        for _ in range(repeats):
            t = time.perf_counter()
            for xb in x:
                enc(xb, fp32_head=True)
            rates.append(len(frames) / (time.perf_counter() - t))
    return {"fps_median": float(np.median(rates)), "fps_all": rates}


def time_convert(built: BuiltRoute, out: Path, videos: bool) -> dict:
    r = convert_sequence(built.route, built.sequences[0], out, ConvertOptions(videos=videos, progress=False),
                         built.stage, built.scene)
    return {"frames": r["frames"], "fps": r["frames"] / r["timings"]["total_s"], **r["timings"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "bench/results/convert_speed.json")
    ap.add_argument("--checkpoint", type=Path, default=ROOT / "runs/quick_joint/checkpoints/final.pt")
    ap.add_argument("--demos", type=Path, default=ROOT / "data/demo/human")
    ap.add_argument("--frames", type=int, default=900)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    if not (args.demos / "dataset.json").is_file():
        sys.exit(f"{args.demos}: no human demos; run `make demo` (or python -m render human-demos) first")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        video = input_video(tmp, args.frames, args.demos)
        models = {"quick config at 128 px, G without its levers (fresh weights)": fresh_checkpoint(128, tmp)}
        if args.checkpoint.is_file():
            models[f"{args.checkpoint} (trained)"] = args.checkpoint
        for label, path in models.items():
            for precision in ("bf16", "fp32"):
                # the route as convert.py builds it (conversion/routes.py)
                spec = RouteSpec(checkpoint=path, device="cpu", precision=precision).resolved()
                built = build(spec, video, lambda: open_sequences(video, decode=False), quiet=True)
                model = built.route.model
                try:
                    enc = time_encoder(model, video, 16, args.repeats)
                    plain = time_convert(built, tmp / "plain", False)
                    full = time_convert(built, tmp / "full", True)
                finally:
                    built.close()
                rows.append({"model": label, "size": model.preprocess.crop_size, "precision": precision,
                             "encoder_fps": enc, "end_to_end": plain, "with_videos": full})
                print(f"{label} {precision}: J_E {enc['fps_median']:.0f} frames/s; end to end "
                      f"{plain['fps']:.1f} frames/s; with videos {full['fps']:.1f} frames/s", flush=True)
    print(f"\n{args.frames} frames of a 128x128 H.264 video, {args.threads} threads, batches of 16")
    print("| model | px | precision | J_E alone (frames/s) | end to end, trajectory (frames/s) | "
          "with G(x), J(x), re-render videos (frames/s) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['model']} | {r['size']} | {r['precision']} | {r['encoder_fps']['fps_median']:.0f} | "
              f"{r['end_to_end']['fps']:.1f} | {r['with_videos']['fps']:.1f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"frames": args.frames, "threads": args.threads, "rows": rows}, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
