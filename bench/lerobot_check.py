"""Our LeRobot datasets, read by LeRobot's own reader: `lerobot-dataset==0.4.4` (LeRobot's dataset code alone), in
the project's own environment (`make install` puts it there, beside Hugging Face's `datasets`: ours is
h2r.datasets), opens the dataset `python -m conversion lerobot` writes from converted demos, offline, from a folder
outside the checkout; every frame it gives is compared with ours: states, actions, time stamps and indices exactly,
images against our own decoding of the same video. Prints a table and writes JSON.

    .venv/bin/python bench/lerobot_check.py [--converted runs/converted] [--images both]
        [--venv DIR] [--out bench/results/lerobot_check.json] [--data-file-mb MB --video-file-mb MB]

LeRobot decodes videos with torchcodec (torchvision 0.29 has no video reader left for its `pyav` fallback), which
needs FFmpeg's shared libraries (Debian's libavcodec59 and its kin; make install installs them where missing).
`--venv DIR` reads in another environment instead, made there on first use (`pip install torch==2.14.1
torchvision==0.29.1 lerobot-dataset==0.4.4 torchcodec==0.17.0`). `lerobot` itself is not used: its releases pin
torch < 2.11.
"""

from __future__ import annotations

import argparse
import ctypes.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion.lerobot import export
from h2r.datasets.format import write_json_atomic
from h2r.datasets.video import read_video

from bench.machine import cpu_name

PACKAGES = ["torch==2.14.1", "torchvision==0.29.1", "lerobot-dataset==0.4.4", "torchcodec==0.17.0"]
FFMPEG = ["libavcodec59", "libavformat59", "libavutil57", "libswscale6", "libswresample4", "libavdevice59",
          "libavfilter8"]


def ensure_env(venv: Path | None) -> Path:
    """The Python that runs LeRobot's reader: this environment's (None), or `venv`'s, made on first use."""
    py = Path(sys.executable) if venv is None else venv / "bin" / "python"
    probe = [str(py), "-c", "import ledataset.datasets.lerobot_dataset, torchcodec.decoders"]
    if venv is None:
        r = subprocess.run(probe, capture_output=True, text=True, cwd=tempfile.gettempdir())
        if r.returncode != 0:
            raise SystemExit(f"LeRobot's reader does not import in this environment (run make install):\n"
                             f"{r.stderr[-2000:]}")
        return py
    if py.is_file() and subprocess.run(probe, capture_output=True, cwd=tempfile.gettempdir()).returncode == 0:
        return py
    if ctypes.util.find_library("avcodec") is None:
        print(f"installing FFmpeg's shared libraries for torchcodec (apt-get: {' '.join(FFMPEG)})", file=sys.stderr)
        subprocess.run(["apt-get", "install", "-y", "-qq", *FFMPEG], check=True, stdout=subprocess.DEVNULL)
    if not py.is_file():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    print(f"installing {' '.join(PACKAGES)} into {venv} (about 2 minutes)", file=sys.stderr)
    subprocess.run([str(py), "-m", "pip", "install", "-q", *PACKAGES], check=True)
    r = subprocess.run(probe, capture_output=True, text=True, cwd=tempfile.gettempdir())
    if r.returncode != 0:
        raise SystemExit(f"{venv}: LeRobot's reader does not import there:\n{r.stderr[-2000:]}")
    return py


def main(converted: Path, images: str, venv: Path, out: Path, data_mb: float = 100.0, video_mb: float = 200.0) -> dict:
    py = ensure_env(venv)
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(tmp) / "dataset"
        t0 = time.perf_counter()
        info = export(converted, ds, images=images, progress=False, data_mb=data_mb, video_mb=video_mb)
        export_s = time.perf_counter() - t0
        dump = Path(tmp) / "read.npz"
        env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
        t0 = time.perf_counter()
        # From a folder outside the checkout: there, `datasets` is Hugging Face's (inside it, the folder datasets/).
        subprocess.run([str(py), str(ROOT / "bench/lerobot_reader.py"), str(ds), str(dump)], check=True, env=env,
                       cwd=tmp)
        read_s = time.perf_counter() - t0
        got = dict(np.load(dump))
        # every data file in (chunk, file) order: the episodes in order, however the export split them
        files = sorted((ds / "data").glob("chunk-*/file-*.parquet"))
        parts = [pq.read_table(f).to_pydict() for f in files]
        data = {k: [v for part in parts for v in part[k]] for k in parts[0]}
        rows = {"codebase_version": str(got["codebase_version"]), "video_backend": str(got["video_backend"]),
                "frames": int(info["total_frames"]), "episodes": int(info["total_episodes"]),
                "frames_read": int(len(got["index"])), "fps": float(got["fps"]), "data_files": len(files),
                "export_s": export_s,
                "read_s": read_s}
        for key in ("observation.state", "action"):
            rows[f"{key}_max_abs_diff"] = float(np.abs(got[key.replace(".", "__")] - np.array(data[key])).max())
        rows["timestamp_max_abs_diff_s"] = float(np.abs(got["timestamp"] - np.array(data["timestamp"])).max())
        rows["indices_equal"] = all(np.array_equal(got[k], np.array(data[k]))
                                    for k in ("episode_index", "frame_index", "index"))
        for key, feat in info["features"].items():
            if feat["dtype"] != "video":
                continue
            videos = sorted((ds / "videos" / key).glob("chunk-*/file-*.mp4"))
            ours = np.stack([f for v in videos for f in read_video(v)])
            rows[f"{key}_video_files"] = len(videos)
            theirs = got[key.replace(".", "__")]
            d = np.abs(theirs.astype(int) - ours[: len(theirs)].astype(int))
            rows[f"{key}_frames_in_video"] = int(len(ours))
            rows[f"{key}_mean_abs_diff_255"] = float(d.mean())
            rows[f"{key}_max_abs_diff_255"] = int(d.max())
    result = {"machine": cpu_name(), "converted": str(converted), "images": images, "packages": PACKAGES,
              "data_files_size_in_mb": data_mb, "video_files_size_in_mb": video_mb, **rows}
    write_json_atomic(out, result)
    print("| check | value |\n|---|---|")
    for k, v in rows.items():
        print(f"| {k} | {v:.6g} |" if isinstance(v, float) else f"| {k} | {v} |")
    print(f"wrote {out}")
    return result


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--converted", type=Path, default=ROOT / "runs/converted", help="a convert.py output folder")
    p.add_argument("--images", default="both", choices=["render", "translated", "both"])
    p.add_argument("--venv", type=Path, help="another environment to read in (default: this one)")
    p.add_argument("--out", type=Path, default=ROOT / "bench/results/lerobot_check.json")
    p.add_argument("--data-file-mb", type=float, default=100.0, help="the export's data file limit (small: split)")
    p.add_argument("--video-file-mb", type=float, default=200.0, help="the export's video file limit")
    a = p.parse_args()
    main(a.converted, a.images, a.venv, a.out, a.data_file_mb, a.video_file_mb)
