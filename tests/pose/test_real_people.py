"""The pose route on real photographs of people (OpenCV's samples, tests/data/people): MediaPipe finds them; the body
mapping needs no camera and puts a person reaching forward within the robot's reach; when most frames cannot be
reached, the conversion says why and what to try."""

import json
from pathlib import Path

import cv2

import convert

PEOPLE = Path(__file__).resolve().parents[1] / "data" / "people"
README_CAMERA = "width: 548\nheight: 342\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55.0\n"


def clip(tmp_path, names, repeat=4):
    folder = tmp_path / "clips" / "clip"
    folder.mkdir(parents=True)
    for i, name in enumerate(names * repeat):
        cv2.imwrite(str(folder / f"{i:06d}.png"), cv2.imread(str(PEOPLE / name)))
    return folder


def test_the_body_mapping_needs_no_camera_and_reaches_for_a_person_reaching_forward(tmp_path, capsys):
    src = clip(tmp_path, ["basketball1.png", "basketball2.png"])
    out = tmp_path / "out"
    assert convert.main(["--route", "pose", "--mapping", "body", "--input", str(src), "--out", str(out),
                         "--videos=false", "--quiet"]) == 0
    meta = json.loads((out / "clip" / "trajectory.json").read_text())
    assert meta["pose_route"]["mapping"] == "body" and meta["pose_route"]["camera"] is None
    assert meta["pose_route"]["estimator"] == "mediapipe" and sum(meta["landmarks"]["found"]) == 8
    assert meta["flag_counts"]["unreachable"] == 0 and meta["flag_counts"]["no_person"] == 0
    assert "warning" not in capsys.readouterr().err
    # without --mapping body and without a camera, the refusal names the way out
    assert convert.main(["--route", "pose", "--input", str(src), "--out", str(tmp_path / "o2"), "--quiet"]) == 2
    assert "--mapping body" in capsys.readouterr().err


def test_mostly_unreachable_frames_get_a_reason_and_what_to_try(tmp_path, capsys):
    """The README's look-at camera does not see this footballer from the robot's table: every frame is unreachable,
    and the warning says why and names the body mapping."""
    src = clip(tmp_path, ["messi5.jpg"])
    (tmp_path / "cam.yaml").write_text(README_CAMERA)
    assert convert.main(["--route", "pose", "--estimator", "mediapipe", "--mapping", "retarget", "--input", str(src),
                         "--out", str(tmp_path / "out"), "--videos=false", "--quiet", "--camera",
                         str(tmp_path / "cam.yaml")]) == 0
    err = capsys.readouterr().err
    assert "warning: clip: 4 of 4 frames unreachable" in err
    assert "python -m camera calibrate" in err and "--mapping body" in err


def test_the_body_mapping_fits_an_arm_held_out_into_the_workspace(tmp_path, capsys):
    """The footballer's arm, raised and held out, has no tabletop pose of its own: the body mapping fits the motion
    into the robot's workspace, so every frame is reachable and clear of the table, and says what it gives."""
    src = clip(tmp_path, ["messi5.jpg"])
    assert convert.main(["--route", "pose", "--estimator", "mediapipe", "--mapping", "body", "--input", str(src),
                         "--out", str(tmp_path / "out"), "--videos=false", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "unreachable" not in err and "the motion's shape in the robot's workspace" in err
    meta = json.loads((tmp_path / "out" / "clip" / "trajectory.json").read_text())
    assert meta["flag_counts"]["unreachable"] == 0 and meta["flag_counts"]["table_collision"] == 0
    assert meta["flag_counts"]["self_collision"] == 0


def test_an_intrinsics_only_calibration_serves_the_body_mapping_and_is_refused_for_retargeting(tmp_path, capsys):
    """OpenCV's own calibration of its camera (intrinsics and distortion, no pose): the body mapping takes it and
    undistorts the frames with it; metric retargeting, which needs the camera's place, still refuses it."""
    intrinsics = Path(__file__).resolve().parents[1] / "data" / "opencv_left" / "left_intrinsics.yml"
    folder = tmp_path / "clips" / "clip"
    folder.mkdir(parents=True)
    for i, name in enumerate(["basketball1.png", "basketball2.png"] * 3):  # at the calibration's 640 x 480
        cv2.imwrite(str(folder / f"{i:06d}.png"), cv2.resize(cv2.imread(str(PEOPLE / name)), (640, 480)))
    out = tmp_path / "out"
    assert convert.main(["--route", "pose", "--estimator", "mediapipe", "--mapping", "body", "--camera",
                         str(intrinsics), "--input", str(folder), "--out", str(out), "--videos=false",
                         "--quiet"]) == 0
    meta = json.loads((out / "clip" / "trajectory.json").read_text())
    assert meta["pose_route"]["camera"]["source"] == str(intrinsics)
    assert meta["flag_counts"]["unreachable"] == 0 and meta["flag_counts"]["no_person"] < 6
    assert convert.main(["--route", "pose", "--estimator", "mediapipe", "--mapping", "retarget", "--camera",
                         str(intrinsics), "--input", str(folder), "--out", str(tmp_path / "o2"), "--quiet"]) == 2
    assert "holds the camera's intrinsics (K) but not where it is" in capsys.readouterr().err


def test_mediapipe_gives_the_persons_pixels_on_a_real_photograph():
    """MediaPipe's segmentation (what the pose route takes each hand as the arm's tip in, with depth): a mask at the
    frame's size that holds the person's landmarks and not the whole frame."""
    import numpy as np
    from h2r.pose.estimators import load_estimator

    frame = cv2.imread(str(PEOPLE / "messi5.jpg"))[:, :, ::-1]
    est = load_estimator("mediapipe")
    assert est.estimate([frame], None).person is None  # asked for by the depth lift only
    lm = est.estimate([frame, frame], None, person=True)
    assert lm.found.all() and lm.person.shape == (2, *frame.shape[:2]) and lm.person.dtype == bool
    mask = lm.person[0]
    assert 0.02 < mask.mean() < 0.6
    u, v = np.round(lm.uv[0]).astype(int).T
    inside = mask[np.clip(v, 0, mask.shape[0] - 1), np.clip(u, 0, mask.shape[1] - 1)]
    assert inside.mean() >= 0.7, inside
