from pathlib import Path

import numpy as np

from datasets import format as fmt
from datasets.robot_frames import RobotFrames
from render.camera import Camera
from render.config import RenderConfig
from render.robot_dataset import episode_settings
from render.robot_scene import RobotScene
from tests.conftest import tiny_config
from typed_config import load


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
