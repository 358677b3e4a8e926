"""Convert videos of a person demonstrating a task into robot joint trajectories and robot videos.

    python convert.py --checkpoint runs/quick_joint/checkpoints/final.pt --input demo.mp4 --out converted/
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
from pathlib import Path

import numpy as np
from tqdm import tqdm

import compute
import typed_config
from checkpoints import CheckpointError
from conversion import lerobot, outputs
from conversion import replay as physics_replay
from conversion.inference import Translator
from conversion.pipeline import ConvertOptions, convert_sequence, write_index
from conversion.pose_route import PoseRoute
from conversion.postprocess import derivatives
from conversion.robot import scene_config
from conversion.route import JointRoute, Route
from datasets import camera_file as calibration
from datasets import format as fmt
from datasets.format import DatasetFormatError, dataset_scene, write_json_atomic
from datasets.output_lock import OutputLocked, output_lock
from datasets.sequences import open_sequences
from datasets.transforms import MEDIAN_MIN_FRAMES
from datasets.video import VideoError, write_video
from pose.estimators import EstimatorError, SyntheticEstimator
from robot.assets import RobotAssetError, robot_spec
from robot.joint_space import within_limits
from sim.config import RenderConfig
from sim.stage import COLLISION_FLAGS, RobotStage

DEFAULT_ESTIMATOR = Path("runs/pose_estimator/estimator.pt")  # what `make demo` trains


def parse(argv: list[str]) -> tuple[argparse.Namespace, ConvertOptions]:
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
    if args.block is not None:
        try:
            args.block = physics_replay.parse_block(args.block)
        except ValueError as exc:
            p.error(str(exc))
    if args.route is None:
        args.route = "joint" if args.checkpoint is not None else "pose"
    if args.route == "joint" and args.input is not None and args.checkpoint is None:
        p.error("--input needs --checkpoint (or --route pose)")
    if args.route == "pose":
        if opts.images_only:
            p.error("images_only writes G(x) videos of a translation checkpoint; the pose route has none")
        if args.mapping is None:
            args.mapping = "cycleae" if args.checkpoint is not None else "retarget"
        if args.checkpoint is not None and args.mapping != "cycleae":
            p.error("with --route pose, --checkpoint is a CycleAutoencoder for --mapping cycleae")
    if args.background is not None and (args.route == "pose" or opts.images_only):
        p.error("--background is the empty scene a joint-route J_E reads silhouettes against; "
                + ("the pose route has no J_E" if args.route == "pose" else "images_only does not run J_E"))
    return args, opts


def convert(args: argparse.Namespace, opts: ConvertOptions) -> int:
    bf16 = None if args.precision == "auto" else args.precision == "bf16"
    # Everything that can be refused is checked before anything is written.
    if args.route == "pose":
        seqs = _open_inputs(args)
        return _convert(args, opts, seqs, *pose_route(args))
    model = Translator.load(args.checkpoint, args.device, bf16, robot=args.robot, need_joints=not opts.images_only)
    median = args.background == "median"
    if median:
        model.need_silhouettes("--background median")  # refused before any input is read
    elif args.background is not None:
        model.use_background(Path(args.background))
    seqs = _open_inputs(args)
    if median:
        short = [s for s in seqs if 0 < len(s) < MEDIAN_MIN_FRAMES]
        if short:
            raise ValueError(f"{short[0].source}: --background median estimates the empty scene from each input's "
                             f"frames and needs at least {MEDIAN_MIN_FRAMES}, found {len(short[0])}; give an image of "
                             "the empty scene instead (--background FILE)")
    stage, scene = None, None
    if not opts.images_only:
        rcfg, where = scene_config(model.ckpt, args.scene)
        if rcfg.robot.name != model.robot:
            raise typed_config.ConfigError(f"{args.scene or where}: the scene's robot is '{rcfg.robot.name}', the "
                                           f"checkpoint's '{model.robot}'")
        stage = RobotStage(rcfg)
        scene = typed_config.to_dict(rcfg)
    # The object is looked for with the robot renders' camera only where the video is taken to be of their scene.
    camera = calibration.from_render_config(rcfg, str(args.scene or where)) if stage is not None and \
        args.background is None else None
    return _convert(args, opts, seqs, JointRoute(model, opts.batch_size, median, camera), stage, scene)


def _open_inputs(args: argparse.Namespace) -> list:
    seqs = open_sequences(args.input, split=args.split, random_frames=False, decode=False)
    names = [s.name for s in seqs]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise DatasetFormatError(f"{args.input}: two inputs would both write {args.out / dup} (a video and a "
                                 "folder of the same name); rename one")
    for s in seqs:  # each output folder lies inside --out, checked before anything is written or replaced
        fmt.inside(args.out / s.name, args.out, f"{args.input}: the output of input '{s.name}'")
    if args.out.is_dir():  # what runs killed mid-write left (this run holds the folder's lock)
        outputs.remove_dead_temporaries(args.out)
    return seqs


def pose_route(args: argparse.Namespace) -> tuple[PoseRoute, RobotStage, dict]:
    """The pose route for this input: camera, scene, estimator and mapping, all checked before any work."""

    is_demos = (args.input / fmt.MANIFEST).is_file()
    body = args.mapping == "body"
    if args.camera is not None:
        calib = calibration.from_file(args.camera)
    elif is_demos:
        calib = calibration.from_manifest(args.input)
    elif body:
        calib = None  # the body mapping needs no camera: the hand relative to the person's own shoulder
    else:
        raise calibration.CalibrationError(
            f"{args.input}: the pose route maps the person into the robot's world and needs the camera that filmed "
            "it; give --camera FILE (datasets/camera_file.py: a look-at or calibrated YAML/JSON, an OpenCV or ROS "
            "calibration; python -m camera calibrate makes one), or map the hand relative to the shoulder with no "
            "camera: --mapping body")
    rcfg = typed_config.load(RenderConfig, args.scene) if args.scene is not None else \
        dataset_scene(args.input if is_demos else None)[0]
    if args.robot and args.robot != rcfg.robot.name:
        raise typed_config.ConfigError(f"the pose route maps to the scene's robot '{rcfg.robot.name}', not "
                                       f"'{args.robot}'")
    estimator = args.estimator
    if body and estimator == "synthetic":
        raise EstimatorError("--mapping body reads MediaPipe's body-centred landmarks: use --estimator mediapipe "
                             "(or auto)")
    if estimator == "auto" and body:
        estimator = "mediapipe"
    elif estimator == "auto":  # the synthetic estimator where it knows the camera, else MediaPipe
        estimator = "mediapipe"
        if args.estimator_checkpoint is not None and args.estimator_checkpoint.is_file():
            synthetic = SyntheticEstimator(args.estimator_checkpoint)
            try:
                synthetic.check_camera(calib, calib.height)
                estimator = synthetic
            except EstimatorError:
                pass
    stage = RobotStage(rcfg)
    try:
        route = PoseRoute.build(estimator, args.estimator_checkpoint, args.mapping, args.checkpoint, calib, stage,
                                "cpu" if args.device == "auto" else args.device)
    except BaseException:
        stage.close()
        raise
    print(f"pose route: estimator {route.estimator.name}, mapping {args.mapping}, camera "
          f"{calib.source if calib is not None else 'none (the body mapping)'}", file=sys.stderr)
    return route, stage, typed_config.to_dict(rcfg)


def _convert(args: argparse.Namespace, opts: ConvertOptions, seqs, route: Route, stage, scene) -> int:
    results = []
    try:
        for seq in tqdm(seqs, desc="sequences", unit="seq", disable=args.quiet or len(seqs) == 1):
            r = convert_sequence(route, seq, args.out / seq.name, opts, stage, scene)
            results.append(r)
            print(_report(r), file=sys.stderr)
            for warning in diagnose(r, getattr(route, "mapping", None)):
                print(warning, file=sys.stderr)
    finally:
        if stage is not None:
            stage.close()
        if results:
            write_index(args.out, results)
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
    "unreachable/body": "the hand, scaled to the robot's reach from the person's shoulder, is outside the UR10's "
                        "reach in most frames: an arm held out to the side, raised or behind the body has no "
                        "tabletop pose; the body mapping suits a person reaching forward and down, as at a table",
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


def replay(args: argparse.Namespace, opts: ConvertOptions) -> int:
    traj = outputs.read_trajectory(args.replay, opts.fps, dof=len(robot_spec(args.robot or "ur10").joint_names))
    robot = args.robot or traj["robot"] or "ur10"
    if traj["robot"] and args.robot and traj["robot"] != args.robot:
        raise RobotAssetError(f"{args.replay}: the trajectory is for the robot '{traj['robot']}', not '{args.robot}'")
    spec = robot_spec(robot)
    q = traj["q"]
    if traj["names"] is not None and traj["names"] != list(spec.joint_names):
        raise RobotAssetError(f"{traj['source']}: the trajectory's joints {traj['names']} are not those of the "
                              f"robot '{robot}' ({list(spec.joint_names)})")
    if q.shape[1] != len(spec.joint_names):
        raise RobotAssetError(f"{traj['source']}: {q.shape[1]} joint columns, the robot '{robot}' has "
                              f"{len(spec.joint_names)}")
    # The scene the trajectory was converted in (its JSON records it), unless --scene names another.
    rcfg, _ = scene_config(None, args.scene, recorded=traj["scene"] or None)
    if args.physics:
        return _replay_physics(args, opts, traj, rcfg)
    with RobotStage(rcfg) as stage:
        lo, hi = stage.robot_limits
        within = within_limits(q, lo, hi)
        v, a = derivatives(q, 1.0 / traj["fps"])
        flags = stage.collision_flags(q, opts.post.clearance)
        frames = list(tqdm(stage.render(q, traj["gripper"]), total=len(q), desc="render", unit="frame",
                           disable=args.quiet))
    args.out.mkdir(parents=True, exist_ok=True)
    write_video(args.out / "replay.mp4", frames, traj["fps"])
    report = {"trajectory": traj["source"], "robot": robot, "frames": len(q), "fps": traj["fps"],
              "outside_limits": np.flatnonzero(~within).tolist(),
              "over_velocity": np.flatnonzero(np.any(np.abs(v) > stage.max_velocity, 1)).tolist(),
              "over_acceleration": np.flatnonzero(np.any(np.abs(a) > opts.post.max_acceleration, 1)).tolist(),
              **{name: np.flatnonzero(flags[name]).tolist() for name in COLLISION_FLAGS.values()}}
    write_json_atomic(args.out / "replay.json", report)
    counts = ", ".join(f"{k} {len(v)}" for k, v in report.items() if isinstance(v, list) and v) or "no frame flagged"
    print(f"replayed {len(q)} frames: {counts}", file=sys.stderr)
    print(args.out / "replay.mp4")
    return 0


def _replay_physics(args: argparse.Namespace, opts: ConvertOptions, traj: dict, rcfg: RenderConfig) -> int:
    meta = traj.get("meta") or {}
    name = (meta.get("source") or {}).get("name") or Path(traj["source"]).parent.name or "trajectory"
    out = args.out / fmt.plain_name(name, "the trajectory's source name", Path(traj["source"]))
    with RobotStage(rcfg) as stage:
        task = physics_replay.replay_task(traj, stage, args.block)
        report = physics_replay.physics_replay(traj, stage, task, out, videos=opts.videos,
                                               clearance=opts.post.clearance)
    err = report["placed_error_cm"]
    print(f"{name}: {'success' if report['success'] else 'failure'}"
          + (f", the block {err:.1f} cm from the goal" if err is not None else "")
          + (f" ({report['why']})" if report["why"] else "")
          + f"; block from {task.block_from}, goal from {task.goal_from or 'nowhere'}", file=sys.stderr)
    print(out / "replay.json")
    return 0


def main(argv: list[str] | None = None) -> int:
    args, opts = parse(sys.argv[1:] if argv is None else argv)
    try:
        compute.configure()  # torch's threads: H2R_THREADS, else the cores this process may use
        if args.lerobot is not None:  # refused before anything is converted
            lerobot.check_out(args.lerobot)
        with output_lock(args.out, "convert.py"):
            fmt.check_writable(args.out)
            if args.replay is not None:
                return replay(args, opts)
            code = convert(args, opts)
        if code == 0 and args.lerobot is not None:
            with output_lock(args.lerobot, "convert.py --lerobot"):
                info = lerobot.export(args.out, args.lerobot, args.task, args.lerobot_images, opts.fps,
                                      progress=opts.progress)
            print(f"{args.lerobot}: LeRobot dataset, {info['total_episodes']} episodes, {info['total_frames']} "
                  f"frames at {info['fps']:g} fps", file=sys.stderr)
        return code
    except (CheckpointError, VideoError, DatasetFormatError, outputs.TrajectoryError, typed_config.ConfigError,
            RobotAssetError, calibration.CalibrationError, EstimatorError, ValueError, OutputLocked,
            PermissionError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if not fmt.out_of_space(exc):
            raise
        print(f"error: {fmt.no_space_message(args.out)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
