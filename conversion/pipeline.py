"""Convert one human sequence into a robot trajectory and robot videos (the work behind `convert.py`).

Two passes over the input, after a third with `--background median` that samples frames for the empty scene.
The first of the two streams its frames through the route: J_E (and G and J_D when videos are
wanted) in batches for the joint route, the pose estimator and the mapping for the pose route
(conversion/pose_route.py); the trajectory is post-processed, checked for collisions and written. The second
decodes the input again for the side-by-side video, next to G(x), J(x) (or the landmarks drawn on the input) and
the re-render, so a long video is never held in memory at its own resolution.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from conversion.inference import SCENE_MISMATCH_FOREGROUND, Translator
from conversion.outputs import atomic_folder, plot_trajectory, side_by_side, write_trajectory
from conversion.pose_route import PoseRoute, draw_landmarks
from conversion.postprocess import PostprocessConfig, Trajectory, postprocess
from conversion.robot import RobotStage
from datasets import format as fmt
from datasets.images import write_png
from datasets.sequences import Sequence
from datasets.transforms import median_background
from datasets.video import write_video
from render.human import KEYPOINTS

DEFAULT_FPS = 15.0  # a folder of frames has no frame rate of its own; the renderer's


@dataclass
class ConvertOptions:
    post: PostprocessConfig = field(default_factory=PostprocessConfig)
    fps: float | None = None  # overrides the input's frame rate
    videos: bool = True
    images_only: bool = False  # G(x) (and J(x)) videos only, no trajectory
    batch_size: int = 16
    video_height: int = 256  # height of each panel of side_by_side.mp4
    progress: bool = True
    # A silhouette J_E's empty scene for each input estimated from the input itself (the per-pixel median of its
    # frames, `datasets.transforms.median_background`), written beside the trajectory as background.png.
    median_background: bool = False


def _batches(frames: Iterator[np.ndarray], size: int) -> Iterator[list[np.ndarray]]:
    batch: list[np.ndarray] = []
    for f in frames:
        batch.append(f)
        if len(batch) == size:
            yield batch
            batch = []
    if batch:
        yield batch


def infer_sequence(model: Translator, seq: Sequence, images: bool, joints: bool, batch_size: int,
                   progress: bool = False) -> dict[str, np.ndarray]:
    """J_E(x) [N, dof] and/or G(x), J(x) [N, S, S, 3] for every frame of `seq`."""
    parts: dict[str, list[np.ndarray]] = {}
    with tqdm(total=len(seq) or None, desc=seq.name, unit="frame", disable=not progress, leave=False) as bar:
        for batch in _batches(seq.frames(), batch_size):
            for k, v in model.infer(batch, images=images, joints=joints).items():
                parts.setdefault(k, []).append(v)
            bar.update(len(batch))
    return {k: np.concatenate(v) for k, v in parts.items()}


def _summary(traj: Trajectory) -> dict[str, int]:
    return {k: len(v) for k, v in traj.flagged().items()}


def convert_sequence(model: Translator | PoseRoute, seq: Sequence, out: Path, opts: ConvertOptions,
                     stage: RobotStage | None, scene: dict | None = None) -> dict:
    """Write `out` (one folder, atomically) for `seq`; returns what was written and how long each part took."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    want_joints = not opts.images_only
    empty = None
    if opts.median_background and want_joints and not isinstance(model, PoseRoute):
        count = len(seq) or sum(1 for _ in seq.frames())  # a video whose header lists no frame count: count them
        empty = median_background(seq.frames(), count, str(seq.source))
        model.use_background(empty, f"{seq.source} (the median of its frames)")
        timings["empty_scene_s"] = time.perf_counter() - t0
    if isinstance(model, PoseRoute):
        res = model.infer_sequence(seq, progress=opts.progress)
    else:
        res = infer_sequence(model, seq, images=opts.videos, joints=want_joints, batch_size=opts.batch_size,
                             progress=opts.progress)
    timings["decode_infer_s"] = time.perf_counter() - t0 - timings.get("empty_scene_s", 0.0)
    n = len(next(iter(res.values())))
    fps = float(opts.fps or seq.fps or DEFAULT_FPS)
    result = {"name": seq.name, "source": str(seq.source), "frames": n, "fps": fps, "folder": str(out)}
    with atomic_folder(out) as tmp:
        traj = None
        if empty is not None:
            write_png(tmp / "background.png", empty[:, :, ::-1])  # inside the atomic folder
        if want_joints:
            t1 = time.perf_counter()
            traj = postprocess(res["joints"], fps, model.joint_limits, stage.robot_limits, stage.max_velocity,
                               model.joint_names, opts.post)
            timings["postprocess_s"] = time.perf_counter() - t1
            t1 = time.perf_counter()
            traj.flags.update(res.get("flags", {}))
            if "foreground" in res:  # a silhouette J_E read against an empty scene that is not this camera's
                traj.flags["scene_mismatch"] = res["foreground"] > SCENE_MISMATCH_FOREGROUND
            traj.flags.update(stage.collision_flags(traj.q, opts.post.clearance))
            timings["collision_check_s"] = time.perf_counter() - t1
            t1 = time.perf_counter()
            write_trajectory(tmp, _meta(model, seq, stage, traj, fps, res, opts, scene), traj.t, traj.q,
                             traj.frame_flags())
            timings["write_trajectory_s"] = time.perf_counter() - t1
            if opts.videos:  # the pictures go with the videos; --no-videos is the lean path
                plot_trajectory(tmp / "trajectory.png", traj.t, traj.raw, traj.q, model.joint_names, traj.flags,
                                stage.robot_limits if opts.post.limits == "robot" else model.joint_limits, seq.name)
            result.update(time_scale=traj.time_scale, flagged=_summary(traj))
        if opts.videos:
            t1 = time.perf_counter()
            _write_videos(tmp, model, seq, res, traj, stage, fps, opts)
            timings["videos_s"] = time.perf_counter() - t1
    timings["total_s"] = time.perf_counter() - t0
    result["timings"] = timings
    return result


