"""From an arm path to a demonstration: the gripper's state and events, and, where the object is seen, the grasp and
release poses put on it. Conversion (conversion/pipeline.py) and the artifact report (evaluation/artifacts.py) call
`demonstrate` alike, after post-processing a route's joints.

    demo = demonstrate(traj, frames, stage, camera, fps, repost, DemoSettings())
    demo.traj, demo.gripper, demo.meta()      # the (maybe refined) trajectory, its gripper, trajectory.json's keys

1. The gripper: the motion rule on the trajectory's TCP (conversion/gripper.py), the one estimate every route has.
2. The object (`DemoSettings.see_object`): with a camera, the scene's block is looked for in the video before
   the grasp and after the release (without events: in the first and last quarter; conversion/object_sight.py).
   Where the motion rule gave no pick and place, or gave one farther than `max_refine` from where the block is
   seen, the events are the TCP's arrivals at the seen block and goal instead (gripper source `object`).
3. Where the block is seen within `max_refine` of the grasp's TCP, the TCP path is moved onto it (the grasp on the
   block, the release on its seen goal, straight down onto each and straight up from it), the IK solved again
   along it (tool down, clear of the table, as the pose route retargets), and the joints post-processed again.
   trajectory.json says whether it was seen, where, and whether the path was refined.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from h2r.conversion import gripper as grip
from h2r.conversion.object_sight import BlockSight, find_block, guided_events, refine_tcp
from h2r.conversion.postprocess import Trajectory
from h2r.datasets.camera_file import CalibrationError
from h2r.pose.mapping import above_table
from h2r.robot.ur_ik import follow_path, tcp_position
from h2r.sim.stage import RobotStage

# Seconds of the straight vertical approach onto the seen block and the goal, and of the retreat from them: about
# the time a hand takes for its last 7 cm (the demonstrator's 10 cm approach takes 0.3-0.4 s).
APPROACH_S = 0.3


@dataclass
class DemoSettings:
    """convert.py's `--demo.key=value`."""

    # true: look for the scene's block with the route's camera and put the grasp and release on it where it is
    # seen; false: the route's own path, the object's place only from the gripper events.
    see_object: bool = True
    # metres: a block seen farther than this from the grasp's TCP is not trusted to move the path (another red
    # thing, another camera); the joint route misses the hand by about 10 cm, the pose route by about 2.
    max_refine: float = 0.15
    # with videos: execute the demonstration in physics and write replay.json and replay.mp4 beside it (a few
    # tenths of a second a demo; the block's start from the source demo's truth, the block seen, or the pick point)
    replay: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_refine) and self.max_refine >= 0):
            raise ValueError(f"demo.max_refine must be a distance in metres of at least 0, found {self.max_refine}")


@dataclass
class Demonstration:
    traj: Trajectory
    gripper: grip.GripperTrack
    tcp: np.ndarray  # [N, 3] the final trajectory's TCP
    sight: BlockSight | None
    refined: bool
    object_note: str

    def meta(self) -> dict:
        """trajectory.json's keys for the gripper and the object (the per-frame state goes beside the joints)."""
        seen = self.sight is not None and self.sight.start is not None
        return {"events": self.gripper.events_at(self.traj.t, self.tcp),
                "gripper_estimate": {"source": self.gripper.source, "method": grip.METHODS[self.gripper.source],
                                     "note": self.gripper.note},
                "object": {**self.gripper.object_points(self.tcp), "seen": seen,
                           "seen_at": self.sight.to_dict() if seen else None, "refined": self.refined,
                           "note": self.object_note,
                           "how": "pick / place: the TCP at the grasp and the release events"
                                  + ("; the path shifted onto the block seen in the video" if self.refined else "")}}


def demonstrate(traj: Trajectory, frames: Callable[[], Iterable[np.ndarray]], stage: RobotStage,
                camera, fps: float, repost: Callable[[np.ndarray], Trajectory],
                settings: DemoSettings | None = None) -> Demonstration:
    """The demonstration of a route's post-processed trajectory `traj`, its flags included (module docstring).
    `frames()` decodes the input again (only when the object is looked for); `camera`: a
    datasets.camera_file.Calibration or None; `repost(radians)` post-processes refined joints as `traj` was."""
    settings = settings or DemoSettings()
    base, offset = stage.base_pose(), stage.tcp_offset
    tcp = tcp_position(traj.q, base, offset)
    track = grip.from_motion(tcp)
    sight, refined, note = None, False, ""
    kinds = {e["kind"]: e["frame"] for e in track.events}
    n = len(tcp)
    if not settings.see_object:
        note = "not looked for (demo.see_object=false)"
    elif camera is None:
        note = "not looked for: the route has no camera"
    else:
        try:  # before the grasp and after the release; without events, the first and last quarter of the video
            sight = find_block(frames(), camera, stage.cfg.scene, kinds.get("grasp", n // 4),
                               kinds.get("release", n - 1 - n // 4))
        except CalibrationError as exc:  # a video of another shape than the camera's: not that camera
            note = f"not looked for: {exc}"
        if sight is not None and sight.start is None:
            note = "not seen before the grasp"
        elif sight is not None:
            far = {"grasp": sight.start, "release": sight.goal}
            off = [k for k in ("grasp", "release") if k not in kinds or far[k] is not None and np.linalg.norm(
                far[k][:2] - tcp[kinds[k], :2]) > settings.max_refine]
            guided = grip.guided_track(tcp, guided_events(tcp, sight)) if off else None
            if guided is not None and guided.events:
                track = guided  # the motion rule found no pick and place, or found them away from the object
                track.note = (f"the motion rule's {' and '.join(off)} "
                              f"{'was missing' if all(k not in kinds for k in off) else 'lay away from the object'}")
                kinds = {e["kind"]: e["frame"] for e in track.events}
            miss = float(np.linalg.norm(sight.start[:2] - tcp[kinds["grasp"], :2])) if "grasp" in kinds else None
            if miss is None:
                note = "seen, but no grasp to put on it"
            elif miss > settings.max_refine:
                note = (f"seen {miss * 100:.1f} cm from the grasp's TCP, beyond demo.max_refine "
                        f"({settings.max_refine * 100:.0f} cm): the path is left as the route gave it")
            else:
                approach = max(1, round(APPROACH_S * fps / traj.time_scale))
                target = above_table(refine_tcp(tcp, track.events, sight, approach_frames=approach),
                                     stage.cfg.scene)
                ik = follow_path(target, base, stage.scene.joint_space, offset, stage.scene.in_collision,
                                 home=traj.q[0])
                new = repost(ik.joints)
                # the route's own flags stay (no_person, scene_mismatch, unreachable), with the new IK's misses
                new.add_flags({k: v for k, v in traj.flags.items() if k not in new.flags})
                new.add_flags({"unreachable": ~ik.reachable})
                traj, refined = new, True
                tcp = tcp_position(traj.q, base, offset)
                note = f"seen; the grasp's TCP moved {miss * 100:.1f} cm onto it"
    return Demonstration(traj, track, tcp, sight, refined, note)
