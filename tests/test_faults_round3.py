"""Fault injection, third round (issue 47): the items fixed so far, each made for real and failing on main 365a255.

Fixed here: 1 (the speed check on the moves the robot executes), 2 (exports that miss or mix runs: index.json keeps
earlier runs, an export takes the converted folder's lock, a demo folder linked out of it is refused), 3 (in part:
`camera calibrate --out` a missing folder or an existing folder, refused before any photo is read; `render merge`
out of space; outputs in the way of `pose estimate`, `cycleae --save-model`, `judge --out`), 4 (frame rates and
counts unchecked, a resume past the run's end, calibrate's --board-square and --board-yaw), 5 (OpenCV camera files
that crashed), 7 (report names that collide), 8 (in part: NaN in K or the distortion, time stamps going back, a
pickled object refused without torch's advice to load it unsafely), 11 (a report of pose routes alone needs no
judge). The speed check's own tests (a period-2 oscillation, a single spike) are in
tests/conversion/test_postprocess.py.
"""

from __future__ import annotations

import json
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from h2r.conversion.outputs import read_trajectory, write_trajectory
from h2r.datasets.sequences import open_sequences
from h2r.datasets.video import write_video
from h2r.robot.assets import ROBOTS

import convert
import evaluate
from h2r import typed_config
from tests.conftest import tiny_train_config

ROOT = Path(__file__).resolve().parents[1]
JOINTS = list(ROBOTS["ur10"].joint_names)


