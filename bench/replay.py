"""Does a converted demonstration do the task? Each route's trajectories of held-out demos executed in physics
(sim/physics.py: the UR10 position-controlled along the trajectory, the fingers closing and opening at its gripper
events, a free block at the demo's true start), beside the instrument check and the cm figures. Prints a table and
writes JSON.

    .venv/bin/python bench/replay.py [--route NAME='convert.py arguments' ...] [--sets test,seed1,seed3]
        [--videos] [--out bench/results/replay.json]

Rows, per demo set (the built-in test split, and every demo of sets rendered with other seeds: no model trained on
them; `depth_test` and `depth_seed1` are the test and seed-1 demos with their depth frames, which convert.py reads by
itself, `--depth none` ignores):
- `reference`: the demo's ground-truth robot trajectory (robot_joints_rad) with the true grasp and release (from the
  phases): the instrument. It must succeed on every demo.
- `reference, motion events`: the same joints, the gripper from the motion rule on their TCP (conversion/gripper.py):
  what the events alone cost.
- `reference shifted N cm`: the true TCP path moved N cm along x, through the IK again, true events: how far off a
  trajectory may be and still do the task. 10 cm must fail.
- `constant (train mean hand)`: one pose held, the built-in train demos' mean hand through the IK: the baseline a
  route must beat (its TCP-hand figure; it never picks anything).
- each `--route`: convert.py on the set (--videos=false; kept under runs/bench/replay/ROUTE/SET, delete it to convert
  again), its own gripper events, replayed with the block at the demo's true start.
Figures: replay success (the block at rest within 3 cm of the goal, no collision flag), event F1 within 3 frames
(grasp and release against the phases) and the timing error of matched events, the placed error, the gripper's TCP
to the hand (median over frames, cm), and why the failures failed.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from h2r.conversion import gripper as grip
from h2r.conversion.outputs import read_trajectory
from h2r.conversion.replay import physics_replay, replay_task
from h2r.datasets.format import RGB_DIR, dataset_scene, write_json_atomic
from h2r.datasets.human_demos import load_truth, read_manifest, sequence_dir
from h2r.evaluation.metrics import tcp_error_cm
from h2r.robot.ur_ik import follow_path, tcp_position
from h2r.sim.physics import physics_of
from h2r.sim.stage import RobotStage

from bench.machine import cpu_name

PY = sys.executable
# name -> (folder, split, how it is rendered when missing)
SETS = {"test": ("data/demo/human", "test", None),
        "seed1": ("data/bench/demos_seed1", "all", ["--demos", "10", "--seed", "1"]),
        "seed3": ("data/bench/demos_seed3", "all", ["--demos", "12", "--seed", "3"]),
        # the same demos as test and seed1 with their depth frames (bench/depth_pose.py's sets): a route converts them
        # with depth by itself (convert.py reads a demo's depth/), and without it given `--depth none`
        "depth_test": ("data/bench/depth_seed0", "test", ["--demos", "20", "--seed", "0", "--depth=true"]),
        "depth_seed1": ("data/bench/depth_seed1", "all", ["--demos", "10", "--seed", "1", "--depth=true"])}
ROUTES = {"pose_synthetic": "--route pose --estimator synthetic "
                            "--estimator-checkpoint runs/pose_estimator/estimator.pt",
          "joint": "--checkpoint runs/quick_renderer/checkpoints/final.pt",
          "pose_mediapipe": "--route pose --estimator mediapipe",
          # the routes' own paths: what seeing the object buys
          "pose_synthetic, own path": "--route pose --estimator synthetic "
                                      "--estimator-checkpoint runs/pose_estimator/estimator.pt --demo.see_object=false",
          "joint, own path": "--checkpoint runs/quick_renderer/checkpoints/final.pt --demo.see_object=false"}
SHIFTS_CM = (1, 2, 3, 5, 10)
TOLERANCE = 3  # frames, for the event F1


def ensure_set(name: str) -> Path:
    folder, _, render = SETS[name]
    root = ROOT / folder
    if not (root / "dataset.json").is_file():
        if render is None:
            raise SystemExit(f"{root}: missing; run make demo first")
        subprocess.run([PY, "-m", "render", "human-demos", "--out", str(root), "--random-frames", "0", "--size",
                        "128", "--workers", "2", "--quiet", *render], check=True, cwd=ROOT)
    return root


def demos_of(root: Path, split: str) -> list[dict]:
    m = read_manifest(root)
    names = set(m["splits"][split]) if split != "all" else {d["name"] for d in m["demos"]}
    return [d for d in m["demos"] if d["name"] in names]


def convert(route: str, args: str, set_name: str, runs: Path) -> Path:
    out = runs / route.replace(", ", "_").replace(" ", "_") / set_name
    if not (out / "index.json").is_file():
        root, split = ROOT / SETS[set_name][0], SETS[set_name][1]
        cmd = [PY, "convert.py", *shlex.split(args), "--input", str(root), "--split", split, "--out", str(out),
               "--videos=false", "--quiet"]
        print("$", " ".join(cmd), file=sys.stderr)
        subprocess.run(cmd, check=True, cwd=ROOT)
    return out


class Scorer:
    """One set's demos, their truth and one physics stage."""

    def __init__(self, root: Path, split: str, videos: Path | None):
        self.root, self.demos, self.videos = root, demos_of(root, split), videos
        self.stage = RobotStage(dataset_scene(root)[0])
        self.physics = physics_of(self.stage)
        self.fps = read_manifest(root)["fps"]
        self.truth = {d["name"]: load_truth(root, d["name"]) for d in self.demos}

    def row(self, name: str, trajectories: dict[str, dict], video_dir: str | None = None) -> dict:
        """Replay each demo's trajectory ({"q", "fps", "gripper", "events", "meta"}) and score it."""
        per = []
        for d in self.demos:
            traj, truth = trajectories[d["name"]], self.truth[d["name"]]
            true_events = grip.from_phases(truth["phase"], truth["hand_position"]).events
            out = self.videos / video_dir / d["name"] if self.videos is not None and video_dir else None
            task = replay_task({**traj, "meta": {**traj["meta"], "source": {"path": str(self.rgb(d))}}}, self.stage)
            assert task.block_from.startswith("ground truth"), task  # every row replays from the demo's own truth
            rep = physics_replay(traj, self.stage, task, out, videos=out is not None, physics=self.physics)
            events = [{"kind": e["kind"], "frame": e["frame"]} for e in traj["events"]]
            f1 = grip.event_f1(events, true_events, TOLERANCE)
            cm = tcp_error_cm(traj["q"], truth["hand_position"], self.stage.base_pose(), self.stage.tcp_offset)
            per.append({"demo": d["name"], "success": rep["success"], "why": rep["why"],
                        "placed_error_cm": rep["placed_error_cm"], "lifted_cm": rep["lifted_cm"], "events": f1,
                        "ee_error_cm_median": float(np.median(cm))})
        matched = sum(p["events"]["matched"] for p in per)
        pred, true = sum(p["events"]["predicted"] for p in per), sum(p["events"]["true"] for p in per)
        precision, recall = (matched / pred if pred else 0.0), matched / true
        timing = [t for p in per for t in p["events"]["timing_frames"]]
        placed = [p["placed_error_cm"] for p in per]
        return {"row": name, "demos": len(per), "success": float(np.mean([p["success"] for p in per])),
                "event_f1": 2 * precision * recall / (precision + recall) if precision + recall else 0.0,
                "event_timing_frames_mean": float(np.mean(timing)) if timing else None,
                "placed_error_cm_median": float(np.median(placed)),
                "ee_error_cm_median": float(np.median([p["ee_error_cm_median"] for p in per])),
                "failures": dict(Counter(_why(p["why"]) for p in per if not p["success"])), "per_demo": per}

    def rgb(self, demo: dict) -> Path:
        """The demo's frames, as a converted trajectory's source names them."""
        return sequence_dir(self.root, demo["name"]) / RGB_DIR

    def reference(self, events: str, shift_cm: float = 0.0) -> dict[str, dict]:
        out = {}
        for d in self.demos:
            truth = self.truth[d["name"]]
            q = truth["robot_joints_rad"]
            if shift_cm:
                tcp = tcp_position(q, self.stage.base_pose(), self.stage.tcp_offset) + [shift_cm / 100, 0, 0]
                q = follow_path(tcp, self.stage.base_pose(), self.stage.scene.joint_space, self.stage.tcp_offset).joints
            track = (grip.from_phases(truth["phase"], truth["hand_position"]) if events == "truth" else
                     grip.from_motion(tcp_position(q, self.stage.base_pose(), self.stage.tcp_offset)))
            out[d["name"]] = {"q": q, "fps": self.fps, "gripper": track.state, "events": track.events,
                              "source": f"{d['name']} reference", "meta": {"time_s": truth["time_s"].tolist()}}
        return out

    def constant(self, train: Path) -> dict[str, dict]:
        """The constant baseline: one pose, the built-in train demos' mean hand through the IK, held all along (its
        gripper from the motion rule: it never goes down, so never closes)."""
        m = read_manifest(train)
        mean = np.concatenate([load_truth(train, n)["hand_position"] for n in m["splits"]["train"]]).mean(0)
        r = self.stage.scene
        q0 = follow_path(mean[None], r.base_pose_matrix(), r.joint_space, r.spec.gripper_length,
                         r.in_collision).joints
        out = {}
        for d in self.demos:
            truth = self.truth[d["name"]]
            q = np.repeat(q0, len(truth["time_s"]), 0)
            track = grip.from_motion(tcp_position(q, self.stage.base_pose(), self.stage.tcp_offset))
            out[d["name"]] = {"q": q, "fps": self.fps, "gripper": track.state, "events": track.events,
                              "source": f"{d['name']} constant", "meta": {"time_s": truth["time_s"].tolist()}}
        return out

    def converted(self, folder: Path) -> dict[str, dict]:
        out = {}
        for d in self.demos:
            traj = read_trajectory(folder / d["name"] / "trajectory.json")
            out[d["name"]] = {**traj, "events": traj["meta"].get("events") or []}
        return out

    def close(self) -> None:
        self.stage.close()


