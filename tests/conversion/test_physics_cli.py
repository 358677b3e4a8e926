"""`convert.py --replay T --physics`: a demonstration executed in physics, the block from the source demo's ground
truth, from --block, or from the trajectory's own pick point; the refusals."""

from __future__ import annotations

import json

import numpy as np
from h2r.conversion.gripper import from_phases
from h2r.conversion.outputs import write_trajectory
from h2r.datasets import format as fmt
from h2r.datasets.format import dataset_scene
from h2r.datasets.human_demos import load_truth, read_manifest, sequence_dir
from h2r.robot.assets import ROBOTS
from h2r.typed_config import to_dict

import convert

JOINTS = list(ROBOTS["ur10"].joint_names)


def reference_trajectory(tiny_demos, folder, shift=0.0):
    """The first demo's ground-truth robot trajectory and gripper, written as convert.py writes a trajectory, its
    source the demo's frames."""
    name = read_manifest(tiny_demos)["demos"][0]["name"]
    truth = load_truth(tiny_demos, name)
    track = from_phases(truth["phase"], truth["hand_position"])
    q = truth["robot_joints_rad"] + [shift, 0, 0, 0, 0, 0]
    meta = {"robot": "ur10", "joints": {"names": JOINTS}, "fps": 15.0, "source_fps": 15.0, "time_scale": 1.0,
            "source": {"path": str(sequence_dir(tiny_demos, name) / fmt.RGB_DIR), "name": name, "type": "frames"},
            "scene": to_dict(dataset_scene(tiny_demos)[0]),
            "events": [{**e, "time_s": float(truth["time_s"][e["frame"]]), "tcp": None} for e in track.events]}
    folder.mkdir(parents=True)
    write_trajectory(folder, meta, truth["time_s"], q, [[] for _ in q], track.state)
    return name, folder / "trajectory.json"


def test_the_reference_does_the_task_and_a_turned_base_does_not(tiny_demos, tmp_path, capsys):
    name, path = reference_trajectory(tiny_demos, tmp_path / "t")
    assert convert.main(["--replay", str(path), "--physics", "--out", str(tmp_path / "r")]) == 0
    report = json.loads((tmp_path / "r" / name / "replay.json").read_text())
    assert report["success"] and report["block_from"].startswith("ground truth") and report["why"] == ""
    assert report["placed_error_cm"] < 3 and report["gripper_from"] == "the trajectory's"
    assert (tmp_path / "r" / name / "replay.mp4").is_file()
    assert "success" in capsys.readouterr().err
    # the base turned by 0.2 rad: the gripper closes about 12 cm beside the block
    name, path = reference_trajectory(tiny_demos, tmp_path / "t2", shift=0.2)
    assert convert.main(["--replay", str(path), "--physics", "--out", str(tmp_path / "r2"), "--videos=false"]) == 0
    report = json.loads((tmp_path / "r2" / name / "replay.json").read_text())
    assert not report["success"] and report["lifted_cm"] < 2
    assert not (tmp_path / "r2" / name / "replay.mp4").exists()


def test_an_npy_without_gripper_or_source_uses_its_motion_and_block(tiny_demos, tmp_path):
    name, path = reference_trajectory(tiny_demos, tmp_path / "t")
    q = np.load(path.with_suffix(".npy"))[:, :6]  # joints only: no gripper, no source
    np.save(tmp_path / "q.npy", q)
    start = load_truth(tiny_demos, name)["block_position"][0]
    assert convert.main(["--replay", str(tmp_path / "q.npy"), "--fps=15", "--physics", "--block",
                         f"{start[0]},{start[1]}", "--out", str(tmp_path / "r"), "--videos=false"]) == 0
    report = json.loads(next((tmp_path / "r").glob("*/replay.json")).read_text())
    assert report["block_from"] == "--block" and report["gripper_from"].startswith("estimated")
    assert report["lifted_cm"] > 5  # the motion rule closed the fingers on the block
    # no goal recorded: the place point the motion rule gives (the TCP at its release)
    assert report["goal_from"].startswith("the trajectory's place point") and report["success"]


def test_physics_refusals(tiny_demos, tmp_path, capsys):
    _, path = reference_trajectory(tiny_demos, tmp_path / "t")
    for args, said in ((["--physics", "--input", str(tiny_demos)], "--physics and --block go with --replay"),
                       (["--replay", str(path), "--block", "1,2"], "--block is the block's start for --physics"),
                       (["--replay", str(path), "--physics", "--block", "1;2"], "expected X,Y in metres")):
        try:
            code = convert.main([*args, "--out", str(tmp_path / "x")])
        except SystemExit as exc:
            code = exc.code
        assert code == 2 and said in capsys.readouterr().err