def _trajectory(folder: Path, q: np.ndarray, fps: float = 15.0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    meta = {"robot": "ur10", "joints": {"names": JOINTS}, "fps": fps}
    write_trajectory(folder, meta, np.arange(len(q)) / 15.0, q, [[] for _ in q], np.zeros(len(q)))
    return folder / "trajectory.json"


def test_1_a_pan_alternating_every_frame_is_flagged_on_every_move(tmp_path):
    q = np.tile([0.0, -1.2, 1.4, -1.7, -1.57, 0.0], (54, 1))
    q[:, 0] = 0.5 * (-1.0) ** np.arange(54)  # 15 rad/s each move; the UR10's limit is 2.16
    path = _trajectory(tmp_path / "t", q)
    assert convert.main(["--replay", str(path), "--out", str(tmp_path / "r"), "--videos=false"]) == 0
    report = json.loads((tmp_path / "r" / "replay.json").read_text())
    assert report["over_velocity"] == list(range(53))  # every move (the last frame makes none), not frames 0 and 53


@pytest.mark.parametrize("fps", [0, -15, 90000])
def test_4_a_trajectory_with_an_impossible_frame_rate_names_the_file(tmp_path, capsys, fps):
    path = _trajectory(tmp_path / "t", np.zeros((5, 6)))
    body = json.loads(path.read_text())
    body["fps"] = fps
    path.write_text(json.dumps(body))
    assert convert.main(["--replay", str(path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "frame rate from 0.1 to 1000" in err and repr(fps) in err
    assert not (tmp_path / "r" / "replay.mp4").exists()


def test_4_fps_given_or_in_a_header_out_of_range_is_refused(tiny_joint, tiny_demos, tmp_path, capsys):
    frames = list(open_sequences(tiny_demos, split="test", random_frames=False)[0].frames())[:5]
    demo_video = tmp_path / "pick.mp4"
    write_video(demo_video, frames, fps=15)
    with pytest.raises(SystemExit) as exit_:
        convert.main(["--checkpoint", str(tiny_joint), "--input", str(demo_video), "--out", str(tmp_path / "o"),
                      "--fps=0.0001"])
    assert exit_.value.code == 2 and "--fps: expected a frame rate from 0.1 to 1000" in capsys.readouterr().err
    fast = tmp_path / "fast.avi"  # an AVI whose header claims 90,000 frames/s (its stream's rate / scale)
    writer = cv2.VideoWriter(str(fast), cv2.VideoWriter_fourcc(*"MJPG"), 30, frames[0].shape[1::-1])
    for f in frames:
        writer.write(f[:, :, ::-1])
    writer.release()
    data = bytearray(fast.read_bytes())
    at = data.find(b"strh") + 8 + 20  # fccType, fccHandler, flags, priority, language, initialFrames: then scale, rate
    data[at:at + 8] = struct.pack("<II", 1, 90000)
    fast.write_bytes(bytes(data))
    assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(fast), "--out", str(tmp_path / "o2"),
                         "--videos=false"]) == 2
    err = capsys.readouterr().err
    assert str(fast) in err and "give --fps=N" in err and not (tmp_path / "o2" / "fast").exists()


@pytest.mark.parametrize("flag,value", [("--max-frames", "0"), ("--videos", "-1")])
def test_4_report_counts_below_their_least_are_refused(tiny_demos, tmp_path, capsys, flag, value):
    code = evaluate.main(["report", "--routes", "pose:mediapipe:retarget", "--demos", str(tiny_demos), "--out",
                          str(tmp_path / "r"), flag, value, "--quiet"])
    assert code == 2 and f"{flag}: expected" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_4_resuming_a_run_past_its_end_says_so(tmp_path, tiny_dataset):
    cfg = tmp_path / "jd.yaml"
    cfg.write_text(yaml.safe_dump(typed_config.to_dict(tiny_train_config(tiny_dataset, mode="joint_decoder"))))

    def train(*args):
        return subprocess.run([sys.executable, str(ROOT / "train.py"), *map(str, args)], cwd=ROOT,
                              capture_output=True, text=True, timeout=600)
    assert train("--config", cfg, "--out", tmp_path / "run", "--optim.steps=6", "--optim.decay_steps=2",
                 "--quiet").returncode == 0
    r = train("--resume", "auto", "--out", tmp_path / "run", "--optim.steps=3", "--quiet")
    assert r.returncode == 2 and "the run is at step 6, past optim.steps=3" in r.stderr


def test_7_demos_whose_names_slug_alike_get_videos_of_their_own(tiny_demos, tiny_estimator, tmp_path):
    seq = open_sequences(tiny_demos, split="test", random_frames=False)[0]
    videos = tmp_path / "videos"
    videos.mkdir()
    for name in ("a b", "a_b"):
        write_video(videos / f"{name}.mp4", list(seq.frames()), fps=15)
    cam = tmp_path / "camera.yaml"
    cam.write_text("width: 64\nheight: 64\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55\n")
    out = tmp_path / "r"
    assert evaluate.main(["report", "--routes", "pose:synthetic:retarget", "--estimator-checkpoint",
                          str(tiny_estimator), "--camera", str(cam), "--demos", str(videos), "--out", str(out),
                          "--quiet"]) == 0
    made = sorted(p.name for p in (out / "videos").glob("*.mp4"))
    assert len(made) == 2 and len(set(made)) == 2, made


def test_11_a_report_of_pose_routes_alone_runs_without_a_judge(tiny_demos, tiny_estimator, tmp_path):
    out = tmp_path / "r"
    assert evaluate.main(["report", "--routes", "pose:synthetic:retarget", "--estimator-checkpoint",
                          str(tiny_estimator), "--demos", str(tiny_demos), "--out", str(out), "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["judge"] is None and "no judge" in json.dumps(metrics["notes"])
    (route,) = metrics["models"]
    assert route["metrics"]["ee_error_cm_median"] is not None and "replay_success" in route["metrics"]


def test_read_trajectory_takes_a_slowed_trajectorys_own_rate(tmp_path):
    """A trajectory conversion slowed 100x from 15 fps (0.15 frames/s) is still a trajectory."""
    path = _trajectory(tmp_path / "t", np.zeros((3, 6)), fps=0.15)
    assert read_trajectory(path)["fps"] == pytest.approx(0.15)


def _convert_demos(tiny_joint, tiny_demos, out, split):
    assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_demos), "--split", split, "--out",
                         str(out), "--quiet"]) == 0


def test_2_two_conversions_into_one_out_are_both_listed_and_exported(tiny_joint, tiny_demos, tmp_path):
    from h2r.conversion.__main__ import main as conversion_main

    out = tmp_path / "out"
    _convert_demos(tiny_joint, tiny_demos, out, "train")
    _convert_demos(tiny_joint, tiny_demos, out, "test")
    listed = [s["name"] for s in json.loads((out / "index.json").read_text())["sequences"]]
    assert sorted(listed) == sorted(d.name for d in out.iterdir() if d.is_dir()) and len(listed) == 2
    _convert_demos(tiny_joint, tiny_demos, out, "test")  # again: listed once
    assert len(json.loads((out / "index.json").read_text())["sequences"]) == 2
    assert conversion_main(["lerobot", str(out), "--out", str(tmp_path / "ds"), "--quiet"]) == 0
    assert json.loads((tmp_path / "ds/meta/info.json").read_text())["total_episodes"] == 2


def test_2_an_export_waits_for_no_conversion_and_reads_nothing_outside(tiny_joint, tiny_demos, tmp_path, capsys):
    import shutil

    from h2r.conversion.__main__ import main as conversion_main
    from h2r.datasets.output_lock import output_lock

    out = tmp_path / "out"
    _convert_demos(tiny_joint, tiny_demos, out, "test")
    with output_lock(out, "convert.py"):  # a conversion still writing it
        assert conversion_main(["lerobot", str(out), "--out", str(tmp_path / "ds"), "--quiet"]) == 2
    assert "convert.py" in capsys.readouterr().err and not (tmp_path / "ds").exists()
    name = json.loads((out / "index.json").read_text())["sequences"][0]["name"]
    shutil.move(out / name, tmp_path / "elsewhere")
    (out / name).symlink_to(tmp_path / "elsewhere")  # a demo folder that is a symlink out of the output
    assert conversion_main(["lerobot", str(out), "--out", str(tmp_path / "ds"), "--quiet"]) == 2
    assert "outside" in capsys.readouterr().err and not (tmp_path / "ds").exists()


OPENCV_CAMERA = """%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, 0., 0., 0., 0. ]
camera_T_world: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 2., 0., 0., 0., 1. ]
"""


@pytest.mark.parametrize("edit,said", [
    (lambda t: t.replace("data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]", "data: [ 1., 2. ]"),
     "OpenCV cannot read this calibration file"),
    (lambda t: t[:120], "OpenCV cannot read this calibration file"),
    (lambda t: t.replace("image_width: 640", "image_width: abc"), "'image_width' must be a whole number of pixels, "
     "found 'abc'"),
    (lambda t: t.replace("image_width: 640", "image_width: 127.9"), "found 127.9"),
    (lambda t: t.replace("500., 0., 320.", ".nan, 0., 320."), "'K' must hold finite numbers, found nan at [0, 0]"),
    (lambda t: t.replace("0.1, 0., 0.", ".nan, 0., 0."), "'distortion' must hold finite numbers, found nan at 0")])
def test_5_8_opencv_camera_files_that_crashed_or_misled(tmp_path, edit, said):
    from h2r.datasets import camera_file

    assert camera_file.from_file(_write(tmp_path / "ok.yml", OPENCV_CAMERA)).width == 640
    with pytest.raises(camera_file.CalibrationError, match=re.escape(said)) as err:
        camera_file.from_file(_write(tmp_path / "cam.yml", edit(OPENCV_CAMERA)))
    assert str(tmp_path / "cam.yml") in str(err.value)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_8_time_stamps_going_back_are_named_in_the_export(tiny_joint, tiny_demos, tmp_path, capsys):
    from h2r.conversion.__main__ import main as conversion_main

    out = tmp_path / "out"
    _convert_demos(tiny_joint, tiny_demos, out, "test")
    path = next(out.glob("*/trajectory.json"))
    body = json.loads(path.read_text())
    body["time_s"][5] = body["time_s"][4]
    path.write_text(json.dumps(body))
    assert conversion_main(["lerobot", str(out), "--out", str(tmp_path / "ds"), "--quiet"]) == 2
    assert "that increase from frame to frame" in capsys.readouterr().err


class _Payload:
    """Not a tensor, a number or a string: what a safe load refuses."""


def test_8_a_pickled_object_is_refused_without_torchs_advice_to_load_it_unsafely(tmp_path):
    import torch
    from h2r.checkpoints import CheckpointError
    from h2r.conversion.inference import Translator

    path = tmp_path / "evil.pt"
    torch.save({"kind": "h2r_translation", "payload": _Payload()}, path)
    with pytest.raises(CheckpointError) as err:
        Translator.load(path, "cpu")
    said = str(err.value)
    assert str(path) in said and "a safe load refuses" in said and said.endswith("it is not loaded")
    assert "weights_only=False" not in said


@pytest.mark.parametrize("args,said", [
    (["--board-square", "-0.025"], "--board-square must be the table board's square side in metres"),
    (["--board-square", "0"], "--board-square must be"),
    (["--board-yaw", "nan"], "--board-yaw must be an angle in degrees"),
    (["--out", "MISSING/cam.yaml"], "does not exist; create it first"),
    (["--out", "FOLDER"], "is a folder; expected the camera file to write")])
def test_3_4_calibrate_refuses_bad_values_and_outputs_before_reading_a_photo(tmp_path, capsys, args, said):
    from h2r.camera.__main__ import main as camera_main

    (tmp_path / "FOLDER").mkdir()
    args = [a.replace("MISSING", str(tmp_path / "missing")).replace("FOLDER", str(tmp_path / "FOLDER"))
            for a in args]
    base = ["calibrate", "--images", str(ROOT / "tests/data/opencv_left/left0*.jpg"), "--board", "9x6",
            "--square", "0.025"]
    if "--out" not in args:
        base += ["--out", str(tmp_path / "cam.yaml")]
    with pytest.raises(SystemExit) as exit_:
        camera_main(base + args)
    assert exit_.value.code == 2 and said in capsys.readouterr().err
    assert not (tmp_path / "cam.yaml").exists() and not (tmp_path / "missing").exists()


def test_3_render_merge_on_a_full_disk_says_so(tiny_dataset, tmp_path, monkeypatch, capsys):
    """`render merge` has no --out: its out-of-space message names the folder it merges (an AttributeError
    before)."""
    import errno
    import shutil

    import h2r.render.__main__ as render_cli
    folder = tmp_path / "ds"
    shutil.copytree(tiny_dataset, folder)

    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(render_cli, "merge_parts", full)
    assert render_cli.main(["merge", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and str(folder) in err and "Traceback" not in err


def test_3_outputs_in_the_way_are_refused_before_the_work(tiny_demos, tiny_dataset, tmp_path, capsys):
    """A file where `pose estimate` writes its folder, a folder where `cycleae --save-model` and `judge --out` write
    a file: refused up front, with the flag and the path (tracebacks before, the last two after training)."""
    from h2r.pose.__main__ import main as pose_main

    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    a_folder = tmp_path / "a_folder"
    a_folder.mkdir()
    assert pose_main(["estimate", "--input", str(tiny_demos), "--out", str(a_file), "--estimator", "mediapipe"]) == 2
    assert str(a_file) in capsys.readouterr().err
    assert evaluate.main(["cycleae", "--out", str(tmp_path / "c"), "--repeats", "1", "--epochs", "1",
                          "--save-model", str(a_folder), "--quiet"]) == 2
    assert "--save-model" in capsys.readouterr().err and not (tmp_path / "c" / "tables.md").exists()
    assert evaluate.main(["judge", "--robot", str(tiny_dataset), "--out", str(a_folder), "--steps", "2",
                          "--quiet"]) == 2
    assert f"--out {a_folder}: is a folder" in capsys.readouterr().err


def test_3_the_out_of_space_message_names_the_folder_that_filled_and_tells_a_limit_from_a_full_disk(tmp_path):
    """A write refused outside --out (an export, a model, the cache) names that folder, not --out; EFBIG (`ulimit
    -f`) and EDQUOT are said to be a file-size limit and a quota, not a full disk; the free space is read when the
    message is made."""
    import errno

    from h2r.datasets import format as fmt

    out, other = tmp_path / "out", tmp_path / "lerobot" / "data.parquet"

    def refused(code, name):
        try:
            raise OSError(code, os.strerror(code), str(name))
        except OSError as inner:
            try:
                raise RuntimeError("while exporting") from inner
            except RuntimeError as outer:
                return outer

    said = fmt.no_space_message(out, exc=refused(errno.ENOSPC, other))
    assert said.startswith(f"{other.parent.absolute()}: out of disk space") and "--out" not in said
    said = fmt.no_space_message(out, exc=refused(errno.ENOSPC, out / "demo" / "video.mp4"))
    assert said.startswith(f"{out}: out of disk space") and "give --out on another disk" in said
    said = fmt.no_space_message(out, exc=refused(errno.EFBIG, out / "a.npz"))
    assert "file-size limit" in said and "not a full disk" in said and "out of disk space" not in said
    said = fmt.no_space_message(out, exc=refused(errno.EDQUOT, out / "a.npz"))
    assert "quota" in said and "out of disk space" not in said
    assert "MB free there now" in fmt.no_space_message(out)


def test_8_the_joint_route_on_another_cameras_video_names_it_and_says_what_to_give(tmp_path, tiny_dataset,
                                                                                     tiny_demos, tiny_decoder):
    """A 4:3 video through a model whose J_E reads silhouettes against its square robot scene: the video is named,
    and the message says to give --background."""
    from h2r.translation.trainer import Trainer

    cfg = tiny_train_config(tiny_dataset, tiny_demos, "joint", model={"joint_decoder": str(tiny_decoder),
                                                                       "encoder_input": "silhouette"},
                            optim={"steps": 1, "decay_steps": 0})
    ckpt = Trainer(cfg, tmp_path / "run").run()
    video = tmp_path / "phone.mp4"
    write_video(video, [np.full((48, 64, 3), 90 + 10 * i, np.uint8) for i in range(6)], 15)
    r = subprocess.run([sys.executable, "convert.py", "--checkpoint", str(ckpt), "--input", str(video), "--out",
                        str(tmp_path / "out"), "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert str(video) in r.stderr and "a 64x48 frame cannot be compared" in r.stderr
    assert "--background median" in r.stderr and "--background FILE" in r.stderr


def test_8_resume_auto_over_checkpoints_none_of_which_loads_does_not_advise_itself(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "step_0000500.pt").write_bytes(b"not a checkpoint")
    r = subprocess.run([sys.executable, "train.py", "--config", "configs/quick_joint.yaml", "--resume", "auto",
                        "--out", str(run)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert "--resume auto found 1 checkpoint(s) and none loads" in r.stderr and "--overwrite" in r.stderr
    assert "continue it with --resume auto" not in r.stderr


def _video_at(path, times_s):
    from fractions import Fraction

    import av

    with av.open(str(path), mode="w") as out:
        stream = out.add_stream("libx264", rate=30)
        stream.width, stream.height, stream.pix_fmt = 32, 32, "yuv420p"
        stream.time_base = Fraction(1, 1000)
        for i, t in enumerate(times_s):
            frame = av.VideoFrame.from_ndarray(np.full((32, 32, 3), (8 * i) % 256, np.uint8), format="rgb24")
            frame.pts = int(round(t * 1000))
            frame.time_base = stream.time_base
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return path


def test_a_variable_frame_rate_video_is_read_with_a_warning_and_a_constant_one_without(tmp_path, capsys):
    from h2r.datasets.sequences import Sequence
    from h2r.datasets.video import video_info

    steady = _video_at(tmp_path / "steady.mp4", [i / 30 for i in range(40)])
    jumpy = _video_at(tmp_path / "jumpy.mp4", sorted([i / 30 for i in range(20)] + [1.0 + i / 10 for i in range(20)]))
    assert video_info(steady)["variable_rate"] is None
    lo, hi = video_info(jumpy)["variable_rate"]
    assert lo == pytest.approx(33.3, abs=1) and hi == pytest.approx(366.7, abs=2)  # the gap from 0.63 to 1 s
    Sequence("steady", steady, decode=False)
    assert "variable frame rate" not in capsys.readouterr().err
    Sequence("jumpy", jumpy, decode=False)
    err = capsys.readouterr().err
    assert f"{jumpy}: a variable frame rate (frames 33 to 367 ms apart)" in err and "--fps" in err


def test_3_calibrate_that_cannot_write_its_board_picture_says_so_and_leaves_nothing(tmp_path):
    """The annotated board photo refused for want of room (here the process's file-size limit): exit 2 with the
    message, no board picture half-written, no camera file, and no word telling the user to check a picture that
    is not there (a libpng error and exit 0 before)."""
    import h2r.camera.calibrate as cal

    from tests.camera.test_calibrate import PHOTOS, look_at, synth_board
    from tests.test_faults_round2 import _with_file_size_limit

    K, T = look_at((1.1, -0.45, 1.35), (0.55, -0.05, 0.72), (0, 0, 1), 55.0, 640, 480)
    real = cal.intrinsics(str(PHOTOS / "left*.jpg"), (9, 6), 0.025)
    synth_board(tmp_path / "mine.png", real.K, T, distortion=real.distortion)
    out = tmp_path / "out" / "camera.yaml"
    out.parent.mkdir()
    r = subprocess.run([sys.executable, "-m", "camera", "calibrate", "--images", str(PHOTOS / "left*.jpg"),
                        "--board", "9x6", "--square", "0.025", "--board-image", str(tmp_path / "mine.png"),
                        "--board-square", "0.05", "--board-origin", "0.35,-0.2,0.72", "--board-yaw", "15",
                        "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=300,
                       preexec_fn=_with_file_size_limit(4096))
    assert r.returncode == 2 and "Traceback" not in r.stderr and "libpng" not in r.stderr, r.stderr[-2000:]
    assert "file-size limit" in r.stderr and "Check " not in r.stderr
    assert list(out.parent.iterdir()) == []
