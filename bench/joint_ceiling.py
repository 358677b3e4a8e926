"""What can read the robot's joints off an image, and how much of it crosses to the person: the measured ceiling
of the joint route (the accuracy issue's item 1), a benchmark script that trains and scores each row.

    .venv/bin/python bench/joint_ceiling.py [--out bench/results/joint_ceiling.json] [--steps 1500]

Every row is a reader R: J_E's architecture (`evaluation/judge.py`, the report's judge is the same kind) trained
supervised on labelled robot renders, then scored in TCP centimetres (forward kinematics of the joints it reads,
against the person's hand, which the reference robot's TCP reaches) on:
- `robot held-out`: every fifth episode of its own robot data, never trained on (TCP against the recorded TCP);
- `reference renders`: the built-in test demos' reference renders (the UR10 rendered at the reference joints:
  perfect robot images of the task's poses; evaluation data, never trained on);
- `human test`: the test demos' human frames themselves (the joint route's real input);
- `human seed 1`: all demos of a second demo set rendered with seed 1 (`--seed1-demos`, rendered when missing).
Rows vary the robot data (the judge's free joint motion against `motion.space: workspace`), the crop (the full
frame against `data.workspace_crop`'s box), a TCP-space loss (differentiable FK, `robot/kinematics_torch.py`)
and a domain-adversarial loss against unlabelled human frames (DANN). The constants close the table: the mean
hand position of the train demos through the IK, and the mean pose of each robot data set (a joint bank). The
share of frames in collision is that of the joints read off the human test frames. Nothing here reads human
keypoints or the test demos' truth for training.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from h2r.datasets.format import dataset_scene, write_json_atomic
from h2r.datasets.robot_frames import RobotFrames
from h2r.datasets.sequences import open_sequences
from h2r.datasets.transforms import median_background
from h2r.evaluation.artifacts import load_demos
from h2r.evaluation.judge import judge_network, train_judge
from h2r.evaluation.metrics import tcp_error_cm
from h2r.robot.joint_space import JointSpace
from h2r.robot.kinematics_torch import TcpKinematics
from h2r.robot.ur_ik import follow_path, tcp_position
from h2r.sim.camera import workspace_crop
from h2r.sim.stage import RobotStage

from bench.machine import cpu_name

PY = sys.executable
WORKSPACE = "data/bench/robot_workspace"
SEED1 = "data/bench/demos_seed1"


def ensure_data(args) -> None:
    """The renders the rows need, resumable (a second run reuses them)."""
    runs = []
    if not (ROOT / args.free / "dataset.json").is_file():  # the report judge's data before workspace motion
        runs.append([PY, "-m", "render", "robot", "--out", args.free, "--frames", "4000", "--size", "128",
                     "--workers", "2", "--seed", "1", "--motion.episode_frames=4", "--quiet"])
    if not (ROOT / args.workspace / "dataset.json").is_file():
        runs.append([PY, "-m", "render", "robot", "--out", args.workspace, "--frames", "4000", "--size", "128",
                     "--workers", "2", "--seed", "3", "--motion.space=workspace", "--motion.episode_frames=8",
                     "--quiet"])
    if not (ROOT / args.seed1 / "dataset.json").is_file():
        runs.append([PY, "-m", "render", "human-demos", "--out", args.seed1, "--demos", "10", "--random-frames",
                     "0", "--size", "128", "--workers", "2", "--seed", "1", "--quiet"])
    for cmd in runs:
        print("rendering:", " ".join(cmd[1:]), file=sys.stderr)
        subprocess.run(cmd, check=True, cwd=ROOT)


def frames_and_truth(path: Path, split: str):
    demos, _ = load_demos(path, split)
    cat = lambda k: np.concatenate([d.truth[k] for d in demos])  # noqa: E731
    ref = np.concatenate([d.reference for d in demos]) if all(d.reference is not None for d in demos) else None
    return np.concatenate([d.frames for d in demos]), ref, cat("hand_position"), cat("robot_joints_rad")


def human_train_frames(path: Path, limit: int = 3000) -> np.ndarray:
    """Unlabelled person frames (train split and random motion): DANN's other domain."""

    frames = [seq.frame(t) for seq in open_sequences(path, split="train", random_frames=True) for t in range(len(seq))]
    pick = np.linspace(0, len(frames) - 1, min(limit, len(frames))).round().astype(int)
    return np.stack([frames[i] for i in pick])


