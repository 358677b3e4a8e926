"""The pose route of `convert.py --route pose`: a pose estimator on the video, then a mapping to UR10 joints.

    route = PoseRoute.build("synthetic", "runs/pose_estimator/estimator.pt", "retarget", None, calib, stage)
    out = route.joints(seq)      # RouteOutput(radians, {"no_person": ..., "unreachable": ...}, {"landmarks": ...})

A `conversion.route.Route`, as the joint route is: the robot, its joint names and normalisation, an identity
recorded in every trajectory, and `joints(seq)`; its joints go through the same post-processing, collision checks
and outputs as the joint route's (conversion/pipeline.py). The per-frame flags `no_person` (filled by
interpolation) and `unreachable` (the IK held the last solution) are added to the trajectory's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from h2r.conversion.route import RouteOutput, arm_tip
from h2r.datasets.depth import DEPTH_AGREE, DEPTH_SURFACE, DepthError, depth_at
from h2r.datasets.sequences import DEFAULT_FPS
from h2r.pose.estimators import Landmarks, load_estimator
from h2r.pose.mapping import (
    CycleAEMapping,
    body_targets,
    builtin_cycleae,
    fill_missing,
    implausible_track,
    reach_into,
    retarget,
    task_workspace,
)
from h2r.sim.skeleton import KEYPOINTS

# Skeleton edges drawn on the input frames (KEYPOINTS names).
EDGES = [("head", "torso"), ("torso", "left_shoulder"), ("torso", "right_shoulder"),
         ("left_shoulder", "left_elbow"), ("left_elbow", "left_wrist"), ("left_wrist", "left_hand"),
         ("right_shoulder", "right_elbow"), ("right_elbow", "right_wrist"), ("right_wrist", "right_hand")]


# (hand, elbow) keypoint indices of the left and the right arm; the right hand is the one the route follows
ARMS = tuple((KEYPOINTS.index(f"{side}_hand"), KEYPOINTS.index(f"{side}_elbow")) for side in ("left", "right"))
RIGHT_HAND = KEYPOINTS.index("right_hand")


@dataclass
class PoseRoute:
    kind = "pose"
    estimator: object  # pose.estimators.SyntheticEstimator or MediaPipeEstimator
    mapping: str  # "retarget" or "cycleae"
    cae: CycleAEMapping | None
    calib: object  # datasets.camera_file.Calibration
    stage: object  # sim.stage.RobotStage

    @classmethod
    def build(cls, estimator, estimator_checkpoint: Path | None, mapping: str, cae_checkpoint: Path | None,
              calib, stage, device: str = "cpu") -> PoseRoute:
        """`estimator`: a name of pose.estimators.ESTIMATORS, or an estimator already loaded."""
        est = load_estimator(estimator, estimator_checkpoint, device) if isinstance(estimator, str) else estimator
        cae = None
        if mapping == "cycleae":
            cae = CycleAEMapping.load(cae_checkpoint) if cae_checkpoint else builtin_cycleae()
        return cls(est, mapping, cae, calib, stage)

    # -- what conversion asks of a model ---------------------------------------------------------------------
    @property
    def robot(self) -> str:
        return self.stage.cfg.robot.name

    @property
    def joint_names(self) -> list[str]:
        return self.stage.names

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.stage.task_limits


    @property
    def name(self) -> str:
        return f"pose/{self.estimator.name}/{self.mapping}"

    def identity(self) -> dict:
        out = {"route": "pose", "estimator": self.estimator.name, "mapping": self.mapping,
               "camera": self.calib.to_dict() if self.calib is not None else None}
        if getattr(self.estimator, "path", None) is not None:
            out["estimator_checkpoint"] = str(self.estimator.path)
        if self.cae is not None:
            out["cycleae"] = {"path": str(self.cae.path) if self.cae.path else None, **self.cae.info}
        return out

    # -- inference -------------------------------------------------------------------------------------------
    def landmarks(self, seq) -> Landmarks:
        """The estimator's landmarks of `seq`, with the person's pixels where the depth lift will read them."""
        if self.mapping == "body" and self.estimator.name == "mediapipe":
            # body-centred keypoints need no camera pose; a lens's distortion is taken out first
            return self.estimator.estimate(self._undistorted(seq.frames()), None)
        return self.estimator.estimate(seq.frames(), self.calib, person=seq.depth_source is not None)

    def _undistorted(self, frames):
        """The frames as an ideal pinhole camera would film them, where the camera file gives a distortion."""
        if self.calib is None or not any(self.calib.distortion):
            yield from frames
            return
        for frame in frames:
            c = self.calib.for_image(frame.shape[1], frame.shape[0])
            yield cv2.undistort(frame, c.K, np.asarray(c.distortion, float))

    @property
    def camera(self):
        """The camera the object is looked for with (conversion/demonstration.py): the route's calibration where it
        places the camera in the robot's frame; none for the body mapping, which gives the motion's shape in the
        robot's workspace, not the hand's place in the room."""
        if self.mapping == "body" or self.calib is None or not self.calib.posed:
            return None
        return self.calib

    def joints_from(self, lm: Landmarks, source: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(joints [N, dof] radians, flags) from landmarks."""
        # The body mapping reads any rigid, metric keypoints: MediaPipe's body-centred ones, else the world's (the
        # synthetic estimator's, whose camera puts them in the room)
        key = "body" if self.mapping == "body" and lm.body is not None else "world"
        world, no_person = fill_missing(lm, source, key)
        if self.mapping == "body":  # the hand's motion fitted into the robot's workspace, through the same IK
            cfg = self.stage.cfg
            targets, clamped = body_targets(world, cfg.scene, cfg.motion)
            lo, hi = task_workspace(cfg.scene, cfg.motion)
            q, moved, unreachable = reach_into(targets, self.stage, (lo + hi) / 2)
            return q, {"no_person": no_person, "unreachable": unreachable, "clamped": clamped | moved}
        elif self.mapping == "retarget":
            q, unreachable = retarget(world, self.stage)
        else:
            q, unreachable = self.cae.map(world), np.zeros(len(world), bool)
        return q, {"no_person": no_person, "unreachable": unreachable}

    def lift(self, lm: Landmarks, seq) -> tuple[Landmarks, dict]:
        """The landmarks' world points from the depth frames aligned to `seq` (a keypoint's pixel and the depth
        there, `datasets.depth.depth_at`, back through the camera), where the sequence has depth and the camera is
        placed in the robot's frame. A keypoint with no depth there (a hole), or whose depth lies more than
        `DEPTH_AGREE` from the estimator's own (the keypoint is hidden: the depth is of what is in front of it, or
        behind), keeps the estimator's point. Where the estimator gives the person's pixels (MediaPipe), each hand is
        then the arm's tip in the depth there (`conversion.route.arm_tip`). Returns the landmarks and what was done
        (trajectory.json `depth`)."""
        if seq.depth_source is None or self.mapping == "body" or self.calib is None or not self.calib.posed:
            return lm, {"used": False, "why": "no depth frames" if seq.depth_source is None else
                        "the body mapping places no point in the room" if self.mapping == "body" else
                        "the camera file does not place the camera"}
        n = len(lm)
        first = next(iter(seq.frames()))
        depth = seq.depth(scale=self.calib.depth_scale)  # in --depth-scale's units, else the camera file's, else mm
        if len(depth) != n:
            raise DepthError(f"{seq.depth_source}: {len(depth)} depth frames for a video of {n}; expected one per "
                             "frame")
        calib = self.calib.for_image(first.shape[1], first.shape[0])
        world = np.array(lm.world, float)
        used = np.zeros(world.shape[:2], bool)
        tips = np.zeros((n, 2), bool)  # per frame: the left and the right hand from the arm's tip
        for i in np.flatnonzero(lm.found):
            z = depth_at(depth[i], lm.uv[i])
            own = calib.depth(world[i])
            ok = np.isfinite(z) & (~np.isfinite(own) | (np.abs(z - own) < DEPTH_AGREE))
            if ok.any():
                world[i, ok] = calib.backproject(lm.uv[i, ok], z[ok] + DEPTH_SURFACE)
                used[i] = ok
            if lm.person is not None:
                for side, (hand, elbow) in enumerate(ARMS):
                    tip = arm_tip(world[i, hand], world[i, elbow], depth[i], lm.person[i], calib)
                    if tip is not None:
                        world[i, hand], tips[i, side] = tip, True
        hand = used[:, RIGHT_HAND][lm.found]
        note = {"used": True, "source": str(seq.depth_source),
                "right_hand_frames_from_depth": float(hand.mean()) if hand.size else 0.0}
        if lm.person is not None:
            note["right_hand_frames_from_arm_tip"] = float(tips[lm.found, 1].mean()) if lm.found.any() else 0.0
        # in the room, a hand that leaps away and back is the estimator's: those frames are filled as if missed
        off = implausible_track(world[:, RIGHT_HAND], lm.found, seq.fps or DEFAULT_FPS)
        note["right_hand_frames_implausible"] = int(off.sum())
        return Landmarks(lm.uv, world, lm.score, lm.found & ~off, lm.estimator, lm.body, lm.person), note

    def joints(self, seq, images: bool = False, progress: bool = False) -> RouteOutput:
        """The route on `seq` (the pose route draws no robot images: `images` asks for nothing more)."""
        seen = self.landmarks(seq)
        lm, depth_note = self.lift(seen, seq)
        q, flags = self.joints_from(lm, str(seq.source))
        if depth_note["used"]:  # frames the lift set aside: filled as the missed ones are, but flagged apart
            flags["implausible_hand"] = seen.found & ~lm.found
            flags["no_person"] = flags["no_person"] & ~flags["implausible_hand"]
        meta = {"depth": depth_note, "landmarks": {"keypoints": list(KEYPOINTS), "estimator": lm.estimator,
                              "found": seen.found.tolist(), "score": np.round(lm.score, 4).tolist(),
                              "uv": np.round(lm.uv, 2).tolist(), "world": np.round(lm.world, 4).tolist()}}
        return RouteOutput(q, flags, {"landmarks": lm, "meta": meta})


def draw_landmarks(frame: np.ndarray, uv: np.ndarray, height: int = 256) -> np.ndarray:
    """The frame upscaled to `height` with the skeleton drawn (nothing where the keypoints are NaN)."""
    h, w = frame.shape[:2]
    s = height / h
    img = cv2.resize(frame, (round(w * s), height), interpolation=cv2.INTER_LINEAR if s > 1 else cv2.INTER_AREA)
    img = np.ascontiguousarray(img)
    if not np.isfinite(uv).all():
        return img
    pts = {k: (int(round(u * s)), int(round(v * s))) for k, (u, v) in zip(KEYPOINTS, uv, strict=True)}
    for a, b in EDGES:
        cv2.line(img, pts[a], pts[b], (255, 220, 0), max(1, height // 160), cv2.LINE_AA)
    for k, p in pts.items():
        cv2.circle(img, p, max(2, height // 80), (255, 60, 60) if k == "right_hand" else (255, 255, 255), -1,
                   cv2.LINE_AA)
    return img
