"""Landmarks to robot joints, checked against the synthetic ground truth; frames without a person; the estimators."""

import numpy as np
import pytest
from h2r.conversion.pose_route import PoseRoute
from h2r.datasets import camera_file as calibration
from h2r.datasets.human_demos import load_truth, read_manifest
from h2r.datasets.sequences import open_sequences
from h2r.pose.estimators import EstimatorError, Landmarks, SyntheticEstimator, _depth_above_stand, _mp_keypoints
from h2r.pose.mapping import CycleAEMapping, fill_missing, implausible_track, retarget
from h2r.pose_mapping.pairs import human_features
from h2r.robot.ur_ik import tcp_position
from h2r.sim.skeleton import KEYPOINTS
from h2r.sim.stage import RobotStage


@pytest.fixture(scope="module")
def demo(tiny_demos):
    name = read_manifest(tiny_demos)["demos"][0]["name"]
    return name, load_truth(tiny_demos, name)


@pytest.fixture(scope="module")
def stage(tiny_demos):
    from h2r.datasets import format as fmt
    from h2r.sim.config import RenderConfig

    from h2r import typed_config

    cfg = typed_config.from_dict(RenderConfig, fmt.read_json(tiny_demos / fmt.MANIFEST, "m")["config"])
    with RobotStage(cfg) as s:
        yield s


def truth_landmarks(truth) -> Landmarks:
    n = len(truth["hand_position"])
    return Landmarks(truth["keypoints_2d"].copy(), truth["keypoints_3d"].copy(), np.ones(n), np.ones(n, bool), "truth")


def test_retargeting_the_true_hand_gives_the_reference_robot(demo, stage):
    """The demos' reference robot is the closed-form IK of the hand: retargeting the true keypoints must give it."""
    _, truth = demo
    world, missing = fill_missing(truth_landmarks(truth), "demo")
    q, unreachable = retarget(world, stage)
    assert not missing.any() and not unreachable.any()
    # The keypoint is the body's hand after its own IK, within 0.1 mm of the path the reference followed.
    np.testing.assert_allclose(q, truth["robot_joints_rad"], atol=1e-3)
    tcp = tcp_position(q, stage.base_pose(), stage.tcp_offset)
    assert np.abs(tcp - truth["hand_position"]).max() < 1e-3


def test_a_hand_below_the_table_top_is_raised_to_the_block(stage):
    sc = stage.cfg.scene
    world = np.zeros((3, len(KEYPOINTS), 3))
    world[:, KEYPOINTS.index("right_hand")] = [[0.6, 0.0, 0.60], [0.6, 0.0, 0.70], [0.6, 0.0, 0.90]]
    q, unreachable = retarget(world, stage)
    z = tcp_position(q, stage.base_pose(), stage.tcp_offset)[:, 2]
    np.testing.assert_allclose(z, [sc.table_height + sc.block_size / 2] * 2 + [0.90], atol=1e-4)
    assert not unreachable.any()


def test_frames_without_a_person_are_interpolated_and_flagged(demo):
    _, truth = demo
    lm = truth_landmarks(truth)
    lm.found[[0, 3, 4]] = False
    lm.world[[0, 3, 4]] = np.nan
    world, missing = fill_missing(lm, "demo")
    assert missing.tolist()[:6] == [True, False, False, True, True, False]
    np.testing.assert_allclose(world[0], truth["keypoints_3d"][1])  # held at the start
    np.testing.assert_allclose(world[3], truth["keypoints_3d"][2] + (truth["keypoints_3d"][5] - truth[
        "keypoints_3d"][2]) / 3)
    lm.found[:] = False
    with pytest.raises(EstimatorError, match="found no person in any"):
        fill_missing(lm, "video.mp4")


def test_a_hand_that_leaps_away_and_back_is_set_aside(demo):
    _, truth = demo
    hand = truth["hand_position"]  # the demo's true hand at 15 fps: a track a hand can follow
    found = np.ones(len(hand), bool)
    found[[2, 9]] = False
    assert not implausible_track(hand, found, 15.0).any()
    leaped = hand.copy()
    leaped[20:26] += [0.0, 0.6, 0.0]  # six frames on the other arm, 60 cm away, then back
    leaped[9] += 5.0  # a frame the estimator missed is no frame of the track, wherever its point lies
    off = implausible_track(leaped, found, 15.0)
    assert np.flatnonzero(off).tolist() == list(range(20, 26))
    # after a gap of missed frames longer than the window, the track goes on from before the gap
    gap = found.copy()
    gap[30:52] = False
    assert np.flatnonzero(implausible_track(leaped, gap, 15.0)).tolist() == list(range(20, 26))
    # the same leap, slow enough for a hand (60 cm in 2 s), is the track
    slow = hand.copy()
    slow[:, 1] += np.clip((np.arange(len(hand)) - 20) / 30, 0, 1) * 0.6
    assert not implausible_track(slow, found, 15.0).any()


