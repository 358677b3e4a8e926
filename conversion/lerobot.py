"""Converted demos -> a LeRobot dataset (format v3.0), the format robot-learning code reads (`LeRobotDataset`).

    python -m conversion lerobot converted/ --out lerobot_ds/ --task "pick up the block and place it"

Every converted demo (a folder `convert.py` wrote: trajectory.json and its videos) becomes one episode:
- `observation.state` [7] float32: the UR10's joint angles in radians at each frame, named as the URDF names them,
  then `gripper` (0 open .. 1 closed, the trajectory's gripper state: conversion/gripper.py says how each route
  estimates it).
- `action` [7] float32: the next frame's joint and gripper command, the position the arm is sent to next (the last
  frame holds its own). Absolute joint positions, the convention of LeRobot's position-controlled arms, because a
  trajectory is a path of positions; a velocity or delta action is one subtraction away and depends on the
  controller.
- `observation.images.render` (the robot re-rendered executing the trajectory, render.mp4) and/or
  `observation.images.translated` (the joint route's G(x), G.mp4): H.264 MP4.
Episodes go into one data file and one video file per camera until a file reaches LeRobot's limits (100 and 200 MB,
`--data-file-mb`, `--video-file-mb`, recorded in meta/info.json); the next episode starts the next file (1,000 files
to a chunk), as LeRobot's own writer splits. The export streams: it holds one decoded frame per camera, not the
videos.
- `timestamp`, `frame_index`, `episode_index`, `index`, `task_index`.
A trajectory written before the gripper (format version 1) is refused: an export mixes no episodes without one.
`meta/episodes/` also records each episode's grasp and release events (`h2r/events`).

The dataset's clock is one frame rate for all episodes (`fps`, by default the demos' source rate). A trajectory
that conversion slowed down to respect the robot's limits (`time_scale` > 1) keeps its own timing: it is resampled
at `fps` along its time stamps (joints linearly, frames the nearest), so an episode lasts as long as the robot takes.
`meta/episodes/` records, per episode, the demo, its source video, the route and what made it (the checkpoint with
its SHA-256, or the estimator and mapping), beside LeRobot's own columns; `meta/stats.json` holds the statistics
LeRobot's normalisation reads (min, max, mean, std, count, q01-q99; images per channel in [0, 1]).

The dataset is built under a temporary name beside `--out` and renamed into place when whole; an `--out` that is
not empty is refused. Bad input names the demo and the frame (a joint that is not a finite angle, a video with fewer
frames than its trajectory, frames of another size).
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from h2r.conversion import outputs
from h2r.datasets import format as fmt
from h2r.datasets.output_lock import output_lock
from h2r.datasets.video import VideoWriter, read_video
from tqdm import tqdm

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000
# camera source -> (feature key, the converted file it comes from)
CAMERAS = {"render": ("observation.images.render", "render.mp4"),
           "translated": ("observation.images.translated", "G.mp4")}
IMAGES = {"render": ("render",), "translated": ("translated",), "both": ("render", "translated")}
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
DATA_FILE_MB = 100  # LeRobot's default limits (meta/info.json's data_files_size_in_mb, video_files_size_in_mb):
VIDEO_FILE_MB = 200  # a file that has reached one takes no further episode; the next goes to the next file


class ExportError(ValueError):
    """A converted folder that cannot become an episode, or an --out that cannot take a dataset."""


@dataclass
class Episode:
    name: str
    folder: Path
    q: np.ndarray  # [N, dof] radians at the trajectory's own time stamps
    gripper: np.ndarray  # [N] 0 open .. 1 closed
    t: np.ndarray  # [N] seconds (the trajectory's, slowed where conversion scaled time)
    names: list[str]
    source_fps: float
    meta: dict  # trajectory.json

    def resample(self, fps: float) -> tuple[np.ndarray, np.ndarray]:
        """(joints and gripper [M, dof + 1] at k / fps, the source frame [M] shown at each) for k while k / fps is
        within it: joints interpolated linearly, the gripper (a switch) and the frame taken from the nearest."""
        n = int(np.floor(self.t[-1] * fps + 1e-3)) + 1  # time_s is rounded to the microsecond
        times = np.arange(n) / fps
        q = np.stack([np.interp(times, self.t, self.q[:, j]) for j in range(self.q.shape[1])], axis=1)
        frame = np.clip(np.round(np.interp(times, self.t, np.arange(len(self.t)))).astype(int), 0, len(self.t) - 1)
        return np.concatenate([q, self.gripper[frame, None]], axis=1), frame


def read_episode(folder: Path) -> Episode:
    """One converted demo, checked: finite joints, increasing time stamps."""
    path = folder / "trajectory.json"
    traj = outputs.read_trajectory(path)  # checks the kind, the format version and that every angle is finite
    meta = traj["meta"]
    t = np.asarray(meta.get("time_s") or [], float)
    if len(t) != len(traj["q"]):
        raise ExportError(f"{path}: expected one time stamp per frame (time_s), found {len(t)} for "
                          f"{len(traj['q'])} frames")
    back = np.flatnonzero(np.diff(t) <= 0)
    if len(back):
        i = int(back[0]) + 1
        raise ExportError(f"{path}: expected time stamps (time_s) that increase from frame to frame, found "
                          f"{t[i]:g} s at frame {i} after {t[i - 1]:g} s at frame {i - 1}")
    if traj["gripper"] is None:
        raise ExportError(f"{path}: no gripper state (a trajectory of format version {meta.get('format_version')}, "
                          "written before conversion gave one); convert the demo again")
    return Episode(folder.name, folder, traj["q"], traj["gripper"], t, traj["names"],
                   float(meta.get("source_fps") or traj["fps"]), meta)


def converted_folders(converted: Path) -> list[Path]:
    """The demo folders of a convert.py output, in its index.json's order (else every folder with a trajectory);
    each one inside `converted` (a symlink out of it is refused, as convert.py refuses one on output)."""
    index = converted / "index.json"
    if index.is_file():
        entries = fmt.read_json(index, "index").get("sequences", [])
        folders = [converted / fmt.plain_name(e.get("name"), "a sequence's name", index) for e in entries]
    else:
        folders = sorted(p.parent for p in converted.glob("*/trajectory.json"))
    if not folders:
        raise ExportError(f"{converted}: expected convert.py's output (an index.json, or folders holding "
                          "trajectory.json), found none")
    for f in folders:
        fmt.inside(f, converted, f"{converted}: the converted demo '{f.name}'")
    return folders


def _stats(x: np.ndarray, axis=0) -> dict:
    """LeRobot's per-feature statistics of x [N, ...] over `axis`."""
    x = np.asarray(x, np.float64)
    out = {"min": x.min(axis), "max": x.max(axis), "mean": x.mean(axis), "std": x.std(axis),
           "count": np.array([x.shape[0]])}
    for q, v in zip(QUANTILES, np.quantile(x, QUANTILES, axis=axis), strict=True):
        out[f"q{round(q * 100):02d}"] = v
    return out


