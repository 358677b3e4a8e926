"""Benchmark of the human-demonstration renderer (a script, not a test): prints a table and writes JSON.

    python bench/human_demo_speed.py [--out bench/results/human_demo_speed.json] [--demos 10]

Measures demo frames/s at 128x128 on this machine, with and without the reference UR10 renders (the reference
joints are computed either way), with 1 and 2 worker processes; then the default built-in set (20 demos and
500 random frames, 2 workers) in seconds.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from h2r.render.human_demos import render_human_demos
from h2r.sim.config import RenderConfig
from h2r.typed_config import load

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "render" / "default.yaml"


def run(cfg: RenderConfig, demos: int, random_frames: int, workers: int, reference: bool) -> dict:
    out = Path(tempfile.mkdtemp(prefix="h2r-bench-human-"))
    try:
        m = render_human_demos(cfg, out / "d", demos, random_frames, seed=0, workers=workers, progress=False,
                               reference=reference)
        return {"frames": m["run"]["frames"], "seconds": m["run"]["seconds"],
                "frames_per_s": m["run"]["frames"] / m["run"]["seconds"]}
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("bench/results/human_demo_speed.json"))
    ap.add_argument("--demos", type=int, default=10)
    args = ap.parse_args()
    cfg = load(RenderConfig, CONFIG, ["size=128"])
    rows = {}
    for workers in (1, 2):
        for reference in (True, False):
            rows[f"{workers} worker(s), {'with' if reference else 'without'} reference"] = run(
                cfg, args.demos, 0, workers, reference)
    rows["default set: 20 demos + 500 random frames, 2 workers"] = run(cfg, 20, 500, 2, True)
    print(f"{'run':<55} {'frames':>7} {'seconds':>8} {'frames/s':>9}")
    for name, r in rows.items():
        print(f"{name:<55} {r['frames']:>7} {r['seconds']:>8.1f} {r['frames_per_s']:>9.1f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"machine": platform.processor() or platform.machine(), "size": 128,
                                    "results": rows}, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
