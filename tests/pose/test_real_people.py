"""The pose route on real photographs of people (OpenCV's samples, tests/data/people): MediaPipe finds them; the body
mapping needs no camera and puts a person reaching forward within the robot's reach; when most frames cannot be
reached, the conversion says why and what to try."""

import json
from pathlib import Path

import cv2
import pytest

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


@pytest.mark.parametrize("mapping", ["retarget", "body"])
def test_mostly_unreachable_frames_get_a_reason_and_what_to_try(tmp_path, capsys, mapping):
    """The README's look-at camera does not see this footballer from the robot's table: every frame is unreachable,
    and the warning says why; the body mapping maps an arm raised and held out out of reach, and says that."""
    src = clip(tmp_path, ["messi5.jpg"])
    (tmp_path / "cam.yaml").write_text(README_CAMERA)
    argv = ["--route", "pose", "--estimator", "mediapipe", "--mapping", mapping, "--input", str(src), "--out",
            str(tmp_path / "out"), "--videos=false", "--quiet"]
    assert convert.main(argv + (["--camera", str(tmp_path / "cam.yaml")] if mapping == "retarget" else [])) == 0
    err = capsys.readouterr().err
    assert "warning: clip: 4 of 4 frames unreachable" in err
    if mapping == "retarget":
        assert "python -m camera calibrate" in err and "--mapping body" in err
    else:
        assert "suits a person reaching forward" in err