class _ImageStats:
    """Per-channel statistics in [0, 1] of uint8 frames, shaped [3, 1, 1] as LeRobot keeps them, from a 256-bin
    histogram per channel streamed over every frame: the same min, max, mean, std and (linearly interpolated)
    quantiles as numpy over all the pixels, in constant memory."""

    def __init__(self):
        self.hist = np.zeros((3, 256), np.int64)
        self.frames = 0

    def add(self, frame: np.ndarray) -> None:
        for c in range(3):
            self.hist[c] += np.bincount(frame[..., c].ravel(), minlength=256)
        self.frames += 1

    def result(self) -> dict:
        v = np.arange(256) / 255.0
        out: dict[str, list] = {}
        for h in self.hist:
            n = int(h.sum())
            mean = float((h * v).sum() / n)
            cum = np.cumsum(h)
            row = {"min": float(v[np.flatnonzero(h)[0]]), "max": float(v[np.flatnonzero(h)[-1]]), "mean": mean,
                   "std": float(np.sqrt((h * (v - mean) ** 2).sum() / n))}
            for q in QUANTILES:
                pos = q * (n - 1)
                lo = int(np.floor(pos))
                # the lo-th and next smallest pixel values (0-based order statistics)
                a, b = (float(v[np.searchsorted(cum, k, side="right")]) for k in (lo, min(lo + 1, n - 1)))
                row[f"q{round(q * 100):02d}"] = a + (pos - lo) * (b - a)
            for k, x in row.items():
                out.setdefault(k, []).append(x)
        return {k: np.array(x).reshape(3, 1, 1) for k, x in out.items()} | {"count": np.array([self.frames])}


def _jsonable(stats: dict) -> dict:
    return {k: {s: np.asarray(v).tolist() for s, v in d.items()} for k, d in stats.items()}


