import pytest
import torch
from h2r.pose_mapping.models import CycleAutoencoder, Direct, ReDa, l1
from h2r.translation.mlp import StackedMLP, tapered_sizes, with_halfway_layers


def test_paper_layer_sizes():
    assert tapered_sizes(18, 10) == [18, 16, 14, 12, 10]
    assert tapered_sizes(40, 10) == [40, 32, 24, 16, 10]
    assert with_halfway_layers([18, 16, 14, 12, 10]) == [18, 17, 16, 15, 14, 13, 12, 11, 10]
    m = CycleAutoencoder(18, 40)
    assert m.E_A.sizes == [18, 16, 14, 12, 10] and m.D_B.sizes == [10, 16, 24, 32, 40]
    assert Direct(18, 40).D_B.sizes == [10, 13, 16, 20, 24, 28, 32, 36, 40]


def test_stacked_mlp_equals_independent_mlps():
    torch.manual_seed(0)
    stacked = StackedMLP([5, 4, 3], repeats=3)
    x = torch.randn(3, 7, 5)
    y = stacked(x)
    for r in range(3):
        single = StackedMLP([5, 4, 3], repeats=1)
        with torch.no_grad():
            for ls, l1_ in zip(stacked.layers, single.layers, strict=True):
                l1_.weight.copy_(ls.weight[r : r + 1])
                l1_.bias.copy_(ls.bias[r : r + 1])
        torch.testing.assert_close(single(x[r]), y[r])
    # Repeats start from different weights.
    assert not torch.allclose(stacked.layers[0].weight[0], stacked.layers[0].weight[1])
    with pytest.raises(ValueError, match="repeats == 1"):
        stacked(x[0])


def test_leaky_relu_between_layers_and_linear_output():
    m = StackedMLP([2, 2, 2])
    with torch.no_grad():
        for layer in m.layers:
            layer.weight.copy_(torch.eye(2).unsqueeze(0))
            layer.bias.zero_()
    x = torch.tensor([[-1.0, 2.0]])
    torch.testing.assert_close(m(x), torch.tensor([[-0.01, 2.0]]))  # one hidden activation, none at the output


def test_loss_dicts_have_the_papers_terms_and_known_values():
    a, b = torch.zeros(4, 18), torch.zeros(4, 40)
    assert set(CycleAutoencoder(18, 40).losses(a, b)) == {"L_AA", "L_BB", "L_AB", "L_BA", "L_ABA", "L_BAB"}
    assert set(ReDa(18, 40).losses(a, b)) == {"L_A", "L_B", "L_Z"}
    assert set(Direct(18, 40).losses(a, b)) == {"L_Direct"}
    assert l1(torch.ones(2, 3), torch.zeros(2, 3)).item() == 1.0
    assert l1(torch.ones(5, 2, 3), -torch.ones(5, 2, 3)).shape == (5,)
