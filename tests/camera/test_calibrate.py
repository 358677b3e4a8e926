"""Camera calibration (camera/) and camera files (datasets/camera_file.py): OpenCV's own checkerboard photos give
OpenCV's own intrinsics; a board photo gives the camera's pose in the robot's frame; OpenCV FileStorage, ROS
camera_info and our own files are read, lens distortion included; bad files are refused naming the key and file."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from h2r.camera import calibrate as cal
from h2r.camera.__main__ import main as camera_main
from h2r.datasets import camera_file as calibration
from h2r.datasets.camera_file import CalibrationError, look_at

PHOTOS = Path(__file__).resolve().parents[1] / "data" / "opencv_left"


def test_opencvs_photos_give_opencvs_intrinsics():
    """13 real photos of a 9x6 board (Debian's opencv-doc); OpenCV's calibration sample computed them with a fixed
    aspect ratio (flags 2): left_intrinsics.yml."""
    fs = cv2.FileStorage(str(PHOTOS / "left_intrinsics.yml"), cv2.FILE_STORAGE_READ)
    K_cv, d_cv = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat().reshape(-1)
    err_cv = fs.getNode("avg_reprojection_error").real()
    fs.release()
    intr = cal.intrinsics(str(PHOTOS / "left*.jpg"), (9, 6), 0.025, fix_aspect=True)
    assert len(intr.used) == 13 and not intr.skipped and (intr.width, intr.height) == (640, 480)
    assert intr.K[0, 0] == pytest.approx(K_cv[0, 0], rel=0.005) and intr.K[1, 1] == pytest.approx(K_cv[1, 1], rel=0.005)
    assert abs(intr.K[0, 2] - K_cv[0, 2]) < 2 and abs(intr.K[1, 2] - K_cv[1, 2]) < 2
    assert intr.distortion[0] == pytest.approx(d_cv[0], abs=0.01)  # k1, the dominant radial term
    assert intr.rms_px < 0.5 and intr.rms_px == pytest.approx(err_cv, abs=0.05)
    with pytest.raises(CalibrationError, match="found in 0 of 13 photos"):
        cal.intrinsics(str(PHOTOS / "left*.jpg"), (7, 7), 0.025)


def synth_board(path, K, T, board=(9, 6), sq=0.05, origin=(0.35, -0.2, 0.72), yaw=15.0, size=(640, 480),
                distortion=()):
    """A photo of a board lying on the table, drawn through a known camera (K, camera_T_world, its distortion)."""
    camera = calibration.Calibration(K, T, size[0], size[1], distortion=tuple(distortion))
    w_T_b = cal.world_T_board(origin, yaw)
    img = np.full((size[1], size[0], 3), 235, np.uint8)
    for i in range(-1, board[0]):
        for j in range(-1, board[1]):
            if (i + j) % 2:
                continue
            pts = np.array([[i, j, 0], [i + 1, j, 0], [i + 1, j + 1, 0], [i, j + 1, 0]], float) * sq
            uv = camera.project((w_T_b[:3, :3] @ pts.T).T + w_T_b[:3, 3])
            cv2.fillConvexPoly(img, np.round(uv * 16).astype(np.int32), (20, 20, 20), cv2.LINE_AA, 4)
    cv2.imwrite(str(path), img)


def test_a_board_on_the_table_gives_the_cameras_pose_in_the_robots_frame(tmp_path):
    K, T = look_at((1.1, -0.45, 1.35), (0.55, -0.05, 0.72), (0, 0, 1), 55.0, 640, 480)
    synth_board(tmp_path / "table.png", K, T)
    T_found, err = cal.extrinsics(tmp_path / "table.png", K, np.zeros(5), (9, 6), 0.05, (0.35, -0.2, 0.72), 15.0)
    eye = -T_found[:3, :3].T @ T_found[:3, 3]
    assert np.abs(eye - [1.1, -0.45, 1.35]).max() < 0.01 and np.abs(T_found[:3, :3] - T[:3, :3]).max() < 0.01
    assert err < 0.5
    # the command: intrinsics from the real photos, the pose from a photo at their resolution, one file for --camera
    real = cal.intrinsics(str(PHOTOS / "left*.jpg"), (9, 6), 0.025)
    synth_board(tmp_path / "mine.png", real.K, T, distortion=real.distortion)
    out = tmp_path / "camera.yaml"
    assert camera_main(["calibrate", "--images", str(PHOTOS / "left*.jpg"), "--board", "9x6", "--square", "0.025",
                        "--board-image", str(tmp_path / "mine.png"), "--board-square", "0.05",
                        "--board-origin", "0.35,-0.2,0.72", "--board-yaw", "15", "--out", str(out)]) == 0
    calib = calibration.from_file(out)
    assert np.abs(calib.eye - [1.1, -0.45, 1.35]).max() < 0.01 and len(calib.distortion) == 5
    assert (tmp_path / "camera.board.png").is_file()
    assert calibration.from_file(out).to_dict()["distortion"] == list(calib.distortion)


def test_opencv_and_ros_files_are_read_and_intrinsics_alone_are_refused_with_what_to_do(tmp_path):
    with pytest.raises(CalibrationError, match="left_intrinsics.yml: holds the camera's intrinsics .* not where it "
                                               "is in the robot's frame.*python -m camera calibrate"):
        calibration.from_file(PHOTOS / "left_intrinsics.yml")
    text = (PHOTOS / "left_intrinsics.yml").read_text() + (
        "camera_T_world: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
        "   data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 2., 0., 0., 0., 1. ]\n")
    (tmp_path / "cv.yml").write_text(text)
    c = calibration.from_file(tmp_path / "cv.yml")
    assert (c.width, c.height) == (640, 480) and c.K[0, 0] == pytest.approx(535.9157, abs=1e-3)
    assert len(c.distortion) == 5 and c.distortion[0] == pytest.approx(-0.26637, abs=1e-5)
    ros = tmp_path / "left.yaml"
    ros.write_text("image_width: 640\nimage_height: 480\ncamera_name: left\n"
                   "camera_matrix: {rows: 3, cols: 3, data: [535.9, 0, 342.3, 0, 535.9, 235.6, 0, 0, 1]}\n"
                   "distortion_model: plumb_bob\n"
                   "distortion_coefficients: {rows: 1, cols: 5, data: [-0.266, -0.0386, 0.00178, -0.00028, 0.238]}\n"
                   "world_T_camera: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -2], [0, 0, 0, 1]]\n")
    r = calibration.from_file(ros)
    assert r.K[1, 2] == pytest.approx(235.6) and r.distortion[4] == pytest.approx(0.238)
    assert r.eye[2] == pytest.approx(-2)
    ros.write_text(ros.read_text().replace("cols: 5, data: [-0.266, -0.0386, 0.00178, -0.00028, 0.238]",
                                           "cols: 3, data: [1, 2, 3]"))
    with pytest.raises(CalibrationError, match="left.yaml: 'distortion' must be 4, 5, 8, 12 or 14 finite numbers"):
        calibration.from_file(ros)


def test_distortion_is_applied_where_pixels_meet_rays():
    K, T = look_at((2.1, -1.8, 1.9), (0.4, 0.0, 1.0), (0, 0, 1), 55.0, 640, 480)
    plain = calibration.Calibration(K, T, 640, 480)
    lens = calibration.Calibration(K, T, 640, 480, distortion=(-0.27, 0.05, 0.001, -0.0003, 0.0))
    world = np.array([[0.5, 0.3, 1.0], [1.2, -0.9, 0.5], [0.4, 0.0, 1.0]])
    uv_plain, uv_lens = plain.project(world), lens.project(world)
    assert np.abs(uv_plain - uv_lens)[:2].max() > 1 and np.abs(uv_plain - uv_lens)[2].max() < 1e-9  # off-centre
    np.testing.assert_allclose(lens.backproject(uv_lens, lens.depth(world)), world, atol=1e-6)
    np.testing.assert_allclose(lens.undistort(uv_lens), uv_plain, atol=1e-3)
    half = lens.for_image(320, 240)  # resizing keeps the coefficients (they act on normalised coordinates)
    np.testing.assert_allclose(half.project(world), uv_lens / 2, atol=1e-6)


def test_the_renderer_films_from_a_camera_file(tmp_path):
    """`render ... --camera FILE`: a calibrated file (K and camera_T_world) renders what the same look-at settings
    render; a camera the renderer cannot match (principal point off the centre) is refused naming the file."""
    import json

    from h2r.render.__main__ import main as render_main

    K, T = look_at((2.2, 1.6, 2.1), (0.5, 0.0, 0.9), (0, 0, 1), 50.0, 64, 64)
    cam = tmp_path / "cam.yaml"
    calibration.write_file(calibration.Calibration(K, T, 64, 64, (0.1, 0.0)), cam)
    common = ["robot", "--frames", "10", "--size", "64", "--workers", "1", "--quiet", "--motion.episode_frames=10",
              "--shard_frames=10"]
    assert render_main([*common, "--out", str(tmp_path / "file"), "--camera", str(cam)]) == 0
    assert render_main([*common, "--out", str(tmp_path / "set"), "--camera.eye=[2.2,1.6,2.1]",
                        "--camera.target=[0.5,0.0,0.9]", "--camera.fov_deg=50", "--human.stand_position=[0.1,0]"]) == 0
    a, b = (json.loads((tmp_path / n / "dataset.json").read_text())["config"] for n in ("file", "set"))
    np.testing.assert_allclose(a["camera"]["eye"], b["camera"]["eye"], atol=1e-5)
    assert a["camera"]["fov_deg"] == pytest.approx(50.0, abs=1e-4) and a["human"]["stand_position"] == [0.1, 0.0]
    fa, fb = (cv2.imread(str(sorted((tmp_path / n / "shards").rglob("*.png"))[0])) for n in ("file", "set"))
    assert np.abs(fa.astype(int) - fb.astype(int)).mean() < 0.5  # the same view (float round-off at edges)
    K[0, 2] += 10
    calibration.write_file(calibration.Calibration(K, T, 64, 64), cam)
    assert render_main([*common, "--out", str(tmp_path / "bad"), "--camera", str(cam)]) == 2
