"""translation.person_prior: the person's static body and an arm drawn to a known point, on a real scene camera."""

import numpy as np
import pytest
from h2r.sim.camera import Camera
from h2r.sim.config import RenderConfig
from h2r.translation.person_prior import PersonPrior, StickPerson, body_height, lean_in, static_body, twist_in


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


def test_body_height_is_read_from_the_static_bodys_top_row(camera):
    stand = np.zeros(3)
    for h in (1.62, 1.8):
        body = np.zeros((128, 128), bool)
        u, v = (int(round(c)) for c in camera.project((stand + [0, 0, h])[None])[0])
        body[v:v + 30, u - 3:u + 3] = True
        assert body_height(body, camera, stand) == pytest.approx(h, abs=0.03)


def test_the_trunk_leans_in_for_a_far_hand_and_not_for_a_near_one(camera):
    hip, shoulder = np.array([0, 0, 0.93]), np.array([0, -0.18, 1.41])
    assert np.allclose(lean_in(hip, shoulder, shoulder + [0.3, 0, -0.3], reach=0.6), np.eye(3))
    far = np.array([0.75, -0.18, 0.85])
    rot = lean_in(hip, shoulder, far, reach=0.6)
    leant = hip + rot @ (shoulder - hip)
    assert np.allclose(rot @ rot.T, np.eye(3)) and leant[0] > shoulder[0] + 0.1 and leant[2] < shoulder[2]
    assert np.linalg.norm(leant - far) <= 0.6 + 1e-9
    assert np.degrees(np.arccos(rot[2, 2])) <= 45 + 1e-6  # never more than LEAN_MAX, even out of reach
    assert np.degrees(np.arccos(lean_in(hip, shoulder, far + [2, 0, 0], 0.6)[2, 2])) == pytest.approx(45)
    assert np.degrees(np.arccos(lean_in(hip, shoulder, far, 0.6, most=np.radians(20))[2, 2])) == pytest.approx(20)


def test_the_leaning_prior_turns_the_upper_body_towards_a_far_hand(camera):
    size, stand = 128, np.zeros(3)
    top = camera.project((stand + [0, 0, 1.75])[None])[0]
    foot = camera.project(stand[None])[0]
    body = np.zeros((size, size), bool)
    u = int(round(top[0]))
    body[int(round(top[1])):int(round(foot[1])), u - 3:u + 3] = True  # a standing person, a column of pixels
    sil = np.zeros((size, size, 3), np.uint8)
    no_robot = np.zeros((size, size), bool)
    prior = PersonPrior([body], camera, stand, lean=True)
    assert prior.heights[0] == pytest.approx(1.75, abs=0.03)
    far, near = np.array([1.0, -0.2, 0.8]), np.array([0.35, -0.25, 1.1])
    out_far = prior.frame(sil, no_robot, far, np.random.default_rng(0))[..., 0] > 0
    out_near = prior.frame(sil, no_robot, near, np.random.default_rng(0))[..., 0] > 0
    for out, hand in ((out_far, far), (out_near, near)):
        hu, hv = (int(c) for c in camera.project(hand[None])[0])
        assert out[hv, hu]  # the hand is drawn where it was asked for
    head_row = int(round(top[1])) + 2
    assert out_near[head_row, u - 3:u + 3].all()  # near: the trunk stays upright
    assert not out_far[head_row, u - 3:u + 3].any()  # far: the head has left its upright place
    assert out_far[int(round(foot[1])) - 2, u - 3:u + 3].all()  # the legs stay


def test_the_drawn_hand_can_go_on_past_the_point(camera):
    person = StickPerson(camera, np.zeros(3))
    shoulder, elbow, hand = np.array([0, -0.2, 1.4]), np.array([0.3, -0.2, 1.1]), np.array([0.6, -0.2, 0.9])
    plain = person.draw_arm(np.zeros((128, 128), np.uint8), shoulder, hand, elbow, 40.0)
    longer = person.draw_arm(np.zeros((128, 128), np.uint8), shoulder, hand, elbow, 40.0, beyond=0.15)
    tip = hand + 0.15 * (hand - elbow) / np.linalg.norm(hand - elbow)
    u, v = (int(round(c)) for c in camera.project(tip[None])[0])
    assert longer[v, u] == 255 and plain[v, u] == 0 and (longer >= plain).all()


def test_the_trunk_twists_the_reaching_shoulder_towards_the_hand_by_at_most_its_cap():
    neck = np.array([0.0, 0.0, 1.43])
    right, left = neck + [0, -0.18, -0.02], neck + [0, 0.18, -0.02]
    ahead = np.array([0.7, -0.1, 0.8])
    for shoulder in (right, left):
        turned = twist_in(neck, shoulder, ahead, np.radians(30))
        assert turned[2] == pytest.approx(shoulder[2])  # about the vertical: the height stays
        assert np.linalg.norm((turned - neck)[:2]) == pytest.approx(0.18)  # and the shoulders' width
        assert np.linalg.norm(turned - ahead) < np.linalg.norm(shoulder - ahead)  # it comes forward
        s, t = (shoulder - neck)[:2], (turned - neck)[:2]
        assert np.degrees(np.arccos(s @ t / (s @ s))) == pytest.approx(30)  # by the cap: the hand is 90 deg away
    assert np.allclose(twist_in(neck, right, ahead, 0.0), right)
    beside = neck + [0.0, -0.6, -0.5]  # straight out to the shoulder's own side: nothing to turn
    assert np.allclose(twist_in(neck, right, beside, np.radians(30)), right)


def test_the_prior_knows_nothing_of_the_demonstrator_it_is_scored_on():
    """No circularity: the person prior draws generic figures from the robot's labels and the videos' own
    silhouettes; it imports neither the demonstrator's body model nor its appearance sampler (sim, render)."""
    import ast
    from pathlib import Path

    import h2r.translation.person_prior as prior
    tree = ast.parse(Path(prior.__file__).read_text())
    names = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert names and not {m for m in names if m.split(".")[0] in ("sim", "render")}, names
