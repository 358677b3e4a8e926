"""`convert.py --replay TRAJECTORY --physics`: a converted demonstration executed in physics (sim/physics.py),
judged by whether the block ends where the person put it.

    task = replay_task(traj, stage, block=None)        # where the block starts and should end, and who says so
    report = physics_replay(traj, stage, task, out_dir, videos=True)

Where the block starts: `--block X,Y` where given, else the source demo's ground truth when the trajectory was
converted from a demos dataset that holds one (its sequence.json `block_start`, resting on the table), else where
the video showed it (trajectory.json `object.seen_at`), else the trajectory's own pick point (the TCP at its grasp
event). Where it should end: the demo's `goal`, else where the video showed it put, else the trajectory's place
point (the release event's TCP), which tests only that the robot carries what it picked to where it let go. The
gripper and its events: the trajectory's own (format 2), else estimated from its TCP's motion (conversion/gripper.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from h2r.conversion import gripper as grip
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import read_manifest
from h2r.datasets.video import write_video
from h2r.robot.ur_ik import tcp_position
from h2r.sim.physics import PhysicsReplay, PhysicsSettings, physics_of
from h2r.sim.stage import RobotStage


@dataclass
class ReplayTask:
    block_start: list[float]  # x, y, z of the block's centre (z resting on the table)
    goal: list[float] | None  # x, y
    block_from: str  # "ground truth", "--block", "the trajectory's pick point"
    goal_from: str | None
    demo: str | None  # the source demo's name, where the trajectory came from one


def demo_ground_truth(source: str | Path | None) -> tuple[str, dict] | None:
    """(demo name, its manifest entry) when `source` (trajectory.json's source path) is a demo of a human-demos
    dataset (ROOT/demos/NAME/rgb), else None."""
    if not source:
        return None
    path = Path(source)
    if path.name != fmt.RGB_DIR or path.parent.parent.name != fmt.DEMOS_DIR:
        return None
    root = path.parents[2]
    if not (root / fmt.MANIFEST).is_file():
        return None
    try:
        manifest = read_manifest(root)
    except fmt.DatasetFormatError:
        return None
    entry = next((d for d in manifest.get("demos") or [] if d.get("name") == path.parent.name), None)
    if entry is None or "block_start" not in entry or "goal" not in entry:
        return None
    return path.parent.name, entry


def gripper_of(traj: dict, tcp: np.ndarray) -> tuple[np.ndarray, str]:
    """The trajectory's gripper state [N] and where it comes from (its own, or estimated from its motion)."""
    if traj.get("gripper") is not None:
        return traj["gripper"], "the trajectory's"
    return grip.from_motion(tcp).state, "estimated from the trajectory's motion (it records no gripper)"


def parse_block(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError as exc:
        raise ValueError(f"--block: expected X,Y in metres in the robot's frame (e.g. 0.55,-0.35), found "
                         f"{text!r}") from exc
    if not (np.isfinite(x) and np.isfinite(y)):
        raise ValueError(f"--block: expected finite X,Y in metres, found {text!r}")
    return x, y


def replay_task(traj: dict, stage: RobotStage, block: tuple[float, float] | None = None) -> ReplayTask:
    """Where the block starts and should end for this trajectory (module docstring)."""
    rest_z = stage.cfg.scene.block_rest_height
    meta = traj.get("meta") or {}
    found = demo_ground_truth((meta.get("source") or {}).get("path"))
    events = meta.get("events")
    if events is None:  # a trajectory that records none (.npy, .csv, format 1): the motion rule on its TCP
        tcp = tcp_position(traj["q"], stage.base_pose(), stage.tcp_offset)
        events = [{**e, "tcp": tcp[e["frame"]].tolist()} for e in grip.from_motion(tcp).events]
    picks = [e["tcp"] for e in events if e.get("kind") == "grasp" and e.get("tcp")]
    places = [e["tcp"] for e in events if e.get("kind") == "release" and e.get("tcp")]
    demo = found[0] if found else None
    seen = (meta.get("object") or {}).get("seen_at") or {}
    if block is not None:
        start, block_from = [block[0], block[1], rest_z], "--block"
    elif found:
        start, block_from = [*map(float, found[1]["block_start"][:2]), rest_z], f"ground truth ({demo})"
    elif seen.get("start"):
        start, block_from = [*map(float, seen["start"][:2]), rest_z], "the block seen in the video"
    elif picks:
        start, block_from = [picks[0][0], picks[0][1], rest_z], "the trajectory's pick point (its grasp event)"
    else:
        raise ValueError(f"{traj['source']}: the block's start is not known (no source demo with ground truth, no "
                         "grasp event in the trajectory); give --block X,Y")
    if found:
        goal, goal_from = [float(v) for v in found[1]["goal"][:2]], f"ground truth ({demo})"
    elif seen.get("goal"):
        goal, goal_from = [float(v) for v in seen["goal"][:2]], "where the video shows the block put"
    elif places:
        goal, goal_from = [places[-1][0], places[-1][1]], "the trajectory's place point (its release event)"
    else:
        goal, goal_from = None, None
    return ReplayTask(start, goal, block_from, goal_from, demo)


def physics_replay(traj: dict, stage: RobotStage, task: ReplayTask, out: Path | None, videos: bool = True,
                   clearance: float = 0.0, settings: PhysicsSettings | None = None,
                   physics: PhysicsReplay | None = None) -> dict:
    """Execute `traj` (conversion.outputs.read_trajectory's dict) in physics; write `out`/replay.json (and
    replay.mp4 with `videos`) when `out` is given; return the report."""
    q = traj["q"]
    t = np.asarray((traj.get("meta") or {}).get("time_s") or np.arange(len(q)) / traj["fps"], float)
    if len(t) != len(q) or np.any(np.diff(t) <= 0):
        raise ValueError(f"{traj['source']}: expected one increasing time stamp per frame, found {len(t)} for "
                         f"{len(q)} frames")
    tcp = tcp_position(q, stage.base_pose(), stage.tcp_offset)
    gripper, gripper_from = gripper_of(traj, tcp)
    physics = physics or physics_of(stage, settings)
    frames: list[np.ndarray] = []
    on_frame = (lambda i: frames.append(stage.snapshot()[0])) if videos and out is not None else None
    result = physics.run(q, t, gripper, task.block_start, task.goal, on_frame=on_frame, clearance=clearance)
    report = {"trajectory": traj["source"], "frames": len(q), "fps": traj["fps"], **result.to_dict(),
              "block_from": task.block_from, "goal_from": task.goal_from, "demo": task.demo,
              "gripper_from": gripper_from, "settings": vars(physics.s)}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        if frames:
            write_video(out / "replay.mp4", frames, traj["fps"])
        fmt.write_json_atomic(out / "replay.json", json.loads(json.dumps(report)))
    return report
