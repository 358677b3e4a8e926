"""convert.py end to end on real H.264 videos and frame folders, with a tiny trained checkpoint, and its errors."""

import csv
import json
import shutil

import cv2
import numpy as np
import pytest
import torch
from h2r.conversion.inference import Translator, file_digest
from h2r.datasets.sequences import open_sequences
from h2r.datasets.video import read_video, write_video
from h2r.robot.assets import robot_spec
from h2r.sim.config import RenderConfig
from h2r.sim.stage import RobotStage

import convert

JOINTS = list(robot_spec("ur10").joint_names)


@pytest.fixture(scope="module")
def demo_frames(tiny_demos):
    seq = open_sequences(tiny_demos, split="test", random_frames=False)[0]
    # A user's video is not square and not the training size: 48 x 80.
    return [cv2.resize(seq.frame(i), (80, 48), interpolation=cv2.INTER_LINEAR) for i in range(len(seq))]


@pytest.fixture(scope="module")
def demo_video(tmp_path_factory, demo_frames):
    path = tmp_path_factory.mktemp("videos") / "pick.mp4"
    write_video(path, demo_frames, fps=15)
    return path


def run(*argv):
    return convert.main([*map(str, argv), "--quiet"])


def test_a_video_becomes_a_trajectory_and_robot_videos(tiny_joint, demo_video, demo_frames, tmp_path):
    out = tmp_path / "out"
    assert run("--checkpoint", tiny_joint, "--input", demo_video, "--out", out) == 0
    folder = out / "pick"
    n = len(demo_frames)
    with open(folder / "trajectory.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time_s", *JOINTS, "gripper", "flags"] and len(rows) == n + 1
    meta = json.loads((folder / "trajectory.json").read_text())
    assert meta["joints"]["names"] == JOINTS and meta["robot"] == "ur10" and meta["frames"] == n
    assert meta["source_fps"] == 15 and meta["source"]["path"] == str(demo_video)
    assert meta["checkpoint"]["sha256"] == file_digest(tiny_joint) and meta["checkpoint"]["mode"] == "joint"
    assert meta["checkpoint"]["config"]["data"]["crop_size"] == 32 and len(meta["frame_flags"]) == n
    assert set(meta["flags"]) >= {"unwrapped", "clamped", "table_collision", "self_collision"}
    qg = np.load(folder / "trajectory.npy")
    assert qg.shape == (n, 7)  # the joints, then the gripper
    q = qg[:, :6]
    assert np.allclose(q, np.array([[float(v) for v in r[1:7]] for r in rows[1:]]), atol=1e-6)
    assert np.allclose(q, meta["joints_rad"], atol=1e-6)
    assert np.allclose(qg[:, 6], meta["gripper"]) and np.allclose(qg[:, 6], [float(r[7]) for r in rows[1:]])
    assert set(np.unique(qg[:, 6])) <= {0.0, 1.0} and meta["gripper_estimate"]["source"] == "motion"
    assert all(set(e) == {"kind", "frame", "time_s", "tcp"} for e in meta["events"])
    assert set(meta["object"]) >= {"pick", "place", "seen"}
    lo, hi = np.array(meta["joints"]["lower"]), np.array(meta["joints"]["upper"])
    assert np.all((q >= lo) & (q <= hi))
    # The raw outputs are J_E's on exactly the training preprocessing of each decoded frame.
    model = Translator.load(tiny_joint)  # --precision auto, as the command ran
    z = model.infer(list(read_video(demo_video))[:4], images=False)["joints"]
    assert np.allclose(np.array(meta["raw_joints_norm"])[:4], z, atol=1e-5)
    for name, size in (("G.mp4", 32), ("J.mp4", 32), ("render.mp4", 32)):
        frames = list(read_video(folder / name))
        assert len(frames) == n and frames[0].shape == (size, size, 3), name
    sbs = list(read_video(folder / "side_by_side.mp4"))
    width = round(80 * 256 / 48) + 3 * 256  # the input keeps its aspect; odd widths are padded for H.264
    assert len(sbs) == n and sbs[0].shape[:2] == (256, width + width % 2)
    assert cv2.imread(str(folder / "trajectory.png")) is not None
    index = json.loads((out / "index.json").read_text())
    assert [s["name"] for s in index["sequences"]] == ["pick"]
    assert not [p for p in out.rglob(".*")]  # no temporary files left