def _meta(model: Translator | PoseRoute, seq: Sequence, stage: RobotStage, traj: Trajectory, fps: float,
          res: dict, opts: ConvertOptions, scene: dict | None) -> dict:
    lower, upper = stage.robot_limits if opts.post.limits == "robot" else model.joint_limits
    task_lo, task_hi = model.joint_limits
    pose = isinstance(model, PoseRoute)
    meta = {
        "robot": model.robot,
        "joints": {"names": model.joint_names, "lower": lower.tolist(), "upper": upper.tolist(),
                   "normalisation_lower": task_lo.tolist(), "normalisation_upper": task_hi.tolist(),
                   "max_velocity": stage.max_velocity.tolist(), "limits_used": opts.post.limits},
        "fps": fps / traj.time_scale, "source_fps": fps, "time_scale": traj.time_scale,
        "source": {"path": str(seq.source), "name": seq.name, "type": "video" if seq.is_video else "frames"},
        ("pose_route" if pose else "checkpoint"): model.identity(),
        "postprocess": asdict(opts.post),
        "unwrapped_joints": traj.unwrapped_joints,
        "max_velocity_reached": traj.max_velocity.tolist(),
        "max_acceleration_reached": traj.max_acceleration.tolist(),
        "flags": traj.flagged(), "flag_counts": _summary(traj),
        "scene": scene,
        **({"empty_scene": model.empty_scene} if not pose and model.silhouette is not None else {}),
        "raw_joints_norm": np.round(res["joints"], 6).tolist(),
    }
    if pose:  # what the estimator saw, per frame (null where no person was found: write_json_atomic)
        lm = res["landmarks"]
        meta["landmarks"] = {"keypoints": list(KEYPOINTS), "estimator": lm.estimator,
                             "found": lm.found.tolist(), "score": np.round(lm.score, 4).tolist(),
                             "uv": np.round(lm.uv, 2).tolist(), "world": np.round(lm.world, 4).tolist()}
    return meta


def _write_videos(folder: Path, model: Translator | PoseRoute, seq: Sequence, res: dict, traj: Trajectory | None,
                  stage: RobotStage | None, fps: float, opts: ConvertOptions) -> None:
    columns = {}
    if "J_E_input" in res:  # a silhouette J_E: what it read, against which empty scene
        columns["J_E reads"] = res["J_E_input"]
    if "G" in res:
        write_video(folder / "G.mp4", res["G"], fps)
        columns["G(x)"] = res["G"]
    if "J" in res:
        write_video(folder / "J.mp4", res["J"], fps)
        columns["J(x)"] = res["J"]
    if traj is not None:
        rendered = np.stack(list(stage.render(traj.q)))
        # The re-render plays at the trajectory's own (possibly slowed) timing in render.mp4; side by side, one
        # frame per input frame.
        write_video(folder / "render.mp4", rendered, fps / traj.time_scale)
        columns["robot executing"] = rendered

    n = len(res["joints"]) if "joints" in res else len(res["G"])
    uv = res["landmarks"].uv if "landmarks" in res else None

    def panels() -> Iterator[np.ndarray]:
        for i, frame in enumerate(seq.frames()):
            if i >= n:
                break
            first = {"input": frame} if uv is None else {
                f"input, {res['landmarks'].estimator} landmarks": draw_landmarks(frame, uv[i], opts.video_height)}
            yield side_by_side({**first, **{k: v[i] for k, v in columns.items()}}, opts.video_height)

    write_video(folder / "side_by_side.mp4", panels(), fps)


def write_index(out: Path, results: list[dict]) -> Path:
    path = Path(out) / "index.json"
    fmt.write_json_atomic(path, {"sequences": results})
    return path
