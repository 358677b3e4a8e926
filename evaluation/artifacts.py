"""Artifact evaluation of translation models on held-out demonstrations (the numbers behind `evaluate.py report`).

Per model and demo frame: G(x), and where the model has a joint branch J_E(x), J(x) and the trajectory
(conversion's post-processing, with the video's clock kept: `timing: flag`) re-rendered in PyBullet. Then the
metrics, grouped by what they need:

- **trajectory** (a joint branch and ground truth): end-effector error in cm (FK of the trajectory's TCP against
  the hand), joint RMSE against the reference configuration (a whole turn counts as no error).
- **feasibility** (a joint branch): share of frames within the robot's limits (not clamped), clear of the table,
  free of self-collision; smoothness (mean |dq| per frame, mean |jerk| in rad/s^3); L_real's distance from J_E(x)
  to the nearest vector of the checkpoint's joint bank (normalised units).
- **images** (reference renders): SSIM, PSNR and L1 inside the robot mask of G(x) and J(x) against the ideal
  translation, and the robot silhouette IoU of each.
- **consistency** (no ground truth): does G(x) show the robot where its own joints put it? Silhouette IoU and
  SSIM between G(x) and the re-render at J_E(x), and the silhouette IoU between G(x) and the render at the
  joints the judge reads off G(x) (every model has the latter).
- **judge** (`evaluation/judge.py`): the judge's joint RMSE and end-effector error on G(x) against the reference
  (ground truth), and KID between its features of G(x) and of real robot images: the demos' reference renders,
  or the robot dataset's frames where there are none (`make_context`).
- **flicker** (none needed): the warping error of consecutive G(x), J(x) and re-render frames.
- **demonstration** (a trajectory and ground truth): the trajectory as conversion writes it (`timing: scale`), its
  gripper and object (conversion/demonstration.py), executed in physics with the block at the demo's true start
  (sim/physics.py): task success, the gripper events' F1 within 3 frames against the phases and the matched events'
  timing, and the executed TCP's distance to the hand.
What cannot be computed says why in `absent`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from h2r.conversion import gripper as grip
from h2r.conversion.demonstration import demonstrate
from h2r.conversion.inference import Translator
from h2r.conversion.pose_route import PoseRoute
from h2r.conversion.postprocess import PostprocessConfig, postprocess
from h2r.conversion.route import JointRoute, Route, RouteOutput
from h2r.datasets import camera_file as calibration
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import load_truth, read_manifest, sequence_dir
from h2r.datasets.images import read_image
from h2r.datasets.robot_frames import RobotFrames
from h2r.datasets.sequences import Sequence, image_files, open_sequences
from h2r.datasets.transforms import silhouette
from h2r.evaluation import images as im
from h2r.evaluation.judge import Judge
from h2r.evaluation.metrics import abs_dq, abs_jerk, joint_sq_error, summarise, tcp_error_cm
from h2r.pose.estimators import keypoint_error_arrays
from h2r.robot.ur_ik import tcp_position
from h2r.sim.physics import physics_of
from h2r.sim.stage import RobotStage
from h2r.translation.losses import nearest_in_bank
from tqdm import tqdm


@dataclass
class Demo:
    """One held-out sequence: its frames and, where it has them, its ground truth and reference renders."""

    name: str
    frames: np.ndarray  # uint8 [N, H, W, 3]
    fps: float
    truth: dict | None = None
    reference: np.ndarray | None = None  # uint8 [N, h, w, 3], the ideal translation
    reference_mask: np.ndarray | None = None  # bool [N, h, w]
    depth: np.ndarray | None = None  # float32 [N, H, W] metres (holes NaN), a demo rendered with --depth=true

    @property
    def seq(self) -> Sequence:
        return Sequence.from_frames(self.name, list(self.frames), self.fps, depth=self.depth)


def load_demos(path: Path, split: str = "test", max_frames: int | None = None) -> tuple[list[Demo], dict]:
    """The demos under `path` (a human-demos dataset: its `split`; or videos / frame folders, without ground
    truth), at most `max_frames` frames in all. Returns (demos, notes about what they lack)."""
    path = Path(path)
    notes: dict[str, str] = {}
    demos: list[Demo] = []
    if (path / fmt.MANIFEST).is_file():
        manifest = read_manifest(path)
        seqs = open_sequences(path, split=split, random_frames=False)  # validates the manifest and the frames
        if not seqs:
            raise fmt.DatasetFormatError(f"{path}: the '{split}' split lists no demos")
        for s in seqs:
            d = sequence_dir(path, s.name)
            truth = load_truth(path, s.name) if (d / fmt.TRUTH).is_file() else None
            ref, mask = None, None
            ref_dir = d / fmt.REFERENCE_DIR
            if (ref_dir / fmt.RGB_DIR).is_dir() and (ref_dir / fmt.MASKS).is_file():
                ref = np.stack([read_image(f) for f in image_files(ref_dir / fmt.RGB_DIR)])
                mask = fmt.unpack_masks(fmt.read_npz(ref_dir / fmt.MASKS, "reference masks", ("bits", "shape")))
            demos.append(Demo(s.name, np.stack(list(s.frames())), float(s.fps or 15.0), truth, ref, mask,
                              s.depth() if s.depth_source is not None else None))
        if not manifest.get("reference_renders", True) or any(d.reference is None for d in demos):
            notes["reference"] = f"{path} has no reference renders (rendered with --reference=false)"
    else:
        for s in open_sequences(path, decode=True):
            demos.append(Demo(s.name, np.stack(list(s.frames())), float(s.fps or 15.0)))
        notes["truth"] = f"{path} holds videos or frames without ground truth (not a human-demos dataset)"
        notes["reference"] = notes["truth"]
    if max_frames:
        kept, total = [], 0
        for d in demos:
            if total >= max_frames:
                break
            n = min(len(d.frames), max_frames - total)
            kept.append(_first(d, n))
            total += n
        demos = kept
    if not demos or sum(len(d.frames) for d in demos) == 0:
        raise fmt.DatasetFormatError(f"{path}: expected demos to evaluate, found none")
    return demos, notes


def _first(d: Demo, n: int) -> Demo:
    if n == len(d.frames):
        return d
    truth = {k: v[:n] for k, v in d.truth.items()} if d.truth is not None else None
    return Demo(d.name, d.frames[:n], d.fps, truth, None if d.reference is None else d.reference[:n],
                None if d.reference_mask is None else d.reference_mask[:n], None if d.depth is None else d.depth[:n])


@dataclass
class DemoResult:
    """Per-frame outputs and series of one model on one demo (for plots, grids and videos)."""

    name: str
    G: np.ndarray | None  # None for the pose route, which draws no robot image
    J: np.ndarray | None = None
    render: np.ndarray | None = None
    q: np.ndarray | None = None  # trajectory, radians
    q_judge: np.ndarray | None = None
    ee_error_cm: np.ndarray | None = None
    judge_ee_error_cm: np.ndarray | None = None
    series: dict = field(default_factory=dict)
    landmarks: np.ndarray | None = None  # [N, K, 2] pixels of the input (the pose route)
    figures: dict = field(default_factory=dict)  # this demo's own headline figures (PER_DEMO), for its video
    replay_frames: list | None = None  # the physics replay, frame by frame (demos with ground truth)
    replay: dict | None = None  # its result (sim.physics.ReplayResult.to_dict)


    def __len__(self) -> int:
        return len(self.G) if self.G is not None else len(self.q)


@dataclass
class Context:
    """What every model is evaluated against, computed once."""

    stage: RobotStage
    judge: Judge | None  # None: a report of pose routes alone, which draw no robot image for it
    size: int  # evaluation image size
    empty: np.ndarray  # the empty scene at `size`
    real_features: np.ndarray  # judge features of real robot renders
    empty_full: np.ndarray  # the empty scene at the render size (where a workspace-crop model's images go back)


def make_context(stage: RobotStage, judge: Judge | None, size: int, robot_dir: Path | None, demos: list[Demo],
                 real_frames: int = 600, seed: int = 0) -> Context:
    """The real set for KID is the demos' reference renders where they have them: real robot images of the same
    poses, so that KID measures the images and not the difference between demo poses and random motion. Without
    them it is the robot dataset's frames (or, lacking that, renders of random poses)."""
    empty_full = stage.render_empty()
    empty = im.resize(empty_full[None], size)[0]
    if judge is None:  # pose routes alone: no image of theirs for the judge's features
        return Context(stage, None, size, empty, np.zeros((0, 0)), empty_full)
    rng = np.random.default_rng(seed)
    if all(d.reference is not None for d in demos):
        real = np.concatenate([d.reference for d in demos])
        real = real[np.sort(rng.choice(len(real), min(real_frames, len(real)), replace=False))]
    elif robot_dir is not None and (Path(robot_dir) / fmt.MANIFEST).is_file():

        data = RobotFrames(robot_dir, load_masks=False)
        idx = rng.choice(len(data), min(real_frames, len(data)), replace=False)
        real = np.stack([data.rgb(int(i)) for i in np.sort(idx)])
    else:  # no robot dataset at hand: random poses rendered in the scene
        lo, hi = stage.task_limits
        real = np.stack(list(stage.render(rng.uniform(lo, hi, (real_frames // 3, len(lo))))))
    _, feats = judge.read(real)
    return Context(stage, judge, size, empty, feats, empty_full)


def _ee_error_cm(q: np.ndarray, hand: np.ndarray, ctx: Context) -> np.ndarray:
    """Distance (cm) from the TCP at joints `q` [N, dof] to the hand [N, 3]."""
    return tcp_error_cm(q, hand, ctx.stage.base_pose(), ctx.stage.tcp_offset)


def _score_trajectory(add, r: DemoResult, out: RouteOutput, demo: Demo, ctx: Context,
                      route: Route) -> tuple[np.ndarray, np.ndarray]:
    """Conversion's trajectory from a route's output (with the video's clock kept), its feasibility and
    smoothness, its re-render, and against the ground truth its end-effector and joint errors. Fills `r` and
    returns the re-render and its mask at the evaluation size."""
    stage, size = ctx.stage, ctx.size
    traj = postprocess(out.radians, demo.fps, route.joint_limits, stage.robot_limits, stage.max_velocity,
                       route.joint_names, PostprocessConfig(timing="flag"))
    traj.add_flags(out.flags)
    traj.flags.update(stage.collision_flags(traj.q, 0.0))
    r.q = traj.q
    rendered, masks = zip(*stage.render_with_masks(traj.q), strict=True)
    r.render = np.stack(rendered)
    R, M = im.resize(r.render, size), im.resize(np.stack(masks), size, nearest=True)
    add("flicker_render", im.warping_error(R))
    add("within_limits", ~traj.flags["clamped"])
    add("clear_of_table", ~traj.flags["table_collision"])
    add("free_of_self_collision", ~traj.flags["self_collision"])
    add("mean_abs_dq_rad", abs_dq(traj.q))
    add("mean_abs_jerk_rad_s3", abs_jerk(traj.q, demo.fps))
    if demo.truth is not None:
        r.ee_error_cm = _ee_error_cm(r.q, demo.truth["hand_position"], ctx)
        add("ee_error_cm", r.ee_error_cm)
        add("_joint_sq", joint_sq_error(r.q, demo.truth["robot_joints_rad"]).reshape(-1))
        r.series["reference_q"] = demo.truth["robot_joints_rad"]
    if demo.reference is not None:
        ref = im.resize(demo.reference, size)
        mask = im.resize(demo.reference_mask, size, nearest=True)
        add("ssim_render", im.ssim(R, ref))
        add("psnr_render", im.psnr(R, ref))
        add("l1_mask_render", im.masked_l1(R, ref, mask))
        add("iou_render", im.iou(M, mask))
        # By the method G(x) is scored with: what a G(x) that drew the trajectory's robot exactly would score.
        add("iou_render_silhouette", im.iou(silhouette(R, ctx.empty), mask))
    if demo.truth is not None:
        _score_demonstration(add, r, out, demo, ctx, route)
    return R, M


def _score_demonstration(add, r: DemoResult, out: RouteOutput, demo: Demo, ctx: Context, route: Route) -> None:
    """The demonstration conversion writes (timing scaled to the robot's limits, the gripper, the object seen)
    executed in physics from the demo's true block start; its success, events and TCP error. Fills `r.replay`."""
    stage = ctx.stage

    def repost(radians: np.ndarray):
        return postprocess(radians, demo.fps, route.joint_limits, stage.robot_limits, stage.max_velocity,
                           route.joint_names, PostprocessConfig())

    traj = repost(out.radians)
    traj.add_flags(out.flags)
    shown = demonstrate(traj, lambda: iter(demo.frames), stage, getattr(route, "camera", None), demo.fps, repost)
    truth = demo.truth
    score = grip.event_f1(shown.gripper.events, grip.from_phases(truth["phase"], truth["hand_position"]).events)
    add("event_f1", score["f1"])
    add("_event_timing_frames", score["timing_frames"])
    add("demo_ee_error_cm", _ee_error_cm(shown.traj.q, truth["hand_position"], ctx))
    r.replay_frames = []
    result = physics_of(stage).run(shown.traj.q, shown.traj.t, shown.gripper.state, truth["block_position"][0],
                             truth["block_position"][-1][:2], on_frame=lambda i: r.replay_frames.append(
                                 stage.snapshot()[0]))
    r.replay = {**result.to_dict(), "object_refined": shown.refined}
    add("replay_success", float(result.success))
    if result.placed_error_cm is not None:
        add("placed_error_cm", result.placed_error_cm)


# A demo's own figures, shown with its video: (key, what of its per-frame values).
PER_DEMO = (("iou_G", np.mean), ("iou_J", np.mean), ("iou_render_silhouette", np.mean), ("ee_error_cm", np.median),
            ("judge_to_trajectory_cm", np.median), ("replay_success", np.mean), ("placed_error_cm", np.mean))


def _demo_figures(acc: dict[str, list], start: dict[str, int]) -> dict[str, float]:
    """The PER_DEMO figures of the values `acc` gained since `start` (each key's list length before the demo)."""
    out = {}
    for key, stat in PER_DEMO:
        new = acc.get(key, [])[start.get(key, 0):]
        if new:
            out[key] = float(stat(np.concatenate(new)))
    return out


def _summarise(acc: dict[str, list], demos: list[Demo]) -> tuple[dict, dict]:
    """Per-frame values -> the reported figures (evaluation/metrics.summarise) with the frame count; and the raw
    arrays."""
    cat = {k: np.concatenate(v) for k, v in acc.items()}
    return {"frames": float(sum(len(d.frames) for d in demos)), **summarise(cat)}, cat


def _event_timing(m: dict, cat: dict) -> None:
    """The matched gripper events' mean timing error (frames), where any matched."""
    t = cat.get("_event_timing_frames")
    if t is not None and t.size:
        m["event_timing_frames"] = float(np.mean(t))


# Metrics that need more than one frame: (key prefix, frames needed, in one demo or over all, what is measured).
NEEDS_FRAMES = (("flicker_", 2, "demo", "consecutive frames"), ("mean_abs_dq_rad", 2, "demo", "consecutive frames"),
                ("mean_abs_jerk_rad_s3", 4, "demo", "a third difference over 4 frames"),
                ("kid", 2, "all", "two sets of at least 2 frames"))


def _explain_missing(m: dict, absent: dict, demos: list[Demo]) -> dict:
    """Every metric left without a value says why in `absent` (under its own key when its group has no reason);
    values that are not finite (KID of too few frames) become None with the same reason."""
    have = {"demo": max((len(d.frames) for d in demos), default=0), "all": sum(len(d.frames) for d in demos)}
    for key, value in list(m.items()):
        if value is not None and np.isfinite(value):
            continue
        m[key] = None
        for prefix, n, over, what in NEEDS_FRAMES:
            if key.startswith(prefix) and have[over] < n:
                where = "a demo of at least" if over == "demo" else "at least"
                found = "the longest has" if over == "demo" else "the demos have"
                absent.setdefault(key, f"needs {what}: {where} {n} frames, {found} {have[over]}")
    return absent


def evaluate_model(model: Translator, demos: list[Demo], ctx: Context, notes: dict, batch_size: int = 32,
                   progress: bool = True, label: str = "",
                   median_background: bool = False) -> tuple[dict, dict, list[DemoResult]]:
    """(metrics, absent: group -> reason, per-demo results) of one model on `demos`. `median_background`: its
    silhouette J_E reads each demo against that demo's own estimated empty scene (`convert.py --background median`)."""
    stage, judge, size = ctx.stage, ctx.judge, ctx.size
    # The object is looked for with the robot renders' camera where the demos are taken to be of their scene.
    renders = calibration.from_render_config(stage.cfg, "the robot renders' camera")
    route = JointRoute(model, batch_size, median_background, None if median_background else renders, stage, renders)
    acc: dict[str, list] = {}
    results = []

    def add(key, values):
        acc.setdefault(key, []).append(np.atleast_1d(np.asarray(values, float)))

    for demo in tqdm(demos, desc=label or model.path.stem, unit="demo",
                     disable=not progress, leave=False):
        start = {k: len(v) for k, v in acc.items()}
        out = route.joints(demo.seq, images=True) if model.has_joints else route.images(demo.seq)
        res = out.extras
        box = model.preprocess.box
        full = im.resize(ctx.empty_full[None], demo.frames.shape[1])[0]
        if box is not None:  # a workspace-crop model: its images back into full frames over the empty scene
            res = {**res, **{k: im.paste_box(res[k], box, full) for k in ("G", "J") if k in res}}
        empty_seen = im.round_trip(full, model.preprocess, size)  # the empty scene as the model gives it back
        r = DemoResult(demo.name, res["G"], res.get("J"))
        G = im.resize(res["G"], size)
        r.q_judge, g_feats = judge.read(res["G"])
        add("_judge_features", g_feats.reshape(-1))
        judge_render, judge_mask = zip(*stage.render_with_masks(r.q_judge), strict=True)
        sil_g = silhouette(G, empty_seen)
        add("consistency_judge_iou", im.iou(sil_g, im.resize(np.stack(judge_mask), size, nearest=True)))
        add("flicker_G", im.warping_error(G))
        if model.has_joints:
            J = im.resize(res["J"], size)
            R, M = _score_trajectory(add, r, out, demo, ctx, route)
            # Does G(x) show the robot where the trajectory puts it? The judge's reading of G(x) against the
            # trajectory, and (its floor) the judge's reading of the trajectory's own re-render.
            tcp = tcp_position(r.q, ctx.stage.base_pose(), ctx.stage.tcp_offset)
            add("judge_to_trajectory_cm", _ee_error_cm(r.q_judge, tcp, ctx))
            add("judge_render_to_trajectory_cm", _ee_error_cm(judge.read(r.render)[0], tcp, ctx))
            add("consistency_iou", im.iou(sil_g, M))
            add("consistency_ssim", im.ssim(G, R))
            add("flicker_J", im.warping_error(J))
            b = model.ckpt.joint_bank
            if b is not None:
                z = res["joints_norm"]
                near = nearest_in_bank(torch.as_tensor(z), torch.as_tensor(b, dtype=torch.float32)).numpy()
                add("l_real_distance", np.linalg.norm(z - b[near], axis=1))  # L_real's distance, in float64
        if demo.truth is not None:
            hand = demo.truth["hand_position"]
            ref_q = demo.truth["robot_joints_rad"]
            r.judge_ee_error_cm = _ee_error_cm(r.q_judge, hand, ctx)
            add("judge_ee_error_cm", r.judge_ee_error_cm)
            add("_judge_sq", joint_sq_error(r.q_judge, ref_q).reshape(-1))
            r.series["reference_q"] = ref_q
        if demo.reference is not None:
            ref = im.resize(demo.reference, size)
            mask = im.resize(demo.reference_mask, size, nearest=True)
            for name, img in (("G", G), ("J", J if model.has_joints else None)):
                if img is None:
                    continue
                add(f"ssim_{name}", im.ssim(img, ref))
                add(f"psnr_{name}", im.psnr(img, ref))
                add(f"l1_mask_{name}", im.masked_l1(img, ref, mask))
                add(f"iou_{name}", im.iou(sil_g if name == "G" else silhouette(img, empty_seen), mask))
        r.figures = _demo_figures(acc, start)
        results.append(r)

    m, cat = _summarise(acc, demos)
    _event_timing(m, cat)
    feats = cat["_judge_features"].reshape(-1, ctx.real_features.shape[1])
    m["kid"], m["kid_std"] = im.kid(feats, ctx.real_features)
    absent = {}
    if not model.has_joints:
        absent["trajectory"] = absent["feasibility"] = (
            f"a '{model.mode}' model has no joint branch: no J_E(x), J(x) or trajectory")
        absent["consistency"] = "G(x) against the re-render at J_E(x) needs a joint branch (the judge's is given)"
    if demos[0].truth is None:
        absent["demonstration"] = notes.get("truth", "no ground truth")
        absent["trajectory"] = absent.get("trajectory") or notes.get("truth", "no ground truth")
        absent["judge_error"] = notes.get("truth", "no ground truth")
    if demos[0].reference is None:
        absent["images"] = notes.get("reference", "no reference renders")
    return m, _explain_missing(m, absent, demos), results


def evaluate_route(route: PoseRoute, demos: list[Demo], ctx: Context, notes: dict, progress: bool = True,
                   label: str = "") -> tuple[dict, dict, list[DemoResult]]:
    """(metrics, absent, per-demo results) of the pose route (conversion/pose_route.py) on `demos`: the same
    trajectory, feasibility, re-render and flicker metrics as a joint model, and the estimator's own errors."""

    acc: dict[str, list] = {}
    results = []

    def add(key, values):
        acc.setdefault(key, []).append(np.atleast_1d(np.asarray(values, float)))

    for demo in tqdm(demos, desc=label or route.name, unit="demo", disable=not progress, leave=False):
        start = {k: len(v) for k, v in acc.items()}
        out = route.joints(demo.seq)
        lm = out.extras["landmarks"]
        r = DemoResult(demo.name, None, landmarks=lm.uv)
        _score_trajectory(add, r, out, demo, ctx, route)
        add("person_found", lm.found)
        add("unreachable", out.flags["unreachable"])
        if demo.truth is not None and lm.found.any():
            e = keypoint_error_arrays(lm, demo.truth)
            add("_hand_2d_px", e["hand_2d_px"])
            add("_hand_3d_cm", e["hand_3d_cm"])
            add("keypoints_2d_px", e["keypoints_2d_px"])
        r.figures = _demo_figures(acc, start)
        results.append(r)
    m, cat = _summarise(acc, demos)
    _event_timing(m, cat)
    for key in ("_hand_2d_px", "_hand_3d_cm"):
        if key in cat and cat[key].size:
            m[f"estimator{key}_median"] = float(np.median(cat[key]))
            m[f"estimator{key}_p90"] = float(np.percentile(cat[key], 90))
    absent = {"consistency": "the pose route draws no robot image G(x) to compare",
              "judge_error": "the pose route draws no robot image for the judge to read",
              "judge": "the pose route draws no robot image G(x)",
              "flicker": "the pose route draws no G(x) or J(x) (the re-render's flicker is given)"}
    if demos[0].truth is None:
        absent["trajectory"] = notes.get("truth", "no ground truth")
        absent["demonstration"] = notes.get("truth", "no ground truth")
        absent["estimator"] = notes.get("truth", "no ground truth")
    if demos[0].reference is None:
        absent["images"] = notes.get("reference", "no reference renders")
    return m, _explain_missing(m, absent, demos), results


def reference_floor(demos: list[Demo], ctx: Context) -> tuple[dict, dict]:
    """The same image, judge and flicker metrics on the reference renders themselves: what a perfect
    translation would score (silhouette IoU < 1 measures the silhouette method, judge errors the judge)."""
    if demos[0].reference is None:
        return {}, {"all": "no reference renders"}
    acc: dict[str, list] = {}
    for d in demos:
        ref = im.resize(d.reference, ctx.size)
        mask = im.resize(d.reference_mask, ctx.size, nearest=True)
        acc.setdefault("iou_G", []).append(im.iou(silhouette(ref, ctx.empty), mask))
        acc.setdefault("flicker_G", []).append(im.warping_error(ref))
        if ctx.judge is None:
            continue
        q, _ = ctx.judge.read(d.reference)
        if d.truth is not None:
            acc.setdefault("judge_ee_error_cm", []).append(_ee_error_cm(q, d.truth["hand_position"], ctx))
            acc.setdefault("_judge_sq", []).append(joint_sq_error(q, d.truth["robot_joints_rad"]).reshape(-1))
    return summarise({k: np.concatenate(v) for k, v in acc.items()}), {}