def test_the_rerender_shows_the_trajectory(tiny_joint, demo_video, tmp_path):
    """render.mp4 is the robot at the trajectory's joints, rendered in the checkpoint's scene."""
    out = tmp_path / "out"
    assert run("--checkpoint", tiny_joint, "--input", demo_video, "--out", out) == 0
    q = np.load(out / "pick" / "trajectory.npy")[:, :6]
    ckpt = torch.load(tiny_joint, weights_only=True)
    from h2r.typed_config import from_dict

    with RobotStage(from_dict(RenderConfig, ckpt["render_config"])) as stage:
        direct = next(stage.render(q[:1]))
    first = next(read_video(out / "pick" / "render.mp4"))
    assert np.abs(first.astype(int) - direct).mean() < 6  # H.264 at crf 18 on a 32 px frame


def test_replay_renders_json_csv_and_npy(tiny_joint, demo_video, tmp_path):
    out = tmp_path / "out"
    # the video's clock kept (timing flag), so every format replays at its 15 fps
    assert run("--checkpoint", tiny_joint, "--input", demo_video, "--out", out, "--videos=false",
               "--post.timing=flag") == 0
    folder = out / "pick"
    assert sorted(p.name for p in folder.iterdir()) == ["trajectory.csv", "trajectory.json", "trajectory.npy"]
    n = len(np.load(folder / "trajectory.npy"))
    for src, extra in (("trajectory.json", []), ("trajectory.csv", []), ("trajectory.npy", ["--fps=15"])):
        dest = tmp_path / f"replay_{src}"
        assert run("--replay", folder / src, "--out", dest, *extra) == 0
        assert len(list(read_video(dest / "replay.mp4"))) == n
        report = json.loads((dest / "replay.json").read_text())
        assert report["frames"] == n and report["fps"] == pytest.approx(15, rel=1e-3)


def test_replay_reports_table_collisions(tmp_path):
    q = np.tile([0.0, -1.57, 0.0, -1.57, 0.0, 0.0], (6, 1))
    q[2:4] = [0.0, -0.3, 1.0, 0.0, 0.0, 0.0]  # forearm down through the table top
    path = tmp_path / "t.npy"
    np.save(path, q)
    assert run("--replay", path, "--out", tmp_path / "r", "--fps=15") == 0
    report = json.loads((tmp_path / "r" / "replay.json").read_text())
    assert report["table_collision"] == [2, 3] and report["self_collision"] == []


def test_folders_of_videos_frames_and_a_demos_dataset(tiny_joint, tiny_demos, demo_video, demo_frames, tmp_path):
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    shutil.copy(demo_video, inputs / "a.mp4")
    frames = inputs / "b"
    frames.mkdir()
    for i, f in enumerate(demo_frames[:7]):
        cv2.imwrite(str(frames / f"{i:04d}.png"), f[:, :, ::-1])
    assert run("--checkpoint", tiny_joint, "--input", inputs, "--out", tmp_path / "o1", "--videos=false") == 0
    assert len(np.load(tmp_path / "o1" / "a" / "trajectory.npy")) == len(demo_frames)
    b = json.loads((tmp_path / "o1" / "b" / "trajectory.json").read_text())
    assert b["frames"] == 7 and b["source"]["type"] == "frames" and b["source_fps"] == 15
    assert run("--checkpoint", tiny_joint, "--input", frames, "--out", tmp_path / "o2", "--fps=30",
               "--videos=false") == 0
    assert json.loads((tmp_path / "o2" / "b" / "trajectory.json").read_text())["source_fps"] == 30
    assert run("--checkpoint", tiny_joint, "--input", tiny_demos, "--out", tmp_path / "o3", "--videos=false") == 0
    test_demos = json.loads((tiny_demos / "dataset.json").read_text())["splits"]["test"]
    assert sorted(p.name for p in (tmp_path / "o3").iterdir() if p.is_dir()) == sorted(test_demos)


def test_cyclegan_checkpoint_offers_images_only(tiny_cyclegan, demo_video, tmp_path, capsys):
    out = tmp_path / "out"
    assert run("--checkpoint", tiny_cyclegan, "--input", demo_video, "--out", out) == 2
    err = capsys.readouterr().err
    assert "no joint branch" in err and "--images_only=true" in err and str(tiny_cyclegan) in err
    assert not out.exists()
    assert run("--checkpoint", tiny_cyclegan, "--input", demo_video, "--out", out, "--images_only=true") == 0
    assert sorted(p.name for p in (out / "pick").iterdir()) == ["G.mp4", "side_by_side.mp4"]


