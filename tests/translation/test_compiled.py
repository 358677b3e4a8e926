"""runtime.compile: the fast step (the device's precision, channels-last, inductor) computes what the fp32 eager step
does."""

from __future__ import annotations

import pytest
import torch
from h2r.translation import checkpoint as ckpt_io
from h2r.translation import compiled
from h2r.translation.trainer import Trainer

from tests.conftest import tiny_train_config

# The device's fast step: bf16 where it is native. Where bf16 is emulated (an AVX2-only CPU, or this machine under
# ONEDNN_MAX_CPU_ISA=AVX2 ATEN_CPU_CAPABILITY=avx2) it is the compiled fp32 step: there inductor's bf16 code gave NaN
# losses, and no config asks for it (runtime.bf16: auto).
FAST = {"bf16": "auto", "channels_last": True, "compile": True}


def _config(mode, robot, human, decoder, **runtime):
    extra = {"model": {"joint_decoder": str(decoder)}} if mode == "joint" else {}
    # Hinges off and no image pools: every loss is live, and both runs see the same fakes.
    return tiny_train_config(robot, human, mode, runtime=runtime, optim={"steps": 4, "decay_steps": 2},
                             loss={"real_tolerance": 0.0, "seq_tolerance": 0.0, "pool_size": 0}, **extra)


def _grads(trainer: Trainer) -> dict[str, torch.Tensor]:
    return {k: torch.cat([p.grad.float().flatten() for p in net.parameters() if p.grad is not None])
            for k, net in trainer.model.nets.items() if any(p.grad is not None for p in net.parameters())}


@pytest.mark.skipif(bool(compiled.compiler_missing(torch.device("cpu"))), reason="no C++ compiler for inductor")
@pytest.mark.parametrize("mode", ["cyclegan", "joint_decoder", "joint"])
def test_fast_step_agrees_with_fp32_eager(mode, tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    """Same weights (same seed), same batch: one step's losses and every network's gradient agree within bf16
    tolerance. Then the compiled run goes on through the trainer (grids and monitoring run eagerly) and its
    checkpoint has the eager run's keys."""
    eager = Trainer(_config(mode, tiny_dataset, tiny_demos, tiny_decoder), tmp_path / "eager")
    fast = Trainer(_config(mode, tiny_dataset, tiny_demos, tiny_decoder, **FAST), tmp_path / "fast")
    assert fast.model.compiled and not eager.model.compiled
    for k, net in eager.model.nets.items():
        for (n, a), b in zip(net.state_dict().items(), fast.model.nets[k].state_dict().values(), strict=True):
            assert torch.equal(a, b), (k, n)
    batch = eager.data.batch(0)
    ref, got = eager.model.train_step(batch), fast.model.train_step(batch)
    assert set(ref) == set(got)
    for k in ref:
        assert got[k] == pytest.approx(ref[k], rel=0.05, abs=0.02), k
    g_ref, g_fast = _grads(eager), _grads(fast)
    assert set(g_ref) == set(g_fast) and g_ref
    for k in g_ref:
        cos = torch.nn.functional.cosine_similarity(g_ref[k], g_fast[k], dim=0)
        assert cos > 0.98, (k, float(cos))
        assert g_fast[k].norm() == pytest.approx(float(g_ref[k].norm()), rel=0.1), k
    fast.step = 1
    fast.model.end_step()
    path = fast.run()
    keys = {k: set(v) for k, v in ckpt_io.load(path)["networks"].items()}
    assert keys == {k: set(v.state_dict()) for k, v in eager.model.nets.items()}


def test_no_compiler_trains_eagerly_with_a_warning(monkeypatch, tmp_path, tiny_dataset, tiny_demos):
    monkeypatch.setenv("PATH", str(tmp_path))  # no g++, c++ or clang++ to be found
    monkeypatch.delenv("CXX", raising=False)
    cfg = tiny_train_config(tiny_dataset, tiny_demos, "cyclegan", runtime={"compile": True},
                            optim={"steps": 2, "decay_steps": 1})
    with pytest.warns(RuntimeWarning, match="no C\\+\\+ compiler.*runs eagerly"):
        trainer = Trainer(cfg, tmp_path / "run")
    assert not trainer.model.compiled
    assert ckpt_io.load(trainer.run())["step"] == 2
