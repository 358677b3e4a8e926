"""Depth beside a video (datasets/depth.py): the forms RGB-D tools save, read into metres; the refusals; the renderer's
depth frames; the pose route lifting its keypoints with them."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from h2r.datasets.depth import DepthError, depth_at, read_depth, write_depth_png

import convert


def _pngs(folder, frames):
    folder.mkdir(parents=True, exist_ok=True)
    for i, z in enumerate(frames):
        write_depth_png(folder / f"{i:06d}.png", z)
    return folder


def test_png_millimetres_npy_and_npz_metres_read_alike_with_holes_as_nan(tmp_path):
    z = np.full((3, 4, 5), 1.234, np.float32)
    z[1, 2, 3] = 0.0  # a hole
    got = read_depth(_pngs(tmp_path / "png", z), 3, (5, 4))
    assert got.shape == (3, 4, 5) and np.isnan(got[1, 2, 3]) and np.nanmax(np.abs(got - 1.234)) < 6e-4
    np.save(tmp_path / "d.npy", z)
    np.savez(tmp_path / "d.npz", depth=z)
    for path in (tmp_path / "d.npy", tmp_path / "d.npz"):
        a = read_depth(path, 3, (5, 4))
        assert np.isnan(a[1, 2, 3]) and np.allclose(a[0], 1.234)
    assert cv2.imread(str(tmp_path / "png" / "000000.png"), cv2.IMREAD_UNCHANGED).dtype == np.uint16
    assert np.isclose(read_depth(tmp_path / "png", 3, (5, 4), scale=0.002)[0, 0, 0], 2.468, atol=1e-3)


def test_bad_depth_is_refused_with_the_file_named(tmp_path):
    z = np.full((3, 4, 5), 1.0, np.float32)
    np.save(tmp_path / "ok.npy", z)
    cases = {"other size": (tmp_path / "ok.npy", 3, (6, 4), "depth frames of 5x4, the video's are 6x4"),
             "other count": (tmp_path / "ok.npy", 4, (5, 4), "3 depth frames for a video of 4")}
    zero = tmp_path / "zero.npy"
    np.save(zero, np.zeros_like(z))
    cases["all holes"] = (zero, 3, (5, 4), "every depth value is 0")
    nan = tmp_path / "nan.npy"
    bad = z.copy()
    bad[2, 0, 0] = np.nan
    np.save(nan, bad)
    cases["NaN"] = (nan, 3, (5, 4), "frame 2 holds NaN")
    eight = tmp_path / "eight"
    eight.mkdir()
    cv2.imwrite(str(eight / "000000.png"), np.zeros((4, 5), np.uint8))
    cases["8-bit"] = (eight, 1, (5, 4), "expected a single-channel 16-bit PNG")
    for name, (path, n, size, said) in cases.items():
        with pytest.raises(DepthError, match=said) as err:
            read_depth(path, n, size)
        assert str(path) in str(err.value), name


def test_depth_at_takes_the_near_half_of_its_window():
    depth = np.full((9, 9), 3.0)
    depth[:, :5] = 1.0  # a limb in front of a wall, its edge at column 5
    depth[4, 4] = np.nan
    assert depth_at(depth, np.array([[4.0, 4.0], [5.0, 4.0], [np.nan, 1.0]]))[:2].tolist() == [1.0, 1.0]


@pytest.fixture(scope="module")
def depth_demos(tiny_depth_demos):
    return tiny_depth_demos


def test_the_renderer_writes_depth_where_the_hand_is(depth_demos):
    from h2r.datasets import camera_file
    from h2r.datasets.human_demos import load_truth, read_manifest, sequence_dir
    from h2r.sim.skeleton import KEYPOINTS

    manifest = read_manifest(depth_demos)
    assert manifest["depth"]["folder"] == "depth" and manifest["depth"]["scale_m"] == 0.001
    calib = camera_file.from_manifest(depth_demos)
    name = manifest["demos"][0]["name"]
    truth = load_truth(depth_demos, name)
    depth = read_depth(sequence_dir(depth_demos, name) / "depth", len(truth["phase"]), (64, 64))
    hand = KEYPOINTS.index("right_hand")
    seen = truth["keypoints_visible"][:, hand]
    got = np.array([depth_at(depth[i], truth["keypoints_2d"][i, hand:hand + 1])[0] for i in np.flatnonzero(seen)])
    want = calib.depth(truth["keypoints_3d"][seen, hand])
    assert np.nanmedian(np.abs(got - want)) < 0.05  # the palm's surface, a few cm before its middle


def test_the_pose_route_lifts_its_keypoints_with_a_demos_depth(depth_demos, tiny_estimator, tmp_path):
    def run(*extra):
        out = tmp_path / f"out{len(extra)}"
        assert convert.main(["--route", "pose", "--estimator", "synthetic", "--estimator-checkpoint",
                             str(tiny_estimator), "--input", str(depth_demos), "--out", str(out), "--videos=false",
                             "--quiet", *extra]) == 0
        return json.loads(next(out.glob("*/trajectory.json")).read_text())
    with_depth = run()
    used = with_depth["depth"]
    assert used["used"] and used["source"].endswith("depth") and used["right_hand_frames_from_depth"] > 0.5
    # the frames whose hand leaves its track are flagged apart from those without a person
    assert with_depth["flag_counts"]["implausible_hand"] == used["right_hand_frames_implausible"]
    without = run("--depth", "none")
    assert without["depth"] == {"used": False, "why": "no depth frames"}
    assert "implausible_hand" not in without["flag_counts"]


def test_a_camera_file_says_its_depth_scale(tmp_path):
    from h2r.datasets import camera_file

    base = "width: 64\nheight: 64\neye: [2.1, -1.8, 1.9]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55\n"
    (tmp_path / "cam.yaml").write_text(base + "depth_scale: 0.0001\n")
    calib = camera_file.from_file(tmp_path / "cam.yaml")
    assert calib.depth_scale == 0.0001 and calib.for_image(32, 32).depth_scale == 0.0001
    assert camera_file.from_file(_write(tmp_path / "plain.yaml", base)).depth_scale is None
    for bad in ("0", "-1", "abc", "true"):
        with pytest.raises(camera_file.CalibrationError, match="'depth_scale' must be the metres per unit"):
            camera_file.from_file(_write(tmp_path / "bad.yaml", base + f"depth_scale: {bad}\n"))


def _write(path, text):
    path.write_text(text)
    return path


def test_robot_frames_rendered_with_depth_hold_the_wrists_depth_and_keep_their_colours(tmp_path):
    """render robot --depth=true: each shard's depth/ beside rgb/, in the manifest; the depth at the flange's pixel
    is the wrist's surface just in front of it along the camera's axis; the colour frames are those rendered without
    depth, and a dataset without depth says so when asked for it."""
    from h2r.datasets.format import DatasetFormatError
    from h2r.datasets.robot_frames import RobotFrames
    from h2r.render.robot_dataset import render_dataset

    from tests.conftest import tiny_config

    made = {}
    for depth in (True, False):
        made[depth] = render_dataset(tiny_config(size=128), tmp_path / str(depth), frames=12, seed=3, workers=1,
                                     progress=False, depth=depth)
    assert made[True]["depth"]["folder"] == "depth" and made[True]["depth"]["scale_m"] == 0.001
    assert made[False]["depth"] is None and made[True]["config_hash"] != made[False]["config_hash"]
    ours, plain = RobotFrames(tmp_path / "True"), RobotFrames(tmp_path / "False")
    assert ours.has_depth and not plain.has_depth
    shards = [np.load(f) for f in sorted((tmp_path / "True" / "shards").glob("shard_*/labels.npz"))]
    lab = {k: np.concatenate([z[k] for z in shards]) for k in ("camera_intrinsics", "camera_extrinsics",
                                                                  "ee_position")}
    for i in range(len(ours)):
        assert np.array_equal(ours.rgb(i), plain.rgb(i))
        z = ours.depth(i)
        assert z.shape == ours.size and np.isfinite(z).mean() > 0.9  # the scene fills the view
        K, E = lab["camera_intrinsics"][i], lab["camera_extrinsics"][i]
        cam = E[:3, :3] @ lab["ee_position"][i] + E[:3, 3]
        u, v = (K @ cam)[:2] / cam[2]
        surface = depth_at(z, np.array([[u, v]]))[0]
        assert 0 < cam[2] - surface < 0.1, (i, cam[2], surface)  # the wrist is about 5 cm thick to its axis
    with pytest.raises(DatasetFormatError, match="rendered without depth"):
        plain.depth(0)
