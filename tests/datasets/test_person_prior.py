"""datasets.person_prior: the person's static body and an arm drawn to a known point, on a real scene camera."""

import numpy as np
import pytest

from datasets.person_prior import PersonPrior, StickPerson, static_body
from render.camera import Camera
from render.config import RenderConfig


@pytest.fixture(scope="module")
def camera():
    return Camera.from_config(RenderConfig().camera, 128)


def test_static_body_is_what_stays_in_at_least_half_the_frames():
    sil = np.zeros((10, 8, 8), np.uint8)
    sil[:, 2:4, 2:4] = 255  # always there
    sil[:5, 6, 6] = 255  # half the frames
    sil[:4, 0, 0] = 255  # fewer
    body = static_body(sil)
    assert body[2:4, 2:4].all() and body[6, 6] and not body[0, 0] and body.sum() == 5


def test_the_drawn_arm_reaches_the_point_and_the_robot_is_erased(camera):
    rng = np.random.default_rng(0)
    size = 128
    body = np.zeros((size, size), bool)
    body[40:70, 30:40] = True
    robot = np.zeros((size, size), bool)
    robot[80:100, 90:110] = True
    sil = np.zeros((size, size, 3), np.uint8)
    sil[robot] = 255
    sil[5, 5] = 255  # something else in the scene (the block): kept
    prior = PersonPrior([body], camera, np.zeros(3))
    for hand in (np.array([0.7, -0.2, 0.85]), np.array([0.5, 0.3, 0.95])):
        out = prior.frame(sil, robot, hand, rng)
        assert out.shape == sil.shape and out.dtype == np.uint8 and (out[..., 0] == out[..., 2]).all()
        assert out[..., 0][body].all() and out[5, 5, 0] == 255
        u, v = (int(c) for c in camera.project(hand[None])[0])
        assert out[v, u, 0] == 255  # the hand is drawn where the robot's TCP is
        assert out[..., 0][robot].mean() < 0.5 * 255  # the robot is gone, but for the arm crossing it
    # The whole stick person, in place: a head and legs as well as the arm.
    person, hand = StickPerson(camera, np.zeros(3)), np.array([0.7, -0.2, 0.85])
    arm = person.draw(np.zeros((size, size), np.uint8), hand, np.random.default_rng(1), arm_only=True)
    whole = person.draw(np.zeros((size, size), np.uint8), hand, np.random.default_rng(1))
    assert (whole >= arm).all() and (whole > 0).sum() > 2 * (arm > 0).sum()
    with pytest.raises(ValueError, match="static body"):
        PersonPrior([], camera, np.zeros(3))