def _shown_frames(ep: Episode, camera: str, shown: np.ndarray):
    """The frames of the episode's `camera` video at the source indices `shown` (non-decreasing), streamed: one
    decoded frame held at a time. The video must hold a frame for every trajectory frame."""
    path = ep.folder / CAMERAS[camera][1]
    if not path.is_file():
        raise ExportError(f"{ep.folder}: --images {camera} needs {path.name}, found none (convert with videos)")
    frames, current, frame = read_video(path), -1, None

    def advance():
        nonlocal current, frame
        try:
            frame = next(frames)
        except StopIteration:
            raise ExportError(f"{path}: {current + 1} frames, fewer than the trajectory's {len(ep.q)} (frame "
                              f"{current + 1} is missing): expected one video frame per trajectory frame") from None
        current += 1

    for i in shown:
        while current < i:
            advance()
        yield path, frame
    while current < len(ep.q) - 1:
        advance()


def _next_file(chunk: int, file: int) -> tuple[int, int]:
    """The (chunk, file) index after (chunk, file): CHUNKS_SIZE files to a chunk, as LeRobot's writer counts."""
    return (chunk + 1, 0) if file + 1 >= CHUNKS_SIZE else (chunk, file + 1)


def _write_table(path: Path, table: pa.Table) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)


def _hf_features(dof: int) -> bytes:
    """The `huggingface` schema metadata LeRobot's own writer puts on its data files (the features of each column)."""
    value = {"dtype": "float32", "_type": "Value"}
    vec = {"feature": value, "length": dof, "_type": "List"}
    feats = {"observation.state": vec, "action": vec, "timestamp": value,
             **{k: {"dtype": "int64", "_type": "Value"} for k in ("frame_index", "episode_index", "index",
                                                                  "task_index")}}
    return json.dumps({"info": {"features": feats}}).encode()


def _tasks_table(tasks: list[str]) -> pa.Table:
    """meta/tasks.parquet as pandas writes it: the task strings are the index, `task_index` the one column."""
    pandas = {"index_columns": ["__index_level_0__"],
              "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode", "numpy_type": "object",
                                  "metadata": {"encoding": "UTF-8"}}],
              "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                           "numpy_type": "int64", "metadata": None},
                          {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
                           "numpy_type": "object", "metadata": None}],
              "attributes": {}, "creator": {"library": "pyarrow", "version": pa.__version__}}
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()),
                      "__index_level_0__": pa.array(tasks, pa.string())})
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas).encode()})


def check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        what = "a LeRobot dataset" if (out / "meta" / "info.json").is_file() else "files"
        raise ExportError(f"{out}: holds {what} already; choose another --out or delete it (a dataset is never "
                          "written over another)")


def _remove_dead_temporaries(out: Path) -> None:
    """The `.{out}.tmp-PID` folders of exports that were killed (their process is gone): removed."""
    for stale in out.parent.glob(f".{out.name}.tmp-*"):
        pid = stale.name.rsplit("-", 1)[-1]
        if not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
            continue  # that export is still running
        except ProcessLookupError:
            shutil.rmtree(stale, ignore_errors=True)
        except PermissionError:
            continue  # another user's live process


def export(converted: Path, out: Path, task: str = "pick up the block and place it", images: str = "render",
           fps: float | None = None, progress: bool = True, data_mb: float = DATA_FILE_MB,
           video_mb: float = VIDEO_FILE_MB) -> dict:
    """Write the LeRobot dataset of every demo under `converted` to `out` (atomically); returns its info.json.
    Data and video files are split at `data_mb` and `video_mb` (LeRobot's defaults, recorded in info.json)."""
    converted, out = Path(converted), Path(out)
    for name, value in (("--data-file-mb", data_mb), ("--video-file-mb", video_mb)):
        if not (np.isfinite(value) and value > 0):
            raise ExportError(f"{name} must be a positive size in MB, found {value}")
    if images not in IMAGES:
        raise ExportError(f"--images must be one of {list(IMAGES)}, found {images!r}")
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise ExportError(f"--fps must be a positive frame rate, found {fps}")
    check_out(out)
    # A convert.py still writing `converted` holds its lock: read only what is whole (refused while it runs).
    with output_lock(converted, "a LeRobot export reading it"):
        episodes = [read_episode(f) for f in converted_folders(converted)]
    names = [*episodes[0].names, outputs.GRIPPER]
    for ep in episodes[1:]:
        if [*ep.names, outputs.GRIPPER] != names:
            raise ExportError(f"{ep.folder}: joints {ep.names}, the first demo's are {names[:-1]}: one dataset is one "
                              "robot")
    if fps is None:
        rates = sorted({ep.source_fps for ep in episodes})
        if len(rates) > 1:
            raise ExportError(f"{converted}: the demos were filmed at {rates} frames/s; a LeRobot dataset has one "
                              "clock: give --fps N")
        fps = rates[0]
    cams = IMAGES[images]
    _remove_dead_temporaries(out)
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        info = _write(episodes, tmp, task, cams, float(fps), names, progress, data_mb, video_mb)
        if out.exists():
            out.rmdir()  # empty (check_out)
        os.replace(tmp, out)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if fmt.out_of_space(exc):
            raise ExportError(fmt.no_space_message(out, exc=exc)) from exc
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return info




