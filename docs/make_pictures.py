"""Every picture the README and docs show, made again from `make demo`'s outputs: `make pictures`.

    .venv/bin/python docs/make_pictures.py [--runs runs] [--demos data/demo/human]

PICTURES names each one and what it is made from; tests/test_pictures.py fails when a README or docs page shows a
picture that is missing or that this command does not make, so none is left from an older state of the code.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.conversion.outputs import panel  # noqa: E402
from h2r.datasets.human_demos import load_truth, read_manifest, sequence_dir  # noqa: E402
from h2r.datasets.images import read_image, write_png_atomic  # noqa: E402
from h2r.datasets.sequences import image_files  # noqa: E402
from h2r.datasets.video import read_video  # noqa: E402

PICTURES = {
    "convert_side_by_side.png": "the first converted test demo of the joint route (RUNS/converted): three frames of "
                                "its side_by_side.mp4",
    "replay.png": "the physics replays of the report (RUNS/report/videos/*_replay.mp4): each route on the first "
                  "test demo",
    "report.png": "RUNS/report/index.html in Chromium (headless), its top 1500 px",
    "human_demo.png": "the first test demo of DEMOS at each phase, its keypoints drawn, over its reference robot "
                      "render",
}


def _frames(path: Path, picks: list[float]) -> list[np.ndarray]:
    frames = list(read_video(path))
    return [frames[min(len(frames) - 1, round(p * (len(frames) - 1)))] for p in picks]


def side_by_side(runs: Path, out: Path) -> None:
    index = json.loads((runs / "converted" / "index.json").read_text())
    first = runs / "converted" / index["sequences"][0]["name"] / "side_by_side.mp4"
    rows = _frames(first, [0.25, 0.45, 0.7])
    tiles = np.concatenate([cv2.resize(r, (768, round(r.shape[0] * 768 / r.shape[1])), interpolation=cv2.INTER_AREA)
                            for r in rows])
    write_png_atomic(out, tiles[:, :, ::-1])


def replays(runs: Path, out: Path) -> None:
    metrics = json.loads((runs / "report" / "metrics.json").read_text())
    first = metrics["demos"][0]["name"]
    rows = []
    for video in sorted((runs / "report" / "videos").glob(f"*_{first}_replay.mp4")):
        model = video.name[: -len(f"_{first}_replay.mp4")]
        frames = _frames(video, [0.0, 0.2, 0.35, 0.55, 0.75, 1.0])
        tiles = [cv2.resize(f, (160, 160), interpolation=cv2.INTER_AREA) for f in frames]
        tiles[0] = panel(tiles[0], 160, model)
        rows.append(np.concatenate(tiles, axis=1))
    if not rows:
        raise SystemExit(f"{runs / 'report' / 'videos'}: no physics replay videos of {first}; run make demo first")
    write_png_atomic(out, np.concatenate(rows)[:, :, ::-1])


def report(runs: Path, out: Path) -> None:
    browser = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if browser is None:
        raise SystemExit("the report's picture needs Chromium (make install installs Debian's chromium)")
    page = (runs / "report" / "index.html").resolve()
    with tempfile.TemporaryDirectory() as tmp:
        shot = Path(tmp) / "shot.png"
        subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                        "--disable-background-networking", "--disable-component-update", "--no-first-run",
                        f"--user-data-dir={tmp}/profile", "--window-size=1200,1500", f"--screenshot={shot}",
                        page.as_uri()], check=True, capture_output=True, timeout=120)
        write_png_atomic(out, cv2.imread(str(shot)))


def human_demo(demos: Path, out: Path) -> None:
    manifest = read_manifest(demos)
    name = manifest["splits"]["test"][0]
    truth = load_truth(demos, name)
    folder = sequence_dir(demos, name)
    rgb, ref = image_files(folder / "rgb"), image_files(folder / "reference" / "rgb")
    phases = manifest["phases"]
    picks = [int(np.flatnonzero(truth["phase"] == k)[len(np.flatnonzero(truth["phase"] == k)) // 2])
             for k in range(len(phases))] + [len(rgb) - 1]
    top, bottom = [], []
    for i in picks:
        img = np.ascontiguousarray(cv2.resize(read_image(rgb[i]), (256, 256), interpolation=cv2.INTER_NEAREST))
        s = 256 / read_image(rgb[i]).shape[0]
        for (u, v), seen in zip(truth["keypoints_2d"][i], truth["keypoints_visible"][i], strict=True):
            if seen:
                cv2.circle(img, (round(u * s), round(v * s)), 3, (255, 220, 0), -1, cv2.LINE_AA)
        top.append(panel(img, 256, phases[truth["phase"][i]]))
        bottom.append(cv2.resize(read_image(ref[i]), (256, 256), interpolation=cv2.INTER_NEAREST))
    write_png_atomic(out, np.concatenate([np.concatenate(top, 1), np.concatenate(bottom, 1)])[:, :, ::-1])


MAKERS = {"convert_side_by_side.png": lambda a: side_by_side(a.runs, ROOT / "docs/convert_side_by_side.png"),
          "replay.png": lambda a: replays(a.runs, ROOT / "docs/replay.png"),
          "report.png": lambda a: report(a.runs, ROOT / "docs/report.png"),
          "human_demo.png": lambda a: human_demo(a.demos, ROOT / "docs/human_demo.png")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=ROOT / "runs")
    ap.add_argument("--demos", type=Path, default=ROOT / "data/demo/human")
    ap.add_argument("--only", choices=sorted(PICTURES), action="append", help="make only these")
    args = ap.parse_args()
    for name in args.only or PICTURES:
        MAKERS[name](args)
        print(ROOT / "docs" / name)


if __name__ == "__main__":
    main()
