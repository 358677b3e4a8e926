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
from h2r.conversion.demonstration import DemoSettings, demonstrate
from h2r.conversion.outputs import atomic_folder, plot_trajectory, read_trajectory, side_by_side, write_trajectory
from h2r.conversion.pose_route import draw_landmarks
from h2r.conversion.postprocess import PostprocessConfig, Trajectory, postprocess
from h2r.conversion.replay import physics_replay, replay_task
from h2r.conversion.route import Route, RouteOutput
from h2r.datasets import format as fmt
from h2r.datasets.images import write_png
from h2r.datasets.sequences import DEFAULT_FPS, Sequence
from h2r.datasets.video import check_fps, write_video
from h2r.sim.stage import RobotStage


@dataclass
class ConvertOptions:
    """convert.py's settings: `--config FILE` (YAML) and `--section.key=value` (`--post.smoothing=one_euro`,
    `--videos=false`, `--fps=30`)."""

    post: PostprocessConfig = field(default_factory=PostprocessConfig)
    demo: DemoSettings = field(default_factory=DemoSettings)  # the gripper and the object (conversion/demonstration.py)
    fps: float | None = None  # the input's frame rate (default: the video's; 15 for a folder of frames)
    videos: bool = True  # false: the trajectory only
    images_only: bool = False  # G(x) (and J(x)) videos only, no trajectory (a translation checkpoint)
    batch_size: int = 16  # frames per network call
    video_height: int = 256  # height of each panel of side_by_side.mp4
    progress: bool = True  # progress bars (convert.py --quiet: false)

    def __post_init__(self) -> None:
        if self.fps is not None:
            check_fps(self.fps, "--fps")
        if self.batch_size < 1 or self.video_height < 16:
            raise ValueError(f"batch_size must be at least 1 and video_height at least 16, found {self.batch_size} "
                             f"and {self.video_height}")
        if self.images_only and not self.videos:
            raise ValueError("images_only writes videos only; it cannot be combined with videos=false")


def _summary(traj: Trajectory) -> dict[str, int]:
    return {k: len(v) for k, v in traj.flagged().items()}


def convert_sequence(route: Route, seq: Sequence, out: Path, opts: ConvertOptions, stage: RobotStage | None,
                     scene: dict | None = None) -> dict:
    """Write `out` (one folder, atomically) for `seq`; returns what was written and how long each part took.
    `opts.images_only` (a JointRoute): G(x) and J(x) videos, no trajectory."""
    timings: dict[str, float] = {}
    # the clock first: a header's impossible rate is refused before any frame is decoded
    fps = float(opts.fps) if opts.fps else check_fps(seq.fps or DEFAULT_FPS, f"{seq.source} (its header; give "
                                                                            "--fps=N for its real rate)")
    seq.fps = fps  # the route reads the rate too (the pose route's hand speed)
    t0 = time.perf_counter()
    want_joints = not opts.images_only
    if want_joints:
        res = route.joints(seq, images=opts.videos, progress=opts.progress)
    else:
        res = route.images(seq, progress=opts.progress)
    timings.update(res.extras.get("timings", {}))
    timings["decode_infer_s"] = time.perf_counter() - t0 - timings.get("empty_scene_s", 0.0)
    n = len(res)
    result = {"name": seq.name, "source": str(seq.source), "frames": n, "fps": fps, "folder": str(out)}
    with atomic_folder(out) as tmp:
        traj, gtrack = None, None
        if "background" in res.extras:
            write_png(tmp / "background.png", res.extras["background"][:, :, ::-1])  # inside the atomic folder
        if want_joints:
            t1 = time.perf_counter()

            def repost(radians: np.ndarray) -> Trajectory:
                return postprocess(radians, fps, route.joint_limits, stage.robot_limits, stage.max_velocity,
                                   route.joint_names, opts.post)

            traj = repost(res.radians)
            traj.add_flags(res.flags)
            timings["postprocess_s"] = time.perf_counter() - t1
            t1 = time.perf_counter()
            demo = demonstrate(traj, seq.frames, stage, getattr(route, "camera", None), fps, repost, opts.demo)
            traj, gtrack = demo.traj, demo.gripper
            timings["gripper_object_s"] = time.perf_counter() - t1
            t1 = time.perf_counter()
            traj.flags.update(stage.collision_flags(traj.q, opts.post.clearance))
            timings["collision_check_s"] = time.perf_counter() - t1
            t1 = time.perf_counter()
            write_trajectory(tmp, {**_meta(route, seq, stage, traj, fps, res, opts, scene), **demo.meta()},
                             traj.t, traj.q, traj.frame_flags(), gtrack.state)
            timings["write_trajectory_s"] = time.perf_counter() - t1
            if opts.videos and opts.demo.replay:  # the demonstration executed in physics, the block carried
                result["replay"] = _replay(tmp, stage, opts)
            if opts.videos:  # the pictures go with the videos; videos=false is the lean path
                plot_trajectory(tmp / "trajectory.png", traj.t, traj.raw, traj.q, route.joint_names, traj.flags,
                                stage.robot_limits if opts.post.limits == "robot" else route.joint_limits, seq.name)
            result.update(time_scale=traj.time_scale, flagged=_summary(traj),
                          events=[(e["kind"], e["frame"]) for e in gtrack.events],
                          object={"seen": demo.meta()["object"]["seen"], "refined": demo.refined})
        if opts.videos:
            t1 = time.perf_counter()
            _write_videos(tmp, seq, res, traj, stage, fps, opts, gtrack.state if gtrack is not None else None)
            timings["videos_s"] = time.perf_counter() - t1
    timings["total_s"] = time.perf_counter() - t0
    result["timings"] = timings
    return result