def test_the_cycleae_representation_and_its_checkpoint(demo, tmp_path):
    _, truth = demo
    feats, reach = human_features(truth["keypoints_3d"])
    assert feats.shape == (len(truth["keypoints_3d"]), 18)
    np.testing.assert_allclose(np.linalg.norm(feats.reshape(-1, 6, 3), axis=2), 1.0, atol=1e-9)
    cae = CycleAEMapping.train(pairs=60, epochs=3)
    q = cae.map(truth["keypoints_3d"])
    assert q.shape == (len(feats), 6) and np.isfinite(q).all()
    loaded = CycleAEMapping.load(cae.save(tmp_path / "cae.pt"))
    np.testing.assert_allclose(loaded.map(truth["keypoints_3d"]), q, atol=1e-6)


def test_mediapipe_landmarks_become_our_keypoints():
    img = np.arange(33 * 2, dtype=float).reshape(33, 2)
    world = np.zeros((33, 3))
    world[:, 2] = np.arange(33) / 100
    uv, dz = _mp_keypoints(img, world)
    k = {n: i for i, n in enumerate(KEYPOINTS)}
    np.testing.assert_allclose(uv[k["right_hand"]], img[[16, 18, 20]].mean(0))  # wrist, pinky, index
    np.testing.assert_allclose(uv[k["left_elbow"]], img[13])
    np.testing.assert_allclose(uv[k["head"]], img[[7, 8]].mean(0))
    np.testing.assert_allclose(dz[k["right_wrist"]], 0.16)


def test_the_depth_of_a_point_above_where_the_person_stands(tiny_demos):
    calib = calibration.from_manifest(tiny_demos)
    hips = np.array([*calib.stand_position, 0.95])
    depth = _depth_above_stand(calib, calib.project(hips))
    assert depth == pytest.approx(float(calib.depth(hips)), abs=1e-6)


def test_the_synthetic_estimator_reads_frames_and_refuses_another_camera(tiny_estimator, tiny_demos, tmp_path):
    est = SyntheticEstimator(tiny_estimator)
    seq = open_sequences(tiny_demos, split="test", random_frames=False)[0]
    calib = calibration.from_manifest(tiny_demos)
    lm = est.estimate(seq.frames(), calib)
    assert lm.uv.shape == (len(seq), len(KEYPOINTS), 2) and lm.world.shape == (len(seq), len(KEYPOINTS), 3)
    assert ((lm.score >= 0) & (lm.score <= 1)).all()
    assert np.isfinite(lm.uv[lm.found]).all() and np.isnan(lm.uv[~lm.found]).all()
    # A wider frame whose centred square is the original: the estimate is the same, 16 px to the right.
    wide = [np.pad(f, ((0, 0), (16, 16), (0, 0))) for f in seq.frames()]
    lm2 = est.estimate(wide, calib)
    np.testing.assert_array_equal(lm2.found, lm.found)
    np.testing.assert_allclose(lm2.uv[lm.found], lm.uv[lm.found] + [16, 0], atol=1e-4)
    np.testing.assert_allclose(lm2.world[lm.found], lm.world[lm.found], atol=1e-6)
    other = tmp_path / "cam.yaml"
    other.write_text("width: 64\nheight: 64\neye: [3, -1, 2]\ntarget: [0.4, 0.0, 1.0]\nfov_deg: 55\n")
    with pytest.raises(EstimatorError, match="another camera"):
        est.estimate(seq.frames(), calibration.from_file(other))


def test_the_route_gives_radians_and_its_flags(tiny_estimator, tiny_demos, stage):
    calib = calibration.from_manifest(tiny_demos)
    route = PoseRoute.build("synthetic", tiny_estimator, "retarget", None, calib, stage)
    seq = open_sequences(tiny_demos, split="test", random_frames=False)[0]
    res = route.joints(seq)
    assert res.radians.shape == (len(seq), 6) and len(res) == len(seq)
    assert set(res.flags) == {"no_person", "unreachable"}
    lo, hi = route.joint_limits
    np.testing.assert_allclose(lo + res.normalised(route.joint_limits) * (hi - lo), res.radians)
    assert route.identity()["mapping"] == "retarget"


def test_the_body_mapping_keeps_the_motions_shape_inside_the_workspace(tiny_demos):
    """The demonstrator's own keypoints through the body mapping: the hand's path, offset but not turned or
    scaled (it fits), inside the task workspace, its lowest reach on the grasp height over the table."""
    from h2r.datasets.format import dataset_scene
    from h2r.datasets.human_demos import load_truth, read_manifest
    from h2r.pose.mapping import body_targets, task_workspace

    cfg = dataset_scene(tiny_demos)[0]
    lo, hi = task_workspace(cfg.scene, cfg.motion)
    for entry in read_manifest(tiny_demos)["demos"]:
        truth = load_truth(tiny_demos, entry["name"])
        targets, clamped = body_targets(truth["keypoints_3d"], cfg.scene, cfg.motion)
        hand = truth["hand_position"]
        shape = np.linalg.norm((targets - targets.mean(0)) - (hand - hand.mean(0)), axis=1)
        # the person leans and turns into reaches and stands a little turned at rest: 5-9 cm here and on the
        # bench's sets; a frame turned with the trunk, or the chest-to-shoulders up, gave 20 cm and more
        assert np.median(shape) < 0.10, np.median(shape)
        assert np.all(targets >= lo - 1e-9) and np.all(targets <= hi + 1e-9)
        assert abs(np.percentile(targets[:, 2], 2) - lo[2]) < 0.01  # the lowest reaches at the grasp height
        assert clamped.mean() < 0.1