class _Videos:
    """One camera's video files: episodes streamed into the current file, the next file begun once it holds
    `limit` bytes (LeRobot's rule: an episode is never split across files)."""

    def __init__(self, root: Path, key: str, fps: float, limit: int):
        self.root, self.key, self.fps, self.limit = root, key, fps, limit
        self.chunk, self.file, self.writer = 0, 0, None

    def begin_episode(self) -> None:
        if self.writer is not None and self.writer.bytes >= self.limit:
            self.writer.close()
            self.writer = None
            self.chunk, self.file = _next_file(self.chunk, self.file)
        if self.writer is None:
            path = self.root / f"videos/{self.key}/chunk-{self.chunk:03d}/file-{self.file:03d}.mp4"
            path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = VideoWriter(path, self.fps)

    @property
    def start(self) -> float:
        """Where the next frame lies in the current file, in seconds."""
        return self.writer.frames / self.fps

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()

    def abort(self) -> None:
        if self.writer is not None:
            self.writer.abort()


class _Data:
    """The data files: each episode's rows appended to the current Parquet file, the next file begun once it holds
    `limit` bytes on disk."""

    def __init__(self, root: Path, dof: int, limit: int):
        self.root, self.dof, self.limit = root, dof, limit
        self.chunk, self.file, self.writer, self.path = 0, 0, None, None

    def append(self, table: pa.Table) -> tuple[int, int]:
        """Write one episode's rows; returns the (chunk, file) they went to."""
        if self.writer is not None and self.path.stat().st_size >= self.limit:
            self.writer.close()
            self.writer = None
            self.chunk, self.file = _next_file(self.chunk, self.file)
        if self.writer is None:
            self.path = self.root / f"data/chunk-{self.chunk:03d}/file-{self.file:03d}.parquet"
            self.path.parent.mkdir(parents=True, exist_ok=True)
            schema = table.schema.with_metadata({b"huggingface": _hf_features(self.dof)})
            self.writer = pq.ParquetWriter(self.path, schema)
        self.writer.write_table(table.replace_schema_metadata(self.writer.schema.metadata))
        return self.chunk, self.file

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def _write(episodes: list[Episode], root: Path, task: str, cams: tuple[str, ...], fps: float, names: list[str],
           progress: bool, data_mb: float = DATA_FILE_MB, video_mb: float = VIDEO_FILE_MB) -> dict:
    """The dataset, episode by episode: memory holds one decoded frame per camera and the image statistics'
    histograms, not the videos."""
    dof = len(names)
    plans = [ep.resample(fps) for ep in episodes]
    total = sum(len(q) for q, _ in plans)
    image_stats = {c: _ImageStats() for c in cams}
    videos = {c: _Videos(root, CAMERAS[c][0], fps, int(video_mb * 2**20)) for c in cams}
    data = _Data(root, dof, int(data_mb * 2**20))
    states, actions, ep_rows, index = [], [], [], 0
    sizes: dict[str, tuple[int, int]] = {}
    try:
        for e, (ep, (q, shown)) in enumerate(tqdm(list(zip(episodes, plans, strict=True)), desc="episodes",
                                                  unit="demo", disable=not progress)):
            n = len(q)
            action = np.concatenate([q[1:], q[-1:]])
            frame_index = np.arange(n)
            chunk, file = data.append(pa.table({
                "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(q.astype(np.float32).reshape(-1)),
                                                                       dof),
                "action": pa.FixedSizeListArray.from_arrays(pa.array(action.astype(np.float32).reshape(-1)), dof),
                "timestamp": pa.array((frame_index / fps).astype(np.float32), pa.float32()),
                "frame_index": pa.array(frame_index, pa.int64()),
                "episode_index": pa.array(np.full(n, e), pa.int64()),
                "index": pa.array(index + frame_index, pa.int64()),
                "task_index": pa.array(np.zeros(n, np.int64), pa.int64())}))
            row = {"episode_index": e, "tasks": [task], "length": n, "data/chunk_index": chunk,
                   "data/file_index": file, "dataset_from_index": index, "dataset_to_index": index + n}
            for cam in cams:
                key, v = CAMERAS[cam][0], videos[cam]
                v.begin_episode()
                start = v.start
                for path, frame in _shown_frames(ep, cam, shown):
                    size = frame.shape[:2]
                    if sizes.setdefault(cam, size) != size:
                        raise ExportError(f"{path}: frames of {size[1]}x{size[0]}, the first demo's "
                                          f"{CAMERAS[cam][1]} are {sizes[cam][1]}x{sizes[cam][0]}: one camera key "
                                          "has one frame size")
                    v.writer.write(frame)
                    image_stats[cam].add(frame)
                row.update({f"videos/{key}/chunk_index": v.chunk, f"videos/{key}/file_index": v.file,
                            f"videos/{key}/from_timestamp": start, f"videos/{key}/to_timestamp": start + n / fps})
            states.append(q.astype(np.float32))
            actions.append(action.astype(np.float32))
            route = "pose" if "pose_route" in ep.meta else "joint"
            made_by = ep.meta.get("pose_route") or {k: v for k, v in (ep.meta.get("checkpoint") or {}).items()
                                                   if k in ("path", "sha256", "mode", "step")}
            ep_stats = {"observation.state": _stats(q), "action": _stats(action),
                        "timestamp": _stats((np.arange(n) / fps)[:, None])}
            row.update({f"stats/{k}/{s}": np.asarray(v).tolist() for k, d in ep_stats.items() for s, v in d.items()})
            row.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                        "h2r/demo": ep.name, "h2r/source": (ep.meta.get("source") or {}).get("path", ""),
                        "h2r/route": route, "h2r/made_by": json.dumps(made_by, sort_keys=True),
                        "h2r/time_scale": float(ep.meta.get("time_scale") or 1.0),
                        "h2r/events": json.dumps(ep.meta.get("events") or [])})
            ep_rows.append(row)
            index += n
        data.close()
        for v in videos.values():
            v.close()
    except BaseException:
        for v in videos.values():
            v.abort()
        raise
    state, action = np.concatenate(states), np.concatenate(actions)
    ep_index = np.concatenate([np.full(len(s), e) for e, s in enumerate(states)])
    frame_index = np.concatenate([np.arange(len(s)) for s in states])
    timestamp = (frame_index / fps).astype(np.float32)
    _write_table(root / "meta/episodes/chunk-000/file-000.parquet", pa.Table.from_pylist(ep_rows))
    _write_table(root / "meta/tasks.parquet", _tasks_table([task]))
    stats = {"observation.state": _stats(state), "action": _stats(action), "timestamp": _stats(timestamp[:, None]),
             **{k: _stats(v[:, None]) for k, v in (("frame_index", frame_index), ("episode_index", ep_index),
                                                   ("index", np.arange(total)), ("task_index", np.zeros(total)))}}
    features = {"observation.state": {"dtype": "float32", "shape": [dof], "names": names},
                "action": {"dtype": "float32", "shape": [dof], "names": names}}
    for cam in cams:
        key = CAMERAS[cam][0]
        stats[key] = image_stats[cam].result()
        h, w = sizes[cam]
        features[key] = {"dtype": "video", "shape": [h, w, 3], "names": ["height", "width", "channels"],
                         "info": {"video.height": h, "video.width": w, "video.codec": "h264",
                                  "video.pix_fmt": "yuv420p", "video.is_depth_map": False, "video.fps": fps,
                                  "video.channels": 3, "has_audio": False}}
    features["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for k in ("frame_index", "episode_index", "index", "task_index"):
        features[k] = {"dtype": "int64", "shape": [1], "names": None}
    fmt.write_json_atomic(root / "meta/stats.json", _jsonable(stats))
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": episodes[0].meta.get("robot") or "ur10",
            "total_episodes": len(episodes), "total_frames": total, "total_tasks": 1, "chunks_size": CHUNKS_SIZE,
            "data_files_size_in_mb": data_mb, "video_files_size_in_mb": video_mb, "fps": fps,
            "splits": {"train": f"0:{len(episodes)}"},
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4" if cams else None,
            "features": features}
    fmt.write_json_atomic(root / "meta/info.json", info)
    return info
