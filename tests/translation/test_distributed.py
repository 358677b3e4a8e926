"""Data-parallel training: two CPU processes (gloo) step together and hold identical weights."""

from __future__ import annotations

import os
import socket

import torch
import torch.multiprocessing as mp

from tests.conftest import tiny_train_config


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, world: int, port: int, robot: str, human: str, decoder: str, out: str) -> None:
    os.environ.update(RANK=str(rank), WORLD_SIZE=str(world), LOCAL_RANK=str(rank), MASTER_ADDR="127.0.0.1",
                      MASTER_PORT=str(port), H2R_CACHE=os.environ.get("H2R_CACHE", ""))
    torch.set_num_threads(1)
    from h2r.translation import distributed
    from h2r.translation.trainer import Trainer

    cfg = tiny_train_config(robot, human, "joint", model={"joint_decoder": decoder},
                            optim={"steps": 3, "decay_steps": 1})
    ctx = distributed.setup("cpu")
    losses = {}
    t = Trainer(cfg, out, ctx=ctx)
    t.run(on_step=lambda step, values: losses.__setitem__(step, values))
    torch.save({"nets": {k: v.state_dict() for k, v in t.model.nets.items()}, "losses": losses},
               f"{out}/rank{rank}.pt")
    distributed.shutdown()


def test_two_processes_keep_identical_replicas(tmp_path, tiny_dataset, tiny_demos, tiny_decoder):
    out = tmp_path / "ddp"
    out.mkdir()
    mp.spawn(_worker, args=(2, _free_port(), str(tiny_dataset), str(tiny_demos), str(tiny_decoder), str(out)),
             nprocs=2, join=True)
    a, b = (torch.load(out / f"rank{r}.pt", weights_only=True) for r in (0, 1))
    for net in a["nets"]:
        for k, v in a["nets"][net].items():
            assert torch.equal(v, b["nets"][net][k]), (net, k)
    assert a["losses"][1] != b["losses"][1]  # each rank trained on its own batches
    assert (out / "checkpoints" / "final.pt").is_file()
