"""convert.py --route pose end to end on rendered demos (both estimators), and what it refuses."""

import json

import numpy as np
import pytest
from h2r.datasets.video import read_video, write_video
from h2r.robot.assets import robot_spec
from h2r.sim.config import RenderConfig
from h2r.sim.stage import RobotStage

import convert

JOINTS = list(robot_spec("ur10").joint_names)


def run(*argv):
    return convert.main([*map(str, argv), "--quiet"])


def test_a_demos_dataset_becomes_trajectories_with_the_synthetic_estimator(tiny_estimator, tiny_demos, tmp_path):
    out = tmp_path / "out"
    assert run("--route", "pose", "--estimator", "synthetic", "--estimator-checkpoint", tiny_estimator,
               "--input", tiny_demos, "--out", out) == 0
    index = json.loads((out / "index.json").read_text())
    (seq,) = index["sequences"]  # the tiny demos' test split holds one demo
    folder = out / seq["name"]
    for f in ("trajectory.csv", "trajectory.json", "trajectory.npy", "trajectory.png", "render.mp4",
              "side_by_side.mp4"):
        assert (folder / f).is_file(), f
    assert not (folder / "G.mp4").exists()  # the pose route draws no G(x)
    meta = json.loads((folder / "trajectory.json").read_text())
    assert meta["pose_route"]["estimator"] == "synthetic" and meta["pose_route"]["mapping"] == "retarget"
    assert meta["joints"]["names"] == JOINTS
    q = np.load(folder / "trajectory.npy")
    assert q.shape == (seq["frames"], 7) and np.isfinite(q).all()  # six joints and the gripper
    assert len(meta["landmarks"]["uv"]) == seq["frames"]
    frames = list(read_video(folder / "side_by_side.mp4"))
    assert len(frames) == seq["frames"] and frames[0].shape[1] == 2 * frames[0].shape[0]  # input | robot


def test_mediapipe_on_a_demo_video_with_a_camera_file(tiny_demos, tmp_path):
    """The pretrained BlazePose (weights from the mediapipe wheel) on a rendered demo, as a user's video."""
    from h2r.datasets.sequences import open_sequences

    seq = open_sequences(tiny_demos, split="test", random_frames=False)[0]
    video = tmp_path / "pick.mp4"
    write_video(video, list(seq.frames()), fps=15)
    cam = tmp_path / "camera.yaml"
    cam.write_text("width: 64\nheight: 64\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55\n")
    out = tmp_path / "out"
    assert run("--route", "pose", "--estimator", "mediapipe", "--camera", cam, "--input", video, "--out", out,
               "--videos=false") == 0
    meta = json.loads((out / "pick" / "trajectory.json").read_text())
    found = np.asarray(meta["landmarks"]["found"])
    assert found.mean() > 0.5, "MediaPipe should find the rendered person in most frames"
    # Frames where it did not are filled and flagged, never dropped.
    assert len(meta["flags"].get("no_person", [])) == int((~found).sum())
    assert np.load(out / "pick" / "trajectory.npy").shape == (len(seq), 7)


def test_a_video_without_a_person_is_a_clear_error(tmp_path, capsys):
    with RobotStage(RenderConfig(size=64)) as stage:
        empty = stage.render_empty()
    video = tmp_path / "empty_room.mp4"
    write_video(video, [empty] * 8, fps=15)
    cam = tmp_path / "camera.yaml"
    cam.write_text("width: 64\nheight: 64\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55\n")
    out = tmp_path / "out"
    assert run("--route", "pose", "--estimator", "mediapipe", "--camera", cam, "--input", video, "--out", out) == 2
    err = capsys.readouterr().err
    assert "found no person in any of its 8 frames" in err and str(video) in err
    assert not (out / "empty_room").exists()


@pytest.mark.parametrize("extra, match", [
    ([], "needs the camera that filmed it"),
    (["--camera", "missing.yaml"], "found nothing"),
    (["--estimator", "synthetic", "--estimator-checkpoint", "missing.pt", "--camera", "CAM"],
     "needs its checkpoint"),
    (["--mapping", "retarget", "--checkpoint", "cae.pt"], None),
])
def test_pose_route_inputs_that_are_refused(tmp_path, capsys, extra, match):
    video = tmp_path / "v.mp4"
    write_video(video, [np.zeros((64, 64, 3), np.uint8)] * 3, fps=15)
    cam = tmp_path / "cam.yaml"
    cam.write_text("width: 64\nheight: 64\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55\n")
    args = [str(cam) if a == "CAM" else str(tmp_path / a) if a.endswith((".yaml", ".pt")) else a for a in extra]
    if match is None:  # an argparse error: --checkpoint with --route pose is a CycleAutoencoder
        with pytest.raises(SystemExit):
            run("--route", "pose", "--input", video, "--out", tmp_path / "out", *args)
        assert "CycleAutoencoder" in capsys.readouterr().err
        return
    assert run("--route", "pose", "--input", video, "--out", tmp_path / "out", *args) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
