"""The joint route with depth frames: J_E's TCP moved along the camera's ray to the depth at its pixel
(conversion.route.along_ray), on the tiny demos' own rendered depth; and convert.py doing it by itself."""

from __future__ import annotations

import json

import numpy as np
import pytest
from h2r.conversion.route import along_ray
from h2r.datasets import camera_file as calibration
from h2r.datasets import format as fmt
from h2r.datasets.depth import DEPTH_SURFACE
from h2r.datasets.human_demos import load_truth, sequence_dir
from h2r.datasets.sequences import open_sequences
from h2r.robot.kinematics import forward_kinematics
from h2r.robot.ur_ik import ik_nearest, tcp_position
from h2r.sim.config import RenderConfig
from h2r.sim.stage import RobotStage

import convert
from h2r import typed_config


@pytest.fixture(scope="module")
def stage(tiny_depth_demos):
    cfg = typed_config.from_dict(RenderConfig, fmt.read_json(tiny_depth_demos / fmt.MANIFEST, "m")["config"])
    with RobotStage(cfg) as s:
        yield s


@pytest.fixture(scope="module")
def demo(tiny_depth_demos):
    """(the true joints [N, 6], the hand [N, 3], the demo's depth frames [N, H, W], its camera) of a test demo."""
    seq = open_sequences(tiny_depth_demos, split="test", random_frames=False)[0]
    truth = load_truth(tiny_depth_demos, seq.name)
    return truth["robot_joints_rad"], truth["hand_position"], seq.depth(), calibration.from_manifest(tiny_depth_demos)


def pushed_along_the_ray(q, camera, stage, metres):
    """`q` with each TCP moved `metres` farther along the camera's ray (the flange's orientation kept): the miss
    one silhouette cannot see."""
    base, offset = stage.base_pose(), stage.tcp_offset
    out = q.copy()
    for i, qi in enumerate(q):
        T = forward_kinematics(qi, base)
        tcp = T[:3, 3] + offset * T[:3, 2]
        ray = (tcp - camera.eye) / np.linalg.norm(tcp - camera.eye)
        T[:3, 3] += metres * ray
        out[i] = ik_nearest(T, base, stage.scene.joint_space, qi)
    return out


def test_a_tcp_off_along_the_ray_comes_back_to_the_hand_the_depth_shows(demo, stage):
    q_true, hand, depth, camera = demo
    base, offset = stage.base_pose(), stage.tcp_offset
    for push in (0.15, -0.15):
        q = pushed_along_the_ray(q_true, camera, stage, push)
        before = np.linalg.norm(tcp_position(q, base, offset) - hand, axis=1)
        fixed, moved = along_ray(q, depth, camera, stage)
        after = np.linalg.norm(tcp_position(fixed, base, offset) - hand, axis=1)
        assert np.median(before) > 0.14 and moved.mean() > 0.9
        # the depth is the hand's near surface (plus DEPTH_SURFACE): back within a few cm, the pixel unchanged
        assert np.median(after) < 0.04, (push, np.median(after))
        uv_q, uv_fixed = (camera.for_image(depth.shape[2], depth.shape[1]).project(tcp_position(x, base, offset))
                          for x in (q, fixed))
        assert np.abs(uv_q - uv_fixed)[moved].max() < 1e-3
        # the flange's orientation is J_E's
        R_q, R_f = forward_kinematics(q, base)[:, :3, :3], forward_kinematics(fixed, base)[:, :3, :3]
        np.testing.assert_allclose(R_q[moved], R_f[moved], atol=1e-6)


def test_on_the_persons_surface_a_tcp_off_across_the_ray_comes_nearer_the_hand(demo, stage, tiny_depth_demos):
    """A TCP 10 cm off the hand along the ray and 5 cm across it: the ray's depth is then often of what lies behind
    the hand; the person's surface there (the demo's own person masks) brings it much nearer. With nobody in the
    masks the surface step changes nothing."""
    q_true, hand, depth, camera = demo
    seq = open_sequences(tiny_depth_demos, split="test", random_frames=False)[0]
    masks = sequence_dir(tiny_depth_demos, seq.name) / fmt.MASKS
    person = fmt.unpack_masks(fmt.read_npz(masks, "masks", ("bits", "shape")))
    base, offset = stage.base_pose(), stage.tcp_offset
    side = np.cross(hand - camera.eye, [1.0, 0.0, 0.0])  # across the ray, mostly up and down
    side = 0.05 * side / np.linalg.norm(side, axis=1, keepdims=True)
    q = pushed_along_the_ray(q_true, camera, stage, 0.1)
    for i in range(len(q)):  # then 5 cm across the ray
        T = forward_kinematics(q[i], base)
        T[:3, 3] += side[i]
        q[i] = ik_nearest(T, base, stage.scene.joint_space, q[i])
    miss = {}
    for label, masks in (("ray", None), ("surface", person)):
        fixed, moved = along_ray(q, depth, camera, stage, masks)
        miss[label] = np.median(np.linalg.norm(tcp_position(fixed, base, offset) - hand, axis=1))
        assert moved.mean() > 0.8
    assert miss["surface"] < 0.7 * miss["ray"], miss
    nobody = np.zeros_like(person)
    np.testing.assert_array_equal(along_ray(q, depth, camera, stage, nobody)[0], along_ray(q, depth, camera, stage)[0])