def _why(why: str) -> str:
    """A failure's reason without its numbers, to count them."""
    return "".join(c for c in why if not c.isdigit() and c != ".").replace("  ", " ").strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--route", action="append", default=[], help="NAME='convert.py arguments' (default: "
                    + "; ".join(f"{k}='{v}'" for k, v in ROUTES.items()) + ")")
    ap.add_argument("--sets", default="test,seed1,seed3")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs/bench/replay")
    ap.add_argument("--videos", action="store_true", help="write replay.mp4 per demo and row under --runs")
    ap.add_argument("--out", type=Path, default=ROOT / "bench/results/replay.json")
    args = ap.parse_args()
    routes = dict(r.split("=", 1) for r in args.route) if args.route else ROUTES
    t0 = time.perf_counter()
    results = []
    for set_name in args.sets.split(","):
        root = ensure_set(set_name)
        scorer = Scorer(root, SETS[set_name][1], args.runs / "videos" / set_name if args.videos else None)
        try:
            rows = [scorer.row("reference", scorer.reference("truth"), "reference"),
                    scorer.row("reference, motion events", scorer.reference("motion"))]
            rows += [scorer.row(f"reference shifted {s} cm", scorer.reference("truth", s)) for s in SHIFTS_CM]
            rows.append(scorer.row("constant (train mean hand)", scorer.constant(ROOT / SETS["test"][0])))
            for name, route_args in routes.items():
                missing = [a for a in shlex.split(route_args) if a.endswith(".pt") and not (ROOT / a).is_file()]
                if missing:
                    print(f"skipping {name}: {missing[0]} is missing (make demo trains it)", file=sys.stderr)
                    continue
                rows.append(scorer.row(name, scorer.converted(convert(name, route_args, set_name, args.runs)),
                                       name) | {"convert": route_args})
        finally:
            scorer.close()
        for r in rows:
            results.append({"set": set_name, **r})
    print(f"\nphysics replay on {cpu_name()}, {time.perf_counter() - t0:.0f} s in all; success: the block at rest "
          f"within 3 cm of the goal, no collision flag; events: F1 within {TOLERANCE} frames")
    head = f"{'set':6} {'row':28} {'demos':>5} {'success':>7} {'event F1':>8} {'timing':>6} {'placed cm':>9} " \
           f"{'TCP-hand cm':>11}  failures"
    print(head)
    for r in results:
        timing = f"{r['event_timing_frames_mean']:.2f}" if r["event_timing_frames_mean"] is not None else "-"
        print(f"{r['set']:6} {r['row']:28} {r['demos']:5d} {r['success']:7.0%} {r['event_f1']:8.2f} {timing:>6} "
              f"{r['placed_error_cm_median']:9.1f} {r['ee_error_cm_median']:11.1f}  "
              + "; ".join(f"{k} x{v}" for k, v in r["failures"].items()))
    write_json_atomic(args.out, {"machine": cpu_name(), "tolerance_frames": TOLERANCE, "rows": results,
                                 "seconds": time.perf_counter() - t0})
    print(args.out)


if __name__ == "__main__":
    main()
