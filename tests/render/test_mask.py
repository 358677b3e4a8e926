import numpy as np
import pybullet as p
from h2r.sim.camera import Camera
from h2r.sim.robot_scene import RobotScene
from h2r.sim.scene import Light

from tests.conftest import tiny_config


def test_mask_covers_the_robot_and_nothing_else():
    cfg = tiny_config(size=96)
    cam, light = Camera.from_config(cfg.camera, cfg.size), Light.from_config(cfg.light)
    rng = np.random.default_rng(5)
    for _ in range(3):
        with RobotScene(cfg) as scene:
            q = scene.joint_space.sample(rng)
            while scene.in_collision(q):
                q = scene.joint_space.sample(rng)
            scene.set_joints(q)
            with_robot, mask = scene.render(cam, light)
            # Hide the robot (fully transparent links are not drawn) and render the same scene again.
            for link in range(-1, p.getNumJoints(scene.robot, physicsClientId=scene.client)):
                p.changeVisualShape(scene.robot, link, rgbaColor=[0, 0, 0, 0], physicsClientId=scene.client)
            without, _ = scene.render(cam, light)
            changed = np.any(with_robot != without, axis=2)
            assert mask.sum() > 20
            assert not (changed & ~mask).any(), "pixels outside the mask changed when the robot was hidden"
            assert (changed & mask).sum() >= 0.95 * mask.sum(), "mask pixels that are not robot"


def test_written_masks_round_trip_and_match_the_robot(tiny_dataset):
    from h2r.datasets import format as fmt

    with np.load(tiny_dataset / "shards" / "shard_00000" / fmt.MASKS) as z:
        masks = fmt.unpack_masks(z)
    assert masks.shape == (20, 32, 32) and masks.dtype == bool
    assert masks.reshape(20, -1).any(axis=1).all()  # the robot is in view in every frame
    rng = np.random.default_rng(0)
    m = rng.random((3, 5, 13)) > 0.5
    assert (fmt.unpack_masks(fmt.pack_masks(m)) == m).all()
