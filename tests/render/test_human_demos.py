"""The synthetic demonstrator: ground truth, the reference robot translation, determinism, the reader."""

import filecmp

import numpy as np
import pytest
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import HumanDemos, load_truth, read_manifest, sequence_dir
from h2r.render.human_demos import PHASES, render_human_demos
from h2r.robot.ur_ik import tcp_position
from h2r.sim.robot_scene import RobotScene
from h2r.sim.skeleton import KEYPOINTS

from tests.conftest import tiny_human_config


def _demo_truths(root):
    manifest = read_manifest(root)
    return manifest, {d["name"]: load_truth(root, d["name"]) for d in manifest["demos"]}


def test_reference_gripper_is_at_the_hand(tiny_demos):
    manifest, truths = _demo_truths(tiny_demos)
    cfg = tiny_human_config()
    with RobotScene(cfg) as robot:
        base, offset = robot.base_pose_matrix(), robot.spec.gripper_length
    unreachable = 0
    for t in truths.values():
        ok = t["reachable"]
        # Forward kinematics (DH, independent of the IK) of the reference joints puts the TCP at the hand.
        err = np.linalg.norm(tcp_position(t["robot_joints_rad"], base, offset) - t["hand_position"], axis=1)
        assert err[ok].max() < 0.01
        assert ok.mean() > 0.9
        unreachable += int((~ok).sum())
    assert manifest["unreachable_frames"] == unreachable  # counted and reported, not skipped
    assert sum(d["unreachable_frames"] for d in manifest["demos"]) == unreachable


def test_reference_is_continuous_within_limits_and_clear_of_the_table(tiny_demos):
    _, truths = _demo_truths(tiny_demos)
    cfg = tiny_human_config()
    with RobotScene(cfg) as robot:
        for t in truths.values():
            q = t["robot_joints_rad"]
            assert np.abs(np.diff(q, axis=0)).max() <= cfg.human.max_reference_step
            assert robot.joint_space.within(q).all()
            assert np.allclose(t["robot_joints_norm"], robot.joint_space.normalize(q))
            assert not any(robot.in_collision(v) for v in q[t["reachable"]])


def test_hand_ik_and_block_follow_the_plan(tiny_demos):
    manifest, truths = _demo_truths(tiny_demos)
    for d in manifest["demos"]:
        t = truths[d["name"]]
        assert t["human_reach_error"].max() < 0.005  # the person's hand is where the plan puts it
        # Phases come in order, each present once as a contiguous run.
        runs = [int(v) for i, v in enumerate(t["phase"]) if i == 0 or v != t["phase"][i - 1]]
        assert runs == list(range(len(PHASES)))
        carry = t["phase"] == PHASES.index("carry")
        assert np.allclose(t["block_position"][carry], t["hand_position"][carry])
        assert np.allclose(t["block_position"][0, :2], d["block_start"])
        assert np.allclose(t["block_position"][-1, :2], d["goal"])
        assert np.linalg.norm(np.diff(t["block_position"], axis=0), axis=1).max() < 0.15  # never jumps


def test_keypoints_are_in_the_image_and_on_the_person(tiny_demos):
    manifest = read_manifest(tiny_demos)
    size = manifest["image_size"][0]
    assert manifest["keypoints"] == list(KEYPOINTS)
    always = [KEYPOINTS.index(k) for k in ("head", "torso", "right_shoulder", "right_elbow", "right_hand")]
    for d in manifest["demos"] + manifest["random"]:
        t = load_truth(tiny_demos, d["name"])
        kp = t["keypoints_2d"]
        assert ((kp >= 0) & (kp < size)).all()
        masks = fmt.unpack_masks(fmt.read_npz(sequence_dir(tiny_demos, d["name"]) / fmt.MASKS, "masks"))
        uv = np.floor(kp).astype(int)
        on = masks[np.arange(len(kp))[:, None], uv[..., 1], uv[..., 0]]
        near = t["keypoints_visible"]  # on the mask grown by one pixel
        assert near[:, always].all()
        assert near.mean() > 0.9 and on.mean() > 0.75