def hand_constant(demos: Path, base: np.ndarray, space, offset: float) -> np.ndarray:
    """The constant baseline's joints: the IK of the train demos' mean hand position (an oracle of the person's
    average reach; the test demos are never read)."""

    _, _, train_hand, _ = frames_and_truth(demos, "train")
    return follow_path(train_hand.mean(0, keepdims=True), base, space, offset).joints[0]


def median_sets(root: Path = ROOT, demos: str = "data/demo/human", seed1: str = SEED1) -> dict:
    """{name: [(one demo's frames, its hand positions), ...]}: the test demos and the seed-1 demos, per demo, for
    `reader_line` to read each against its own median background (`convert.py --background median`)."""

    return {f"{name} (median)": [(d.frames, d.truth["hand_position"]) for d in load_demos(root / path, split)[0]]
            for name, path, split in (("test", demos, "test"), ("seed 1", seed1, "all"))}


def scored_sets(root: Path = ROOT, demos: str = "data/demo/human", seed1: str = SEED1) -> dict:
    """{name: (frames, hand positions)} of the sets the probes score readers on: the test demos' reference renders,
    the test demos, and all demos of the seed-1 set."""
    test_x, test_ref, test_hand, _ = frames_and_truth(root / demos, "test")
    s1_x, _, s1_hand, _ = frames_and_truth(root / seed1, "all")
    return {"reference renders": (test_ref, test_hand), "test": (test_x, test_hand), "seed 1": (s1_x, s1_hand)}


def probe_scene(demos: str = "data/demo/human"):
    """What the probes set up first: (scene config, workspace box, empty scene uint8 [H, W, 3], robot base pose,
    TCP offset) of the built-in demos' scene."""

    scene, _ = dataset_scene(ROOT / demos)
    with RobotStage(scene) as stage:
        return scene, workspace_crop(scene), stage.render_empty(), stage.base_pose(), stage.tcp_offset


def reader_line(reader, sets: dict, base: np.ndarray, offset: float) -> str:
    """A reader's TCP error on each of `scored_sets` (or `median_sets`: per demo, each read against its own median
    background), median and p90 in cm, as one line."""

    out = []
    for name, value in sets.items():
        if isinstance(value, list):
            own, q = reader.background, []
            for x, _ in value:
                reader.background = median_background(iter(x), len(x), name)
                q.append(reader.read(x)[0])
            reader.background = own
            e = tcp_error_cm(np.concatenate(q), np.concatenate([h for _, h in value]), base, offset)
        else:
            x, hand = value
            e = tcp_error_cm(reader.read(x)[0], hand, base, offset)
        out.append(f"{name} {np.median(e):.1f} (p90 {np.percentile(e, 90):.1f})")
    return ", ".join(out)


def fit_reader(batch, dof: int, steps: int = 1500, norm: str = "instance", tcp=None, tcp_weight: float = 0.0):
    """The probes' reader R: J_E's architecture at 64 px (`evaluation.judge.judge_network`, ngf 16) fitted by the L1
    on normalised joints, Adam at 1e-3 with a cosine decay, in bf16. `batch()` gives each step's inputs [B, 3, 64, 64]
    and joints [B, dof] in [0, 1]; `norm` is its feature maps' normalisation (`translation.conv_blocks.NORMS`); with
    `tcp` (`robot.kinematics_torch.TcpKinematics`) and `tcp_weight`, the TCP distance in metres is added to the loss,
    as `evaluation.judge.train_judge` does. Seed torch first for a reproducible start. Returns the network, in eval
    mode."""

    net = judge_network(dof, 64, 16, 128, norm)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
    for _ in range(steps):
        xb, zb = batch()
        with torch.autocast("cpu", dtype=torch.bfloat16):
            z = net(xb).float()
        loss = nn.functional.l1_loss(z, zb)
        if tcp is not None and tcp_weight > 0:
            loss = loss + tcp_weight * (tcp(z) - tcp(zb)).norm(dim=-1).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
    return net.eval()


