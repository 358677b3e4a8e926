"""Artifact report speed: `evaluate.py report` on 1,000 demo frames for two models, end to end.

    .venv/bin/python bench/report_speed.py --out bench/results/report_speed.json

Needs `make demo` first (the demos, the trained model and its judge). The two models are the `make demo` run's
final checkpoint and its step-1000 checkpoint; the frames are the built-in demos (all splits: the test split alone
has about 250 frames). The time includes loading, every metric, the plots, grids and videos, and the report.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.evaluation.run_report import ReportOptions, run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "bench/results/report_speed.json")
    ap.add_argument("--run", type=Path, default=ROOT / "runs/quick_joint")
    ap.add_argument("--demos", type=Path, default=ROOT / "data/demo/human")
    ap.add_argument("--judge", type=Path, default=ROOT / "runs/judge/judge.pt")
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    models = [f"final={args.run / 'checkpoints/final.pt'}", f"step_1000={args.run / 'checkpoints/step_0001000.pt'}"]
    missing = [m.split("=", 1)[1] for m in models if not Path(m.split("=", 1)[1]).is_file()]
    if missing or not args.judge.is_file():
        sys.exit(f"missing {missing or args.judge}: run `make demo` first")
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        run(models, args.demos, Path(tmp) / "report",
            ReportOptions(split="all", max_frames=args.frames, judge=args.judge, progress=False))
        seconds = time.perf_counter() - t
        metrics = json.loads((Path(tmp) / "report/metrics.json").read_text())
    frames = int(metrics["models"][0]["metrics"]["frames"])
    row = {"frames_per_model": frames, "models": len(models), "seconds": seconds,
           "frames_per_s": frames * len(models) / seconds, "threads": args.threads, "image_size": metrics["image_size"]}
    print("| frames per model | models | seconds | model-frames/s |")
    print("|---|---|---|---|")
    print(f"| {frames} | {len(models)} | {seconds:.1f} | {row['frames_per_s']:.1f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(row, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
