"""The camera: from a demos manifest and from users' files, its geometry, and the files it refuses."""

import json

import numpy as np
import pytest
from h2r.datasets import camera_file as calibration
from h2r.datasets.camera_file import CalibrationError
from h2r.datasets.human_demos import load_truth, read_manifest


def test_the_manifest_camera_is_the_one_the_frames_were_rendered_with(tiny_demos):
    calib = calibration.from_manifest(tiny_demos)
    name = read_manifest(tiny_demos)["demos"][0]["name"]
    truth = load_truth(tiny_demos, name)
    np.testing.assert_allclose(calib.K, truth["camera_intrinsics"][0], atol=1e-9)
    np.testing.assert_allclose(calib.camera_T_world, truth["camera_extrinsics"][0], atol=1e-9)
    # Projecting the keypoints gives their pixels; a pixel at the point's depth gives the point back.
    kp3 = truth["keypoints_3d"]
    np.testing.assert_allclose(calib.project(kp3), truth["keypoints_2d"], atol=1e-6)
    np.testing.assert_allclose(calib.backproject(truth["keypoints_2d"], calib.depth(kp3)), kp3, atol=1e-9)


def test_a_file_in_either_form_gives_the_same_camera(tmp_path, tiny_demos):
    ref = calibration.from_manifest(tiny_demos)
    look = tmp_path / "cam.yaml"
    look.write_text("width: 64\nheight: 64\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55\n")
    mat = tmp_path / "cam.json"
    mat.write_text(json.dumps({"width": 64, "height": 64, "K": ref.K.tolist(),
                               "world_T_camera": np.linalg.inv(ref.camera_T_world).tolist(),
                               "stand_position": [0.1, -0.2]}))
    a, b = calibration.from_file(look), calibration.from_file(mat)
    for c in (a, b):
        np.testing.assert_allclose(c.K, ref.K, atol=1e-9)
        np.testing.assert_allclose(c.camera_T_world, ref.camera_T_world, atol=1e-9)
    assert b.stand_position == (0.1, -0.2)
    # Frames of another size with the same aspect: the intrinsics scale; another aspect is refused.
    np.testing.assert_allclose(a.for_image(128, 128).K[0, 0], 2 * a.K[0, 0])
    with pytest.raises(CalibrationError, match="aspect"):
        a.for_image(128, 64)


@pytest.mark.parametrize("text, match", [
    ("width: 64\nheight: 64\neye: [2, -1, 1]\n", r"needs \['target', 'fov_deg'\]"),
    ("width: 64\nheight: 64\neye: [2, -1, 1]\ntarget: [0, 0, 1]\nfov_deg: 55\nK: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n",
     "either"),
    ("width: 64\nheight: 64\n", "neither"),
    ("width: 64\nheight: 64\neye: [2, -1, 1]\ntarget: [0, 0, 1]\nfov_deg: 55\nfocus: 3\n", "unknown keys"),
    ("width: -1\nheight: 64\neye: [2, -1, 1]\ntarget: [0, 0, 1]\nfov_deg: 55\n", "'width'"),
    ("width: 64\nheight: 64\neye: [2, -1]\ntarget: [0, 0, 1]\nfov_deg: 55\n", "'eye' must be 3"),
    ("width: 64\nheight: 64\neye: [2, -1, 1]\ntarget: [0, 0, 1]\nfov_deg: 200\n", "fov_deg"),
    ("width: 64\nheight: 64\nK: [[-5, 0, 32], [0, 5, 32], [0, 0, 1]]\ncamera_T_world: "
     "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n", "positive focal"),
    ("width: 64\nheight: 64\nK: [[5, 0, 32], [0, 5, 32], [0, 0, 1]]\ncamera_T_world: "
     "[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n", "rigid transform"),
    ("width: 64\nheight: 64\nK: [[5, 0, 32], [0, 5, 32], [0, 0, 1]]\n", "exactly one of"),
    ("[1, 2]\n", "expected a mapping"),
    ("width: [64\n", "not valid YAML"),
])
def test_bad_camera_files_are_refused_with_the_file_and_the_reason(tmp_path, text, match):
    path = tmp_path / "camera.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=match) as err:
        calibration.from_file(path)
    assert str(path) in str(err.value)


def test_a_missing_camera_file_is_named(tmp_path):
    with pytest.raises(CalibrationError, match="found nothing"):
        calibration.from_file(tmp_path / "nope.yaml")