def test_a_checkpoint_for_a_different_robot_is_refused(tiny_joint, demo_video, tmp_path, capsys):
    ckpt = torch.load(tiny_joint, weights_only=True)
    ckpt["joints"]["names"] = ["j1", "j2", "j3", "j4", "j5", "j6"]
    other = tmp_path / "other.pt"
    torch.save(ckpt, other)
    assert run("--checkpoint", other, "--input", demo_video, "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err
    assert "different robot" in err and "other.pt" in err and "shoulder_pan_joint" in err
    assert run("--checkpoint", tiny_joint, "--input", demo_video, "--out", tmp_path / "o", "--robot", "ur5") == 2
    assert "trained for the robot 'ur10'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    bad = tmp_path / "five.csv"
    bad.write_text("time_s,a,b,c,d,e\n0,0,0,0,0,0\n0.1,0,0,0,0,0\n")
    assert run("--replay", bad, "--out", tmp_path / "r") == 2
    assert "five.csv" in capsys.readouterr().err and not (tmp_path / "r").exists()


def test_bad_inputs_name_the_file_and_write_nothing(tiny_joint, demo_video, tmp_path, capsys):
    out = tmp_path / "out"
    # A truncated video: the error names the file and the frame; an earlier result of the same name survives.
    cut = tmp_path / "in" / "pick.mp4"
    cut.parent.mkdir()
    cut.write_bytes(demo_video.read_bytes()[: demo_video.stat().st_size // 2])
    (out / "pick").mkdir(parents=True)
    (out / "pick" / "trajectory.csv").write_text("an earlier result")
    assert run("--checkpoint", tiny_joint, "--input", cut, "--out", out) == 2
    err = capsys.readouterr().err
    assert "pick.mp4" in err and "frame" in err
    assert (out / "pick" / "trajectory.csv").read_text() == "an earlier result"
    assert sorted(p.name for p in out.iterdir()) == ["pick"]  # no temporary folder left behind
    # A video with a stream and no frames.
    import av

    empty = tmp_path / "in2" / "empty.mp4"
    empty.parent.mkdir()
    with av.open(str(empty), "w", format="mp4") as c:  # a header and no frames
        s = c.add_stream("libx264", rate=15)
        s.width = s.height = 32
        s.pix_fmt = "yuv420p"
        c.start_encoding()
    assert run("--checkpoint", tiny_joint, "--input", empty, "--out", tmp_path / "o2") == 2
    assert "empty.mp4" in (err := capsys.readouterr().err) and "no frames" in err
    # Non-images in a folder of frames.
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "0000.png"), np.zeros((32, 32, 3), np.uint8))
    (frames / "notes.txt").write_text("hello")
    assert run("--checkpoint", tiny_joint, "--input", frames, "--out", tmp_path / "o3") == 2
    assert "notes.txt" in (err := capsys.readouterr().err) and "expected only image files" in err
    # Not a checkpoint.
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"junk")
    assert run("--checkpoint", junk, "--input", demo_video, "--out", tmp_path / "o4") == 2
    assert "junk.pt" in capsys.readouterr().err
    # A background for a J_E that reads the frames, not silhouettes.
    png = tmp_path / "empty.png"
    cv2.imwrite(str(png), np.zeros((32, 32, 3), np.uint8))
    assert run("--checkpoint", tiny_joint, "--input", demo_video, "--out", tmp_path / "o5", "--background", png) == 2
    assert "reads the frames" in capsys.readouterr().err
    assert run("--checkpoint", tiny_joint, "--input", demo_video, "--out", tmp_path / "o6", "--background",
               "median") == 2
    assert "--background median" in (err := capsys.readouterr().err) and "reads the frames" in err
    with pytest.raises(SystemExit) as exc:  # the pose route has no J_E to give a background to
        run("--route", "pose", "--input", demo_video, "--out", tmp_path / "o7", "--background", png)
    assert exc.value.code == 2 and "pose route has no J_E" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # nor images_only, which does not run J_E
        run("--checkpoint", tiny_joint, "--input", demo_video, "--out", tmp_path / "o7", "--images_only=true",
            "--background", "median")
    assert exc.value.code == 2 and "images_only does not run J_E" in capsys.readouterr().err
    for o in ("o2", "o3", "o4", "o5", "o6", "o7"):
        assert not (tmp_path / o).exists()


def test_old_and_unknown_preprocessing_records(tiny_joint, tmp_path):
    """A checkpoint from before the workspace box (its preprocess record without `square` or `box`) loads with the
    centre square, as it was trained; a record this version does not apply is refused, naming the file."""
    from h2r.translation import checkpoint as ckpt_io

    ckpt = ckpt_io.load(tiny_joint)
    old = dict(ckpt, preprocess={"load_size": ckpt["preprocess"]["load_size"],
                                 "crop_size": ckpt["preprocess"]["crop_size"]})
    assert Translator.load(ckpt_io.save(tmp_path / "old.pt", old)).preprocess.box is None
    odd = dict(ckpt, preprocess={**ckpt["preprocess"], "square": "letterbox"})
    with pytest.raises(ckpt_io.CheckpointError, match="odd.pt.*square='letterbox'"):
        Translator.load(ckpt_io.save(tmp_path / "odd.pt", odd))
