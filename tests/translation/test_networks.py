"""The CycleGAN networks match the reference implementation's sizes; the joint branch has the right ranges."""

import pytest
import torch
from h2r.translation.discriminator import PatchDiscriminator, receptive_field
from h2r.translation.generator import ResnetGenerator
from h2r.translation.joint_branch import JointDecoder, JointEncoder, levels


def count(net):
    return sum(p.numel() for p in net.parameters())


def test_reference_sizes():
    # The reference prints "[Network G_A] Total number of parameters : 11.378 M" and "[Network D_A] ... 2.765 M"
    # for resnet_9blocks / basic (n_layers 3) with ngf = ndf = 64 and instance norm.
    assert count(ResnetGenerator()) == 11_378_179
    assert count(PatchDiscriminator()) == 2_764_737
    assert receptive_field(3) == 70


def test_shapes_and_ranges():
    g = ResnetGenerator(ngf=8, n_blocks=2)
    x = torch.rand(2, 3, 64, 64) * 2 - 1
    y = g(x)
    assert y.shape == x.shape and y.abs().max() <= 1
    d = PatchDiscriminator(ndf=8)
    assert d(x).shape == (2, 1, 6, 6)  # 64 px: 32, 16, 8 (stride 2), then 7, 6 (stride 1)
    enc, dec = JointEncoder(6, 64, ngf=8), JointDecoder(6, 64, ngf=8)
    z = enc(x)
    assert z.shape == (2, 6) and (z > 0).all() and (z < 1).all()
    img = dec(z)
    assert img.shape == (2, 3, 64, 64) and img.abs().max() <= 1


def test_joint_branch_rejects_sizes_it_cannot_reach():
    assert levels(128) == 5
    with pytest.raises(ValueError, match="4 \\* 2\\^k"):
        JointEncoder(6, 100)


def test_init_is_the_reference_normal():
    g = ResnetGenerator(ngf=16, n_blocks=2)
    w = torch.cat([m.weight.detach().flatten() for m in g.modules() if isinstance(m, torch.nn.Conv2d)])
    assert abs(float(w.std()) - 0.02) < 0.002 and abs(float(w.mean())) < 0.002
