"""Every route built in one place, from typed options: `convert.py`, `evaluate.py report` and the benches call
`build`, and every cross-check and refusal between the options lives here.

    spec = RouteSpec(route="pose", estimator="synthetic", mapping="retarget").resolved()
    built = build(spec, Path("data/demo/human"), open_inputs)   # BuiltRoute(route, stage, scene, sequences)
    built.route.joints(seq) ...; built.close()

A `RouteSpec` says which route (the joint route: a translation checkpoint's J_E; the pose route: an estimator and a
mapping), and what it needs: the camera (a camera file, else a demos dataset's manifest), the empty scene a
silhouette J_E reads against (`background`), the scene to re-render in, the robot, the device and precision.
`resolved()` fills the defaults and refuses combinations that cannot work, before anything is loaded; `build`
loads, checks the pieces against each other (the estimator against the camera, the scene's robot against the
checkpoint's) and opens the inputs in the order whose refusals a user meets first.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

from h2r.conversion.inference import Translator
from h2r.conversion.pose_route import PoseRoute
from h2r.conversion.robot import scene_config
from h2r.conversion.route import JointRoute, Route
from h2r.datasets import camera_file as calibration
from h2r.datasets import format as fmt
from h2r.datasets.format import dataset_scene
from h2r.datasets.transforms import MEDIAN_MIN_FRAMES
from h2r.pose.estimators import ESTIMATORS, EstimatorError, SyntheticEstimator
from h2r.pose.mapping import MAPPINGS
from h2r.sim.config import RenderConfig
from h2r.sim.stage import RobotStage

from h2r import typed_config

DEFAULT_ESTIMATOR = Path("runs/pose_estimator/estimator.pt")  # what `make demo` trains


class RouteError(ValueError):
    """Route options that cannot work together: names the options and what to give instead."""


@dataclass
class RouteSpec:
    route: Literal["joint", "pose"] | None = None  # None: joint with a checkpoint, else pose
    # joint: a train.py checkpoint; pose with mapping cycleae: a CycleAutoencoder (None: the built-in one)
    checkpoint: Path | None = None
    estimator: Literal["auto", "synthetic", "mediapipe"] = "auto"  # auto: synthetic where it knows the camera
    estimator_checkpoint: Path | None = DEFAULT_ESTIMATOR
    mapping: Literal["retarget", "cycleae", "body"] | None = None  # None: cycleae with a checkpoint, else retarget
    camera: Path | None = None  # the pose route's camera file (None: a demos dataset's manifest)
    # the joint route's silhouettes: None (the checkpoint's render), "median" (each input's own) or an image file
    background: str | None = None
    scene: Path | None = None  # a render config YAML for the re-render (None: the checkpoint's or the dataset's)
    robot: str | None = None  # the robot the trajectory is for (None: the checkpoint's, or the scene's)
    device: str = "auto"
    precision: Literal["auto", "bf16", "fp32"] = "auto"

    def resolved(self, images_only: bool = False, converting: bool = True) -> RouteSpec:
        """The spec with its defaults filled in, or a RouteError for options that cannot work together.
        `converting`: frames go in (convert.py --input, a report), so a joint route needs its checkpoint."""
        route = self.route or ("joint" if self.checkpoint is not None else "pose")
        mapping = self.mapping
        if route == "joint" and converting and self.checkpoint is None:
            raise RouteError("--input needs --checkpoint (or --route pose)")
        if route == "pose":
            if images_only:
                raise RouteError("images_only writes G(x) videos of a translation checkpoint; the pose route has "
                                 "none")
            mapping = mapping or ("cycleae" if self.checkpoint is not None else "retarget")
            if self.checkpoint is not None and mapping != "cycleae":
                raise RouteError("with --route pose, --checkpoint is a CycleAutoencoder for --mapping cycleae")
        if self.background is not None and (route == "pose" or images_only):
            raise RouteError("--background is the empty scene a joint-route J_E reads silhouettes against; "
                             + ("the pose route has no J_E" if route == "pose" else "images_only does not run J_E"))
        return replace(self, route=route, mapping=mapping)

    @property
    def bf16(self) -> bool | None:
        return None if self.precision == "auto" else self.precision == "bf16"


def parse_report_route(text: str) -> tuple[str, RouteSpec]:
    """`evaluate.py report --routes [NAME=]pose:ESTIMATOR:MAPPING` -> (NAME or "", its RouteSpec)."""
    name, sep, body = text.partition("=")
    if not sep:
        name, body = "", text
    parts = body.split(":")
    if len(parts) != 3 or parts[0] != "pose" or parts[1] not in ESTIMATORS or parts[2] not in MAPPINGS:
        raise typed_config.ConfigError(f"route '{text}': expected [NAME=]pose:ESTIMATOR:MAPPING with ESTIMATOR one "
                                       f"of {list(ESTIMATORS)} and MAPPING one of {list(MAPPINGS)}")
    return name, RouteSpec(route="pose", estimator=parts[1], mapping=parts[2])


@dataclass
class BuiltRoute:
    route: Route
    stage: RobotStage | None  # None only for images_only
    scene: dict | None  # the render config the re-render uses, as trajectory.json records it
    sequences: list  # what open_inputs gave (opened in the order build checks things)
    owns_stage: bool = True  # False: the stage was the caller's, who closes it

    def close(self) -> None:
        if self.stage is not None and self.owns_stage:
            self.stage.close()


def camera_for(spec: RouteSpec, inputs: Path | None) -> calibration.Calibration | None:
    """The pose route's camera: the camera file, else the demos dataset's manifest; none for the body mapping,
    which needs none; else a CalibrationError saying what to give."""
    is_demos = inputs is not None and (Path(inputs) / fmt.MANIFEST).is_file()
    if spec.camera is not None:  # the body mapping needs no pose: intrinsics alone undistort its frames
        return calibration.from_file(spec.camera, need_pose=spec.mapping != "body")
    if is_demos:
        return calibration.from_manifest(inputs)
    if spec.mapping == "body":
        return None  # the hand relative to the person's own shoulder
    raise calibration.CalibrationError(
        f"{inputs}: the pose route maps the person into the robot's world and needs the camera that filmed it; give "
        "--camera FILE (datasets/camera_file.py: a look-at or calibrated YAML/JSON, an OpenCV or ROS calibration; "
        "python -m camera calibrate makes one), or map the hand relative to the shoulder with no camera: "
        "--mapping body")


def build(spec: RouteSpec, inputs: Path | None, open_inputs: Callable[[], list] = list, batch_size: int = 16,
          images_only: bool = False, stage: RobotStage | None = None, quiet: bool = False) -> BuiltRoute:
    """The route `spec` (resolved) for `inputs` (a demos dataset, videos or frames; None when only a stage is
    needed), its stage and scene. `open_inputs()` opens the sequences when the route has checked what it can
    without them. `stage`: an existing one to share (the report's), else a new one the BuiltRoute owns."""
    if spec.route == "pose":
        return _pose(spec, inputs, open_inputs, stage, quiet)
    model = Translator.load(spec.checkpoint, spec.device, spec.bf16, robot=spec.robot, need_joints=not images_only)
    median = spec.background == "median"
    if median:
        model.need_silhouettes("--background median")  # refused before any input is read
    elif spec.background is not None:
        model.use_background(Path(spec.background))
    seqs = open_inputs()
    if model.reads_depth and not images_only:
        bare = [s for s in seqs if s.depth_source is None]
        if bare:  # refused before anything is converted
            raise RouteError(f"{bare[0].source}: the J_E of {spec.checkpoint} reads each frame's depth beside its "
                             f"silhouette (model.encoder_depth), and {len(bare)} of {len(seqs)} inputs have none: give "
                             "convert.py --depth DIR|ARRAY (depth aligned to the colour frames), or demos rendered "
                             "with --depth=true (their depth/ is read by itself)")
    if median:
        short = [s for s in seqs if 0 < len(s) < MEDIAN_MIN_FRAMES]
        if short:
            raise RouteError(f"{short[0].source}: --background median estimates the empty scene from each input's "
                             f"frames and needs at least {MEDIAN_MIN_FRAMES}, found {len(short[0])}; give an image of "
                             "the empty scene instead (--background FILE)")
    scene, camera, depth_camera, own = None, None, None, stage is None
    if not images_only:
        rcfg, where = scene_config(model.ckpt, spec.scene)
        # J_E learned the robot as its robot renders' camera saw it: the camera the depth along the ray is read in
        depth_camera = calibration.from_render_config(scene_config(model.ckpt)[0], "the robot renders' camera")
        if rcfg.robot.name != model.robot:
            raise typed_config.ConfigError(f"{spec.scene or where}: the scene's robot is '{rcfg.robot.name}', the "
                                           f"checkpoint's '{model.robot}'")
        stage = stage or RobotStage(rcfg)
        scene = typed_config.to_dict(rcfg)
        # The object is looked for with the robot renders' camera only where the video is taken to be of their scene.
        if spec.background is None:
            camera = calibration.from_render_config(rcfg, str(spec.scene or where))
    return BuiltRoute(JointRoute(model, batch_size, median, camera, stage, depth_camera), stage, scene, seqs, own)


def _pose(spec: RouteSpec, inputs: Path | None, open_inputs, stage: RobotStage | None, quiet: bool) -> BuiltRoute:
    seqs = open_inputs()
    is_demos = inputs is not None and (Path(inputs) / fmt.MANIFEST).is_file()
    calib = camera_for(spec, inputs)
    rcfg = typed_config.load(RenderConfig, spec.scene) if spec.scene is not None else \
        stage.cfg if stage is not None else dataset_scene(inputs if is_demos else None)[0]
    if spec.robot and spec.robot != rcfg.robot.name:
        raise typed_config.ConfigError(f"the pose route maps to the scene's robot '{rcfg.robot.name}', not "
                                       f"'{spec.robot}'")
    estimator = spec.estimator
    body = spec.mapping == "body"
    if estimator == "auto" and body:
        estimator = "mediapipe"
    elif estimator == "auto":  # the synthetic estimator where it knows the camera, else MediaPipe
        estimator = "mediapipe"
        if spec.estimator_checkpoint is not None and spec.estimator_checkpoint.is_file():
            synthetic = SyntheticEstimator(spec.estimator_checkpoint)
            try:
                synthetic.check_camera(calib, calib.height)
                estimator = synthetic
            except EstimatorError:
                pass
    own = stage is None
    stage = stage or RobotStage(rcfg)
    try:
        route = PoseRoute.build(estimator, spec.estimator_checkpoint, spec.mapping,
                                spec.checkpoint if spec.mapping == "cycleae" else None, calib, stage,
                                "cpu" if spec.device == "auto" else spec.device)
    except BaseException:
        if own:
            stage.close()
        raise
    if not quiet:
        print(f"pose route: estimator {route.estimator.name}, mapping {spec.mapping}, camera "
              f"{calib.source if calib is not None else 'none (the body mapping)'}", file=sys.stderr)
    return BuiltRoute(route, stage, typed_config.to_dict(rcfg), seqs, own)
