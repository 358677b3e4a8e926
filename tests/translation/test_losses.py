"""The losses as pure functions: known values, the nearest-bank search, and where gradients go."""

import pytest
import torch
from h2r.translation import losses as L
from h2r.translation.image_pool import ImagePool


def test_gan_losses_known_values():
    logits = torch.full((2, 1, 4, 4), 0.5)
    assert float(L.gan_loss(logits, True, "lsgan")) == pytest.approx(0.25)
    assert float(L.gan_loss(logits, False, "lsgan")) == pytest.approx(0.25)
    zero = torch.zeros(1, 1, 2, 2)
    assert float(L.gan_loss(zero, True, "vanilla")) == pytest.approx(0.693147, abs=1e-6)
    with pytest.raises(ValueError, match="lsgan"):
        L.gan_loss(zero, True, "wgan")


def test_image_and_joint_distances():
    a, b = torch.zeros(1, 3, 2, 2), torch.full((1, 3, 2, 2), 0.5)
    assert float(L.image_l2(a, b)) == pytest.approx(0.25)
    assert float(L.reconstruction_loss(a, b)) == pytest.approx(0.5)
    z, w = torch.tensor([[0.0, 0.0]]), torch.tensor([[0.3, 0.4]])
    assert float(L.l_seq(z, w, squared=False)) == pytest.approx(0.5)
    assert float(L.l_seq(z, w, squared=True)) == pytest.approx(0.125)


def test_l_real_is_the_distance_to_the_nearest_bank_vector():
    g = torch.Generator().manual_seed(0)
    bank = torch.rand(5000, 6, generator=g)
    z = torch.rand(7, 6, generator=g, requires_grad=True)
    brute = torch.cdist(z.detach(), bank).min(1).values.mean()
    assert float(L.l_real(z, bank, squared=False).detach()) == pytest.approx(float(brute), rel=1e-5)
    # Chunked search over a large bank finds the same neighbours as one pass.
    big = torch.rand(120_000, 6, generator=g)
    assert torch.equal(L.nearest_in_bank(z, big, chunk=7_000), torch.cdist(z.detach(), big).argmin(1))
    # The gradient pulls each encoding straight at its nearest bank vector.
    L.l_real(z, bank, squared=True).backward()
    nearest = bank[torch.cdist(z.detach(), bank).argmin(1)]
    cos = torch.nn.functional.cosine_similarity(-z.grad, nearest - z.detach())
    assert (cos > 0.999).all()


def test_l_real_tolerance_is_a_hinge():
    bank = torch.tensor([[0.5, 0.5]])
    near = torch.tensor([[0.55, 0.5]], requires_grad=True)  # squared distance per joint 0.00125
    assert float(L.l_real(near, bank, squared=True, tolerance=0.002).detach()) == 0.0
    assert float(L.l_real(near, bank, squared=True, tolerance=0.001).detach()) == pytest.approx(0.00025, abs=1e-8)
    line = torch.tensor([[0.0, 0.0], [0.1, 0.0], [0.3, 0.0]])
    assert L.bank_spacing(line, squared=False) == pytest.approx(0.1)


def test_bank_resolution_ignores_neighbours_of_the_same_episode():
    # Two episodes, each a dense trajectory; 1.0 apart. Frame to frame they move 0.01; their spacing is 1.0.
    t = torch.linspace(0, 0.5, 51)
    bank = torch.cat([torch.stack([t, torch.zeros(51)], 1), torch.stack([t, torch.ones(51)], 1)])
    groups = torch.tensor([0] * 51 + [1] * 51)
    assert L.bank_spacing(bank, squared=False, groups=groups) == pytest.approx(1.0)
    assert L.bank_spacing(bank, squared=False) == pytest.approx(0.01, rel=1e-3)
    assert L.bank_step(bank, groups, squared=False) == pytest.approx(0.01, rel=1e-3)
    # L_seq as a hinge: a step within the tolerance is free, a longer one pays the excess.
    z, w = torch.tensor([[0.0, 0.0]]), torch.tensor([[0.03, 0.04]])
    assert float(L.l_seq(z, w, squared=False, tolerance=0.06)) == 0.0
    assert float(L.l_seq(z, w, squared=False, tolerance=0.02)) == pytest.approx(0.03)


def test_image_pool_mixes_old_images_and_resumes_exactly():
    pool = ImagePool(size=3, seed=1)
    first = [torch.full((1, 1, 2, 2), float(i)) for i in range(3)]
    for im in first:
        assert torch.equal(pool.query(im), im)  # filling up: images pass through
    state = pool.state_dict()
    later = [pool.query(torch.full((1, 1, 2, 2), 10.0 + i)) for i in range(20)]
    assert any(float(x.max()) < 10 for x in later)  # some old images come back
    assert any(float(x.max()) >= 10 for x in later)  # some new ones pass through
    again = ImagePool(size=0)
    again.load_state_dict(state)
    assert all(torch.equal(a, again.query(torch.full((1, 1, 2, 2), 10.0 + i))) for i, a in enumerate(later))


def test_diff_arm_weight_counts_the_arm_more():
    """loss.diff_arm_weight: a difference where the arm is (out of the empty scene) costs 1 + weight times one in
    the scene; weight 0 is the plain mean square."""
    from h2r.translation import losses as L

    bg = torch.zeros(1, 3, 4, 4)
    a, b = bg.clone(), bg.clone()
    a[..., 0, 0] = 0.5  # out of the scene in a: the arm
    b[..., 3, 3] = 0.05  # within the threshold of the scene in both: the scene
    plain = L.image_l2(a, b)
    assert float(L.arm_weighted_l2(a, b, bg, 0.0)) == pytest.approx(float(plain))
    weighted = L.arm_weighted_l2(a, b, bg, 9.0)
    assert float(weighted) == pytest.approx((3 * 10 * 0.25 + 3 * 0.0025) / 48)