def test_same_seed_same_files_and_workers_do_not_matter(tiny_demos, tmp_path):
    cfg = tiny_human_config()
    render_human_demos(cfg, tmp_path / "again", demos=2, random_frames=6, seed=5, workers=2, progress=False)
    cmp = filecmp.dircmp(tiny_demos, tmp_path / "again")

    def differing(c):
        return c.diff_files + c.left_only + c.right_only + [f for s in c.subdirs.values() for f in differing(s)]

    assert differing(cmp) == []
    render_human_demos(cfg, tmp_path / "other", demos=1, random_frames=0, seed=6, workers=1, progress=False)
    a = (tiny_demos / fmt.DEMOS_DIR / "demo_00000" / fmt.RGB_DIR / fmt.frame_name(5)).read_bytes()
    b = (tmp_path / "other" / fmt.DEMOS_DIR / "demo_00000" / fmt.RGB_DIR / fmt.frame_name(5)).read_bytes()
    assert a != b


def test_reader_keeps_ground_truth_out_of_training(tiny_demos):
    manifest = read_manifest(tiny_demos)
    train = HumanDemos(tiny_demos, "train")
    assert len(train) == sum(d["frames"] for d in manifest["demos"] if d["split"] == "train")
    item = train[3]
    assert item["image"].shape == (3, 64, 64) and 0 <= item["image"].min() and item["image"].max() <= 1
    assert set(item) == {"image", "sequence", "frame"} and train._truth == {}
    pairs = HumanDemos(tiny_demos, "train", pairs=True)
    assert len(pairs) == len(train) - len(pairs.sequences)
    nxt = pairs[3]["next_image"]
    assert np.allclose(nxt.numpy(), train[4]["image"].numpy())
    evaluation = HumanDemos(tiny_demos, "all", with_truth=True)
    assert evaluation[0]["robot_joints"].shape == (6,) and "hand_position" in evaluation[0]
    assert len(HumanDemos(tiny_demos, "random")) == manifest["random_frames"] == 6
    with pytest.raises(ValueError, match="split must be one of"):
        HumanDemos(tiny_demos, "validation")


def test_split_is_by_demo(tiny_demos):
    from h2r.render.human_demos import split_of
    from h2r.sim.config import RenderConfig

    manifest = read_manifest(tiny_demos)  # the tiny set holds out every second demo
    assert manifest["splits"] == {"train": ["demo_00000"], "test": ["demo_00001"]}
    assert {d["name"]: d["split"] for d in manifest["demos"]} == {"demo_00000": "train", "demo_00001": "test"}
    default = [split_of(i, RenderConfig()) for i in range(20)]
    assert default.count("test") == 4 and default[4] == default[9] == "test"  # 20%, fixed by demo index


def test_the_person_frames_without_the_robot_body_are_those_with_it_moved_away():
    """DemoScene.show_robot(False) takes the robot's body out of the client (its mesh costs TinyRenderer time
    wherever it stands): the person's frames are the pixels of the robot moved out of view, and the robot loaded
    again renders and collides as the first one did."""
    import pybullet as p
    from h2r.render.human_demos import DemoScene, episode_settings
    from h2r.sim.human import random_appearance
    from h2r.sim.scene import render_image

    cfg = tiny_human_config()
    scene = DemoScene(cfg)
    try:
        rng = np.random.default_rng(3)
        settings = episode_settings(cfg, rng, 0)
        cam, light = settings["camera"], settings["light"]
        robot = scene.robot
        q = robot.joint_space.sample(rng)
        body = scene.person(random_appearance(rng, tuple(cfg.human.height_range), True))
        body.hide()
        first, first_mask = robot.render(cam, light)
        first_hits = robot.collisions(q, 0.5)
        body.show()
        pos, orn = p.getBasePositionAndOrientation(robot.robot, physicsClientId=scene.client)
        p.resetBasePositionAndOrientation(robot.robot, (pos[0], pos[1], pos[2] - 50), orn,
                                          physicsClientId=scene.client)
        scene.show_robot(False)  # the pedestal away as well; the robot's body out of the client
        assert robot.robot is None
        without, seg_without = render_image(scene.client, cam, light)
        scene.robot.load_robot()
        p.resetBasePositionAndOrientation(robot.robot, (pos[0], pos[1], pos[2] - 50), orn,
                                          physicsClientId=scene.client)
        moved, seg = render_image(scene.client, cam, light)
        assert (seg == body.body).sum() > 20
        assert (moved == without).all() and (seg == seg_without).all()
        scene.show_robot(False)
        scene.show_robot(True)
        robot.set_joints(np.zeros(len(q)))
        body.hide()
        again, again_mask = robot.render(cam, light)
        assert first_mask.sum() > 20
        assert (again == first).all() and (again_mask == first_mask).all()
        assert robot.collisions(q, 0.5) == first_hits
    finally:
        scene.close()