def _meta(route: Route, seq: Sequence, stage: RobotStage, traj: Trajectory, fps: float, res: RouteOutput,
          opts: ConvertOptions, scene: dict | None) -> dict:
    lower, upper = stage.robot_limits if opts.post.limits == "robot" else route.joint_limits
    task_lo, task_hi = route.joint_limits
    return {
        "robot": route.robot,
        "joints": {"names": route.joint_names, "lower": lower.tolist(), "upper": upper.tolist(),
                   "normalisation_lower": task_lo.tolist(), "normalisation_upper": task_hi.tolist(),
                   "max_velocity": stage.max_velocity.tolist(), "limits_used": opts.post.limits},
        "fps": fps / traj.time_scale, "source_fps": fps, "time_scale": traj.time_scale,
        "source": {"path": str(seq.source), "name": seq.name, "type": "video" if seq.is_video else "frames"},
        ("pose_route" if route.kind == "pose" else "checkpoint"): route.identity(),
        "postprocess": asdict(opts.post),
        "unwrapped_joints": traj.unwrapped_joints,
        "max_velocity_reached": traj.max_velocity.tolist(),
        "max_acceleration_reached": traj.max_acceleration.tolist(),
        "flags": traj.flagged(), "flag_counts": _summary(traj),
        "scene": scene,
        **{k: v for k, v in res.extras.get("meta", {}).items() if k != "landmarks"},
        "raw_joints_norm": np.round(res.normalised(route.joint_limits), 6).tolist(),
        # what the estimator saw, per frame (null where no person was found: write_json_atomic)
        **({"landmarks": res.extras["meta"]["landmarks"]} if "landmarks" in res.extras.get("meta", {}) else {}),
    }


def _replay(folder: Path, stage: RobotStage, opts: ConvertOptions) -> dict:
    """replay.json and replay.mp4 in `folder`: the trajectory just written there, executed in physics with the
    block where its source demo's truth, the object seen, or its own pick point puts it (conversion/replay.py)."""
    traj = read_trajectory(folder / "trajectory.json")
    try:
        task = replay_task(traj, stage)
    except ValueError as exc:  # no block start known: nothing to pick
        return {"success": None, "why": str(exc)}
    report = physics_replay(traj, stage, task, folder, videos=True, clearance=opts.post.clearance)
    report["trajectory"] = "trajectory.json"  # beside it; the temporary folder's path would not last
    fmt.write_json_atomic(folder / "replay.json", report)
    return {k: report[k] for k in ("success", "why", "placed_error_cm", "block_from", "goal_from")}


def _write_videos(folder: Path, seq: Sequence, out: RouteOutput, traj: Trajectory | None,
                  stage: RobotStage | None, fps: float, opts: ConvertOptions, gripper: np.ndarray | None) -> None:
    columns = {}
    res = out.extras
    if "J_E_input" in res:  # a silhouette J_E: what it read, against which empty scene
        columns["J_E reads"] = res["J_E_input"]
    if "G" in res:
        write_video(folder / "G.mp4", res["G"], fps)
        columns["G(x)"] = res["G"]
    if "J" in res:
        write_video(folder / "J.mp4", res["J"], fps)
        columns["J(x)"] = res["J"]
    if traj is not None:
        rendered = np.stack(list(stage.render(traj.q, gripper)))
        # The re-render plays at the trajectory's own (possibly slowed) timing in render.mp4; side by side, one
        # frame per input frame.
        write_video(folder / "render.mp4", rendered, fps / traj.time_scale)
        columns["robot executing"] = rendered

    n = len(out)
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
    """OUT/index.json: this run's sequences, after the earlier runs' whose folders are still there (two runs into
    one --out list both; a sequence converted again is listed once, as this run wrote it)."""
    path = Path(out) / "index.json"
    mine = {r["name"] for r in results}
    kept = []
    if path.is_file():
        try:
            earlier = fmt.read_json(path, "index").get("sequences") or []
        except fmt.DatasetFormatError:
            earlier = []  # an unreadable index is rebuilt from this run
        kept = [e for e in earlier if isinstance(e, dict) and isinstance(e.get("name"), str)
                and e["name"] not in mine and (Path(out) / e["name"] / "trajectory.json").is_file()]
    fmt.write_json_atomic(path, {"sequences": kept + results})
    return path
