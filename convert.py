"""Convert videos of a person demonstrating a task into robot joint trajectories and robot videos.

    python convert.py --checkpoint runs/quick_renderer/checkpoints/final.pt --input demo.mp4 --out converted/
    python convert.py --checkpoint CKPT --input frames/ --out converted/ --fps=30      # a folder of frames
    python convert.py --checkpoint CKPT --input videos/ --out converted/              # one trajectory per video
    python convert.py --checkpoint CKPT --input data/demo/human --out converted/      # a demos dataset (test split)
    python convert.py --checkpoint CKPT --input demo.mp4 --out converted/ --videos=false  # the trajectory only
    python convert.py --checkpoint CYCLEGAN.pt --input demo.mp4 --out converted/ --images_only=true
    python convert.py --replay converted/demo/trajectory.json --out replay/          # render a trajectory
    python convert.py --replay converted/demo/trajectory.json --physics --out replay/  # does it do the task?
    python convert.py --checkpoint CKPT --input data/demo/human --out converted/ --lerobot lerobot_ds/  # + a dataset
    python convert.py --route pose --input data/demo/human --out converted_pose/     # the pose route
    python convert.py --route pose --input demo.mp4 --camera camera.yaml --out converted_pose/ --estimator mediapipe
    python convert.py --route pose --mapping cycleae [--checkpoint CAE.pt] --input demo.mp4 --camera camera.yaml ...

Two routes from a video. The joint route (the default with a translation checkpoint) reads the robot's joints
off the frames with the model's J_E. The pose route (pose/) estimates the person's keypoints and maps them to
the robot: by metric retargeting of the right palm through the closed-form IK (`--mapping retarget`, the
default) or by the CycleAutoencoder (`--mapping cycleae`; its checkpoint from `evaluate.py cycleae
--save-model`, or the built-in one, trained in seconds and cached). Its estimator is `synthetic` (the project's
keypoint network, trained on the renderer's ground truth: for videos of the rendered scene) or `mediapipe` (for
real people); `auto` picks the synthetic one when its checkpoint exists and the camera is the one it was trained
for, MediaPipe otherwise. The pose route needs the camera: a demos dataset carries it in its manifest; for a video
give `--camera FILE` (datasets/camera_file.py documents the YAML/JSON form).

Each input sequence gets a folder OUT/<name>/ (written atomically): trajectory.csv / .json / .npy, and the
videos G.mp4, J.mp4, render.mp4 (the robot executing the trajectory in PyBullet) and side_by_side.mp4.
OUT/index.json lists them. Post-processing (unwrapping, smoothing, clamping, timing against the robot's speed
and acceleration limits, the table collision check) is described in conversion/postprocess.py.

Settings are given as in every command: `--config FILE` (YAML of conversion.pipeline.ConvertOptions), then
`--section.key=value`: `--post.smoothing=one_euro`, `--post.savgol_window=9`, `--post.unwrap=false`,
`--post.timing=flag`, `--post.clearance=0.05`, `--fps=30`, `--videos=false`, `--batch_size=8`.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from h2r.checkpoints import CheckpointError
from h2r.conversion import lerobot, outputs, routes
from h2r.conversion import replay as physics_replay
from h2r.conversion.pipeline import ConvertOptions, convert_sequence, write_index
from h2r.conversion.postprocess import derivatives
from h2r.conversion.robot import scene_config
from h2r.conversion.routes import DEFAULT_ESTIMATOR, RouteError, RouteSpec
from h2r.datasets import camera_file as calibration
from h2r.datasets import format as fmt
from h2r.datasets.depth import DepthError
from h2r.datasets.format import DatasetFormatError, write_json_atomic
from h2r.datasets.output_lock import OutputLocked, output_lock
from h2r.datasets.sequences import open_sequences
from h2r.datasets.video import VideoError, write_video
from h2r.pose.estimators import EstimatorError
from h2r.robot.assets import RobotAssetError, robot_spec
from h2r.robot.joint_space import within_limits
from h2r.sim.config import RenderConfig
from h2r.sim.stage import COLLISION_FLAGS, RobotStage
from tqdm import tqdm

from h2r import compute, typed_config


@dataclass
class ConvertCommand:
    """Everything `convert.py` was asked, parsed once: nothing below the command line sees argparse."""

    route: RouteSpec  # which route, and what it needs (conversion/routes.py)
    settings: ConvertOptions  # --config and --section.key=value (conversion/pipeline.py)
    out: Path
    input: Path | None = None
    replay: Path | None = None
    physics: bool = False
    block: tuple[float, float] | None = None
    split: str = "test"
    lerobot: Path | None = None
    task: str = "pick up the block and place it"
    lerobot_images: str = "render"
    quiet: bool = False
    depth: str | None = None  # a depth folder or array for the one input, "none" to ignore a demo's depth/
    depth_scale: float | None = None  # None: the camera file's depth_scale, else millimetres


def parse(argv: list[str]) -> ConvertCommand:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, help="a train.py checkpoint (joint mode; cyclegan with "
                   "--images_only=true); with --route pose, a CycleAutoencoder checkpoint for --mapping cycleae")
    p.add_argument("--route", choices=["joint", "pose"],
                   help="joint: J_E of a translation checkpoint (the default with --checkpoint); pose: a pose "
                   "estimator and a mapping (the default without)")
    p.add_argument("--estimator", default="auto", choices=["auto", "synthetic", "mediapipe"],
                   help="pose route: the pose estimator (auto: synthetic for the scene it was trained on, else "
                   "mediapipe)")
    p.add_argument("--estimator-checkpoint", type=Path, default=DEFAULT_ESTIMATOR,
                   help="pose route: the synthetic estimator (python -m pose train)")
    p.add_argument("--mapping", choices=["retarget", "cycleae", "body"],
                   help="pose route: metric retargeting through the camera (the default), the CycleAutoencoder, or "
                   "body: the hand relative to the shoulder, scaled to the robot's reach, no camera needed")
    p.add_argument("--camera", type=Path, help="pose route: the camera file (YAML/JSON; default: the demos "
                   "dataset's manifest)")
    p.add_argument("--input", type=Path, help="a video, a folder of frames, a folder of videos, or a demos dataset")
    p.add_argument("--replay", type=Path, help="render a trajectory (.json, .csv or .npy) instead of converting")
    p.add_argument("--physics", action="store_true", help="with --replay: execute the trajectory in physics "
                   "(gravity, friction, the gripper closing and opening at its events) with the block at its start, "
                   "and write OUT/<demo>/replay.json (success: the block ends within 3 cm of the goal, resting on "
                   "the table, no collision) and replay.mp4")
    p.add_argument("--block", help="with --replay --physics: the block's start X,Y (metres, robot frame) where the "
                   "trajectory's source demo has no ground truth (default: the trajectory's pick point)")
    p.add_argument("--depth", help="depth frames aligned to the input video (a folder of 16-bit PNGs, or an "
                   ".npy/.npz in metres; datasets/depth.py): the pose route lifts each keypoint with the depth at "
                   "its pixel; the joint route moves J_E's TCP along the camera's ray to the depth at its pixel, and "
                   "a J_E trained with depth (model.encoder_depth) reads them beside each silhouette and needs them; "
                   "a demos dataset's own depth/ is read by itself; 'none' ignores it")
    p.add_argument("--depth-scale", type=float, default=None,
                   help="metres per unit of the depth PNGs (default: the camera file's depth_scale on the pose "
                   "route, else 0.001: millimetres, as RealSense and Azure Kinect save them)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--robot", help="the robot the trajectory is for (default: the checkpoint's)")
    p.add_argument("--background", help="joint route, a J_E that reads silhouettes: an image of your camera's empty "
                   "scene (no person), to compute them against; 'median': estimate each input's empty scene from "
                   "its own frames (their per-pixel median; written as background.png); default: the checkpoint's "
                   "render, which is right only for the scene it was rendered from")
    p.add_argument("--scene", type=Path, help="render config YAML for the re-render (default: the checkpoint's)")
    p.add_argument("--split", default="test", choices=["test", "train", "all"], help="for a demos dataset")
    p.add_argument("--config", type=Path, help="conversion settings (YAML of conversion.pipeline.ConvertOptions); "
                   "--section.key=value sets one")
    p.add_argument("--device", default="auto", help="auto, cpu, cuda, cuda:1, ...")
    p.add_argument("--precision", default="auto", choices=["auto", "bf16", "fp32"],
                   help="auto: bf16 where this device runs it natively (AMX, AVX512-BF16, CUDA), else fp32")
    p.add_argument("--lerobot", type=Path, help="also write the converted demos as a LeRobot dataset (v3.0) there "
                   "(python -m conversion lerobot)")
    p.add_argument("--task", default="pick up the block and place it", help="with --lerobot: the task description")
    p.add_argument("--lerobot-images", default="render", choices=["render", "translated", "both"],
                   help="with --lerobot: the robot re-rendered, G(x), or both")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args, settings = typed_config.parse_with_settings(p, argv)
    try:
        opts = typed_config.load(ConvertOptions, args.config, settings)
    except (typed_config.ConfigError, ValueError) as exc:
        p.error(str(exc))
    opts.progress = opts.progress and not args.quiet
    if (args.replay is None) == (args.input is None):
        p.error("give --input (with --checkpoint) to convert, or --replay TRAJECTORY")
    if (args.physics or args.block is not None) and args.replay is None:
        p.error("--physics and --block go with --replay TRAJECTORY")
    if args.block is not None and not args.physics:
        p.error("--block is the block's start for --physics")
    block = None
    if args.block is not None:
        try:
            block = physics_replay.parse_block(args.block)
        except ValueError as exc:
            p.error(str(exc))
    spec = RouteSpec(args.route, args.checkpoint, args.estimator, args.estimator_checkpoint, args.mapping,
                     args.camera, args.background, args.scene, args.robot, args.device, args.precision)
    try:
        spec = spec.resolved(opts.images_only, converting=args.input is not None)
    except RouteError as exc:
        p.error(str(exc))
    if args.depth is not None and (spec.route not in ("pose", "joint") or args.input is None):
        p.error("--depth gives the depth frames of the --input video: the pose route lifts its keypoints with them, "
                "the joint route moves J_E's TCP along the camera's ray with them")
    if args.depth_scale is not None and not (np.isfinite(args.depth_scale) and args.depth_scale > 0):
        p.error(f"--depth-scale: expected metres per depth unit (above 0), found {args.depth_scale}")
    return ConvertCommand(spec, opts, args.out, args.input, args.replay, args.physics, block, args.split,
                          args.lerobot, args.task, args.lerobot_images, args.quiet, args.depth, args.depth_scale)


def convert(cmd: ConvertCommand) -> int:
    """Build the route (every refusal before anything is written), then convert each input sequence."""
    built = routes.build(cmd.route, cmd.input, lambda: _open_inputs(cmd), cmd.settings.batch_size,
                         cmd.settings.images_only)
    return _convert(cmd, built)


def _open_inputs(cmd: ConvertCommand) -> list:
    seqs = open_sequences(cmd.input, split=cmd.split, random_frames=False, decode=False)
    names = [s.name for s in seqs]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise DatasetFormatError(f"{cmd.input}: two inputs would both write {cmd.out / dup} (a video and a "
                                 "folder of the same name); rename one")
    for s in seqs:  # each output folder lies inside --out, checked before anything is written or replaced
        fmt.inside(cmd.out / s.name, cmd.out, f"{cmd.input}: the output of input '{s.name}'")
    if cmd.depth is not None:
        if cmd.depth != "none" and len(seqs) != 1:
            raise DatasetFormatError(f"{cmd.input}: --depth gives the depth of one video, and this input holds "
                                     f"{len(seqs)}; convert them one by one (a demos dataset's depth/ is read by "
                                     "itself)")
        for s in seqs:
            s.depth_source = None if cmd.depth == "none" else Path(cmd.depth)
            s.depth_scale = cmd.depth_scale
    if cmd.out.is_dir():  # what runs killed mid-write left (this run holds the folder's lock)
        outputs.remove_dead_temporaries(cmd.out)
    return seqs


# What the body mapping gives, said with every conversion that uses it (and in the report).
BODY_MAPPING_SAYS = ("body mapping: the motion's shape in the robot's workspace (the hand relative to the person's "
                     "shoulder, fitted into the table's workspace), not the hand's place in the room")


def _convert(cmd: ConvertCommand, built: routes.BuiltRoute) -> int:
    results = []
    route = built.route
    if getattr(route, "mapping", None) == "body":
        print(BODY_MAPPING_SAYS, file=sys.stderr)
    try:
        for seq in tqdm(built.sequences, desc="sequences", unit="seq", disable=cmd.quiet or len(built.sequences) == 1):
            r = convert_sequence(route, seq, cmd.out / seq.name, cmd.settings, built.stage, built.scene)
            results.append(r)
            print(_report(r), file=sys.stderr)
            for warning in diagnose(r, getattr(route, "mapping", None)):
                print(warning, file=sys.stderr)
    finally:
        built.close()
        if results:
            write_index(cmd.out, results)
    for r in results:
        print(r["folder"])
    return 0


def _report(r: dict) -> str:
    line = f"{r['name']}: {r['frames']} frames at {r['fps']:g} fps in {r['timings']['total_s']:.1f} s"
    if "time_scale" in r:
        flagged = ", ".join(f"{k} {v}" for k, v in r["flagged"].items() if v) or "no frame flagged"
        line += f"; time scale {r['time_scale']:.2f}; {flagged}"
    return line


# When the pose route flags most frames, the likely reason and what to try (printed after the sequence's line).
DIAGNOSES = {
    "unreachable": "the person's hand is mapped outside the UR10's reach in most frames: the camera file probably "
                   "does not place the camera in the robot's frame (z up, metres, the robot base at the origin), or "
                   "the person stands elsewhere than stand_position. Calibrate the camera where it films "
                   "(python -m camera calibrate --images ... --board-image ... --board-origin X,Y,Z) and set "
                   "stand_position to where the person stands, or map the hand relative to the person's shoulder "
                   "with no camera: --mapping body",
    "unreachable/body": "the hand's motion, fitted into the robot's workspace, is still outside the UR10's reach in "
                        "most frames even moved towards the workspace's centre: check the robot's scene (--scene)",
    "no_person": "no person was found in most frames: the person may be too small or cut off in the frame, or the "
                 "estimator is the synthetic one on a real video (use --estimator mediapipe)",
}


def diagnose(r: dict, mapping: str | None = None, share: float = 0.5) -> list[str]:
    """Warnings for a converted sequence whose frames are mostly `unreachable` or `no_person` (the reason depends
    on the pose route's mapping)."""
    out = []
    for flag in ("unreachable", "no_person"):
        why = DIAGNOSES.get(f"{flag}/{mapping}", DIAGNOSES[flag])
        n = r.get("flagged", {}).get(flag, 0)
        if r.get("frames") and n > share * r["frames"]:
            out.append(f"warning: {r['name']}: {n} of {r['frames']} frames {flag}: {why}")
    return out


def replay(cmd: ConvertCommand) -> int:
    opts, wanted = cmd.settings, cmd.route.robot
    traj = outputs.read_trajectory(cmd.replay, opts.fps, dof=len(robot_spec(wanted or "ur10").joint_names))
    robot = wanted or traj["robot"] or "ur10"
    if traj["robot"] and wanted and traj["robot"] != wanted:
        raise RobotAssetError(f"{cmd.replay}: the trajectory is for the robot '{traj['robot']}', not '{wanted}'")
    spec = robot_spec(robot)
    q = traj["q"]
    if traj["names"] is not None and traj["names"] != list(spec.joint_names):
        raise RobotAssetError(f"{traj['source']}: the trajectory's joints {traj['names']} are not those of the "
                              f"robot '{robot}' ({list(spec.joint_names)})")
    if q.shape[1] != len(spec.joint_names):
        raise RobotAssetError(f"{traj['source']}: {q.shape[1]} joint columns, the robot '{robot}' has "
                              f"{len(spec.joint_names)}")
    # The scene the trajectory was converted in (its JSON records it), unless --scene names another.
    rcfg, _ = scene_config(None, cmd.route.scene, recorded=traj["scene"] or None)
    if cmd.physics:
        return _replay_physics(cmd, traj, rcfg)
    with RobotStage(rcfg) as stage:
        lo, hi = stage.robot_limits
        within = within_limits(q, lo, hi)
        v, a = derivatives(q, 1.0 / traj["fps"])
        flags = stage.collision_flags(q, opts.post.clearance)
        frames = list(tqdm(stage.render(q, traj["gripper"]), total=len(q), desc="render", unit="frame",
                           disable=cmd.quiet))
    cmd.out.mkdir(parents=True, exist_ok=True)
    write_video(cmd.out / "replay.mp4", frames, traj["fps"])
    report = {"trajectory": traj["source"], "robot": robot, "frames": len(q), "fps": traj["fps"],
              "outside_limits": np.flatnonzero(~within).tolist(),
              "over_velocity": np.flatnonzero(np.any(np.abs(v) > stage.max_velocity, 1)).tolist(),
              "over_acceleration": np.flatnonzero(np.any(np.abs(a) > opts.post.max_acceleration, 1)).tolist(),
              **{name: np.flatnonzero(flags[name]).tolist() for name in COLLISION_FLAGS.values()}}
    write_json_atomic(cmd.out / "replay.json", report)
    counts = ", ".join(f"{k} {len(v)}" for k, v in report.items() if isinstance(v, list) and v) or "no frame flagged"
    print(f"replayed {len(q)} frames: {counts}", file=sys.stderr)
    print(cmd.out / "replay.mp4")
    return 0


def _replay_physics(cmd: ConvertCommand, traj: dict, rcfg: RenderConfig) -> int:
    meta = traj.get("meta") or {}
    name = (meta.get("source") or {}).get("name") or Path(traj["source"]).parent.name or "trajectory"
    out = cmd.out / fmt.plain_name(name, "the trajectory's source name", Path(traj["source"]))
    with RobotStage(rcfg) as stage:
        task = physics_replay.replay_task(traj, stage, cmd.block)
        report = physics_replay.physics_replay(traj, stage, task, out, videos=cmd.settings.videos,
                                               clearance=cmd.settings.post.clearance)
    err = report["placed_error_cm"]
    print(f"{name}: {'success' if report['success'] else 'failure'}"
          + (f", the block {err:.1f} cm from the goal" if err is not None else "")
          + (f" ({report['why']})" if report["why"] else "")
          + f"; block from {task.block_from}, goal from {task.goal_from or 'nowhere'}", file=sys.stderr)
    print(out / "replay.json")
    return 0


def main(argv: list[str] | None = None) -> int:
    cmd = parse(sys.argv[1:] if argv is None else argv)
    try:
        compute.configure()  # torch's threads: H2R_THREADS, else the cores this process may use
        if cmd.lerobot is not None:  # refused before anything is converted
            lerobot.check_out(cmd.lerobot)
        with output_lock(cmd.out, "convert.py"):
            fmt.check_writable(cmd.out)
            if cmd.replay is not None:
                return replay(cmd)
            code = convert(cmd)
        if code == 0 and cmd.lerobot is not None:
            with output_lock(cmd.lerobot, "convert.py --lerobot"):
                info = lerobot.export(cmd.out, cmd.lerobot, cmd.task, cmd.lerobot_images, cmd.settings.fps,
                                      progress=cmd.settings.progress)
            print(f"{cmd.lerobot}: LeRobot dataset, {info['total_episodes']} episodes, {info['total_frames']} "
                  f"frames at {info['fps']:g} fps", file=sys.stderr)
        return code
    except (CheckpointError, VideoError, DatasetFormatError, outputs.TrajectoryError, typed_config.ConfigError,
            DepthError,
            RobotAssetError, calibration.CalibrationError, EstimatorError, ValueError, OutputLocked,
            PermissionError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not fmt.out_of_space(exc):
            raise
        print(f"error: {fmt.no_space_message(cmd.out, exc=exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