def test_holes_and_a_depth_of_something_else_leave_j_e_as_it_is(demo, stage):
    q_true, _, depth, camera = demo
    q = pushed_along_the_ray(q_true, camera, stage, 0.1)
    for frames in (np.full_like(depth, np.nan), depth + 1.0):  # no depth at all; a wall a metre behind the person
        fixed, moved = along_ray(q, frames, camera, stage)
        assert not moved.any() and np.array_equal(fixed, q)
    with pytest.raises(ValueError, match="3 depth frames for"):
        along_ray(q, depth[:3], camera, stage)
    assert DEPTH_SURFACE > 0


def test_convert_moves_the_joint_route_along_the_ray_to_a_users_depth(tmp_path, tiny_joint, tiny_depth_demos,
                                                                      stage):
    """convert.py --depth ARRAY with the joint route: each TCP lands at the depth given at its pixel (a plane 10 cm
    behind where J_E put it, so every frame has somewhere to go), and --depth none leaves J_E's reading alone."""
    seq = open_sequences(tiny_depth_demos, split="test", random_frames=False)
    assert len(seq) == 1
    name = seq[0].name

    def run(label, *extra):
        out = tmp_path / label
        assert convert.main(["--checkpoint", str(tiny_joint), "--input", str(tiny_depth_demos), "--split", "test",
                             "--out", str(out), "--videos=false", "--quiet", *extra]) == 0
        traj = json.loads((out / name / "trajectory.json").read_text())
        lo, hi = (np.asarray(traj["joints"][k], float) for k in ("normalisation_lower", "normalisation_upper"))
        return traj, lo + np.asarray(traj["raw_joints_norm"], float) * (hi - lo)

    plain, q = run("none", "--depth", "none")
    assert "depth" not in plain
    camera = calibration.from_manifest(tiny_depth_demos)
    own = camera.depth(tcp_position(q, stage.base_pose(), stage.tcp_offset))
    h, w = seq[0].frame(0).shape[:2]
    plane = np.broadcast_to((own + 0.1)[:, None, None], (len(q), h, w)).astype(np.float32)
    np.save(tmp_path / "plane.npy", plane)
    moved, q2 = run("plane", "--depth", str(tmp_path / "plane.npy"))
    assert moved["depth"]["used"] is True and moved["depth"]["frames_moved_along_ray"] > 0.9
    z = camera.depth(tcp_position(q2, stage.base_pose(), stage.tcp_offset))
    went = np.abs(z - own) > 0.05
    assert went.mean() > 0.9
    np.testing.assert_allclose(z[went], (own + 0.1 + DEPTH_SURFACE)[went], atol=2e-3)


def test_the_arms_tip_brings_a_hand_estimated_on_the_forearm_to_the_hand(demo, tiny_depth_demos):
    """A hand estimated 8 cm back along the forearm (the true elbow to the true hand: where MediaPipe's lands on the
    rendered person) and 3 cm sideways: the arm's tip in the demo's own depth and person masks
    (conversion.route.arm_tip) comes much nearer the hand; with nobody in the mask there is no tip."""
    from h2r.conversion.route import arm_tip
    from h2r.sim.skeleton import KEYPOINTS

    _, hand, depth, camera = demo
    seq = open_sequences(tiny_depth_demos, split="test", random_frames=False)[0]
    truth = load_truth(tiny_depth_demos, seq.name)
    person = fmt.unpack_masks(fmt.read_npz(sequence_dir(tiny_depth_demos, seq.name) / fmt.MASKS, "masks",
                                           ("bits", "shape")))
    calib = camera.for_image(depth.shape[2], depth.shape[1])
    elbow = truth["keypoints_3d"][:, KEYPOINTS.index("right_elbow")]
    axis = (hand - elbow) / np.linalg.norm(hand - elbow, axis=1, keepdims=True)
    guess = hand - 0.08 * axis + 0.03 * np.cross(axis, [0.0, 0.0, 1.0])
    before, after = [], []
    for i in range(len(hand)):
        tip = arm_tip(guess[i], elbow[i], depth[i], person[i], calib)
        assert tip is not None
        before.append(np.linalg.norm(guess[i] - hand[i]))
        after.append(np.linalg.norm(tip - hand[i]))
        assert arm_tip(guess[i], elbow[i], depth[i], np.zeros_like(person[i]), calib) is None
    assert np.median(after) < 0.6 * np.median(before), (np.median(before), np.median(after))
    assert arm_tip(hand[0], hand[0], depth[0], person[0], calib) is None  # a forearm of no length
