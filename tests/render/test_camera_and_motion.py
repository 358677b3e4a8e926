from pathlib import Path

import numpy as np
from h2r.datasets import format as fmt
from h2r.datasets.robot_frames import RobotFrames
from h2r.render.robot_dataset import episode_settings
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig
from h2r.sim.robot_scene import RobotScene
from h2r.typed_config import load

from tests.conftest import tiny_config


def test_recorded_camera_projects_the_flange_onto_the_robot_mask(tiny_dataset):
    ds = RobotFrames(tiny_dataset)
    hits = 0
    for i in range(len(ds)):
        K, E = ds_labels(tiny_dataset, i, "camera_intrinsics"), ds_labels(tiny_dataset, i, "camera_extrinsics")
        p = E @ np.r_[ds.labels["ee_position"][i], 1.0]
        u, v = (K @ p[:3])[:2] / p[2]
        assert p[2] > 0 and 0 <= u < 32 and 0 <= v < 32
        mask = ds[i]["mask"][0].numpy()
        r, c = int(v), int(u)
        hits += mask[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2].any()
    assert hits >= 0.9 * len(ds)


def ds_labels(root, i, key):
    shard = fmt.shard_name(i // 20)
    with np.load(root / fmt.SHARDS_DIR / shard / fmt.LABELS) as z:
        return z[key][i % 20]


def test_camera_project_matches_intrinsics_and_extrinsics():
    cam = Camera.from_config(RenderConfig().camera, 128)
    # The target is on the optical axis: it projects to the image centre.
    np.testing.assert_allclose(cam.project(np.array(cam.target)), [[64, 64]], atol=1e-6)
    assert cam.sees(cam.target) and not cam.sees(np.array(cam.eye) * 3 - 2 * np.array(cam.target))


def test_recorded_configurations_are_collision_free(tiny_dataset):
    ds = RobotFrames(tiny_dataset, load_masks=False)
    with RobotScene(tiny_config()) as scene:
        assert not any(scene.in_collision(q) for q in ds.labels["joints_rad"])
        # ... and the check is not vacuous: the arm folded down through the table collides.
        assert scene.in_collision(np.array([0.0, 0.0, 1.6, 0.0, 0.0, 0.0]))


def test_randomisation_changes_episodes_only_when_enabled():
    plain = RenderConfig()
    randomized = load(RenderConfig, Path(__file__).resolve().parents[2] / "configs/render/randomized.yaml")
    a, b = (episode_settings(plain, np.random.default_rng([0, e]), e) for e in (0, 1))
    assert a["camera"].eye == b["camera"].eye and a["table_color"] == b["table_color"]
    a, b = (episode_settings(randomized, np.random.default_rng([0, e]), e) for e in (0, 1))
    assert a["camera"].eye != b["camera"].eye and a["table_color"] != b["table_color"]
    assert a["light"].direction != b["light"].direction and a["env_setting"] != b["env_setting"]


def test_workspace_motion_keeps_the_tcp_over_the_table_pointing_down():
    """motion.space 'workspace': every frame (waypoints and the joint-space segments between them) in limits and
    collision-free, the TCP near the workspace box, the tool axis within the tilt of straight down."""
    from h2r.render.motion import random_trajectory
    from h2r.robot.kinematics import forward_kinematics
    from h2r.robot.ur_ik import tcp_position

    cfg = tiny_config()
    cfg.motion.space = "workspace"
    box = np.asarray(cfg.motion.workspace_box)
    with RobotScene(cfg) as scene:
        base, offset = scene.base_pose_matrix(), scene.spec.gripper_length
        q = np.concatenate([random_trajectory(scene.joint_space, 20, cfg.motion, np.random.default_rng(i),
                                              scene.in_collision, (base, offset)) for i in range(8)])
        assert scene.joint_space.within(q).all()
        assert not any(scene.in_collision(qi) for qi in q[::5])
    tcp = tcp_position(q, base, offset)
    assert (tcp > box[:, 0] - 0.1).all() and (tcp < box[:, 1] + 0.1).all()  # segments bow a little between waypoints
    down = -forward_kinematics(q, base)[:, :3, 2][:, 2]  # cos of the tool axis' angle from straight down
    assert np.degrees(np.arccos(np.clip(down, -1, 1))).max() < cfg.motion.max_tilt_deg + 15
    assert np.ptp(tcp[:, 0]) > 0.3 and np.ptp(tcp[:, 1]) > 0.5  # it does move across the table