def summary(err_cm: np.ndarray) -> dict:
    return {"median": float(np.median(err_cm)), "p90": float(np.percentile(err_cm, 90)), "mean": float(err_cm.mean())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "joint_ceiling.json")
    p.add_argument("--steps", type=int, default=1500)
    p.add_argument("--demos", default="data/demo/human")
    p.add_argument("--free", default="data/bench/robot_free", help="free joint motion robot data (rendered if missing)")
    p.add_argument("--workspace", default=WORKSPACE)
    p.add_argument("--seed1", default=SEED1)
    p.add_argument("--rows", default="", help="semicolon-separated row names to run (default: all); their results "
                   "replace those rows in --out")
    args = p.parse_args()
    ensure_data(args)

    torch.set_num_threads(2)
    scene, _ = dataset_scene(args.demos)
    box = workspace_crop(scene)
    stage = RobotStage(scene)
    base, offset = stage.base_pose(), stage.tcp_offset
    lo, hi = stage.task_limits
    space = JointSpace.from_limits(stage.names, list(zip(lo, hi, strict=True)))
    fk = TcpKinematics(space, base, offset)
    test_x, test_ref, test_hand, _ = frames_and_truth(ROOT / args.demos, "test")
    s1_x, _, s1_hand, _ = frames_and_truth(ROOT / args.seed1, "all")
    human = human_train_frames(ROOT / args.demos)

    def collides(q: np.ndarray) -> float:
        flags = stage.collision_flags(q, 0.0)
        return float(np.mean(np.any(np.stack(list(flags.values())), axis=0)))

    def score(judge, robot_dir: Path) -> dict:
        data = RobotFrames(robot_dir, load_masks=False)
        ep = np.asarray(data.labels["episode"])
        held = np.flatnonzero(ep % 5 == 4)
        q_held, _ = judge.read(np.stack([data.rgb(i) for i in held]))
        true_tcp = tcp_position(np.asarray(data.labels["joints_rad"])[held], base, offset)
        out = {"robot_held_out": summary(tcp_error_cm(q_held, true_tcp, base, offset))}
        for name, x, hand in (("reference_renders", test_ref, test_hand), ("human_test", test_x, test_hand),
                              ("human_seed1", s1_x, s1_hand)):
            q, _ = judge.read(x)
            out[name] = summary(tcp_error_cm(q, hand, base, offset))
            if name == "human_test":
                out["human_test_collision_share"] = collides(q)
        return out

    empty = stage.render_empty()
    rows_spec = [  # name, robot data, crop, TCP loss weight, DANN weight, silhouettes (> 1: shape augmentation, px)
        ("free motion, full frame", args.free, None, 0.0, 0.0, 0),
        ("workspace motion, full frame", args.workspace, None, 0.0, 0.0, 0),
        ("workspace motion, workspace crop", args.workspace, box, 0.0, 0.0, 0),
        ("+ TCP loss", args.workspace, box, 1.0, 0.0, 0),
        ("+ DANN 0.3", args.workspace, box, 1.0, 0.3, 0),
        ("+ DANN 1.0", args.workspace, box, 1.0, 1.0, 0),
        ("crop, silhouettes", args.workspace, box, 0.0, 0.0, 1),
        ("crop, silhouettes, DANN 0.3", args.workspace, box, 0.0, 0.3, 1),
        ("crop, silhouettes, shape augmentation", args.workspace, box, 0.0, 0.0, 2),
        ("crop, silhouettes, shape augmentation 4 px", args.workspace, box, 0.0, 0.0, 4),
    ]
    wanted = {r.strip() for r in args.rows.split(";") if r.strip()}
    rows = []
    started = time.perf_counter()
    todo = [r for r in rows_spec if not wanted or r[0] in wanted]
    for i, (name, robot_dir, crop, tcp_w, dann_w, sil) in enumerate(todo):
        t0 = time.perf_counter()
        judge = train_judge(ROOT / robot_dir, size=64, steps=args.steps, ngf=16, progress=False, box=crop,
                            tcp=fk if tcp_w > 0 else None, tcp_weight=tcp_w,
                            domain_images=human if dann_w > 0 else None, dann_weight=dann_w,
                            background=empty if sil else None, shape_augment=sil if sil > 1 else 0)
        minutes = (time.perf_counter() - t0) / 60
        rows.append({"row": name, "robot_data": robot_dir, "crop": list(crop) if crop else None, "tcp_weight": tcp_w,
                     "dann_weight": dann_w, "silhouettes": bool(sil), "shape_augment_px": sil if sil > 1 else 0,
                     "steps": args.steps, "cpu_minutes": minutes, **score(judge, ROOT / robot_dir)})
        left = (time.perf_counter() - started) / (i + 1) * (len(todo) - i - 1)
        print(f"  [{i + 1}/{len(todo)}] {name}: reference renders {rows[-1]['reference_renders']['median']:.1f} cm, "
              f"human test {rows[-1]['human_test']['median']:.1f} cm ({minutes:.1f} min; ETA {left / 60:.0f} min)",
              file=sys.stderr)

    # Constants: the train demos' mean hand position through the IK, and the robot bank's mean pose.
    consts = [("constant: mean hand position through IK", hand_constant(ROOT / args.demos, base, space, offset))]
    for what, path in (("free motion", args.free), ("workspace motion", args.workspace)):
        bank = RobotFrames(ROOT / path, load_masks=False)
        consts.append((f"constant: mean pose of the {what} robot data",
                       space.denormalize(np.asarray(bank.labels["joints_norm"]).mean(0))))
    for name, q in consts:
        rows.append({"row": name, **{k: summary(tcp_error_cm(np.tile(q, (len(hand), 1)), hand, base, offset))
                                     for k, hand in (("reference_renders", test_hand), ("human_test", test_hand),
                                                     ("human_seed1", s1_hand))}})
    stage.close()

    print(f"\nReaders R at 64 px, {args.steps} steps of batch 32 (CPU: {cpu_name()}). TCP error, cm, median (p90)")
    print("| row | robot held-out | reference renders | human test | human seed 1 | in collision (human test) | "
          "CPU min |")
    print("|---|---|---|---|---|---|---|")
    cell = lambda r, k: f"{r[k]['median']:.1f} ({r[k]['p90']:.1f})" if k in r else ""  # noqa: E731
    for r in rows:
        coll = f"{r['human_test_collision_share']:.0%}" if "human_test_collision_share" in r else ""
        mins = f"{r['cpu_minutes']:.1f}" if "cpu_minutes" in r else ""
        print(f"| {r['row']} | {cell(r, 'robot_held_out')} | {cell(r, 'reference_renders')} | {cell(r, 'human_test')} "
              f"| {cell(r, 'human_seed1')} | {coll} | {mins} |")
    if wanted and args.out.is_file():  # a partial run updates its rows in the earlier run's file

        ours = {r["row"] for r in rows}
        order = [r[0] for r in rows_spec]
        earlier = [r for r in json.loads(args.out.read_text())["rows"] if r["row"] not in ours]
        rows = sorted(earlier + rows, key=lambda r: order.index(r["row"]) if r["row"] in order else len(order))
    write_json_atomic(args.out, {"cpu": cpu_name(), "box": list(box), "steps": args.steps, "rows": rows})
    print(f"\nwritten {args.out}")


if __name__ == "__main__":
    main()
