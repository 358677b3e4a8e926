"""The CycleAutoencoder paper's evaluation protocol: accuracy, robustness and efficiency.

- Accuracy: random splits with 10, 15, 20, 25 and 30% of the pairs held out for testing.
- Robustness: the pairs sorted by how far the hand reaches from the torso; train on the near part, test on the
  far part, at the same percentages.
- Each (criterion, test size) is repeated `repeats` times (40 by default). The repeats of one setting train
  together as one batched model (translation/mlp.py stacks independent weights along a repeats axis), each with its
  own split (accuracy), initialisation and minibatch order.
- Error: RMSE over all joints of the mapped representation (unit vectors for the human, quaternions for the
  robot), mean and standard deviation over the repeats, for Human->Robot and Robot->Human (CycleAutoencoder and
  ReDa) and Human->Robot (Direct). The Human->Robot joint-angle RMSE in degrees is reported as well.
- Efficiency: training and validation (test) loss per epoch of each method, and the epoch at which each
  converges: the first epoch whose validation loss is within `converge_tol` (5%) of the run's best.

Training: Adam (lr 3e-3), minibatches of 64, 200 epochs, inputs as they are (they are already in [-1, 1]).
"""

from __future__ import annotations

import sys
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context

import numpy as np
import torch
from h2r.pose_mapping.models import MOTION_MODELS
from h2r.pose_mapping.pairs import PairedPoses, robot_angles
from h2r.robot.joint_space import wrap_angle
from tqdm import tqdm

TEST_FRACTIONS = (0.10, 0.15, 0.20, 0.25, 0.30)
CRITERIA = ("accuracy", "robustness")
METHODS = ("cycleae", "reda", "direct")
METHOD_NAMES = {"cycleae": "CycleAutoencoder", "reda": "ReDa", "direct": "Direct"}


@dataclass
class TrainSettings:
    epochs: int = 200
    lr: float = 3e-3
    batch: int = 64
    converge_tol: float = 0.05


class ProtocolError(ValueError):
    """A split or a setting that leaves nothing to train or test on."""


def splits(data: PairedPoses, criterion: str, test_fraction: float, repeats: int, seed: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """Train and test row indices [R, n_train], [R, n_test] for each repeat."""
    n = len(data)
    n_test = int(round(test_fraction * n))
    if n_test < 1 or n - n_test < 1:
        raise ProtocolError(f"a {test_fraction:.0%} test split of {n} pairs leaves {n - n_test} for training and "
                            f"{n_test} for testing; both need at least one pair")
    if criterion == "accuracy":
        rng = np.random.default_rng([seed, int(test_fraction * 1000)])
        perms = np.stack([rng.permutation(n) for _ in range(repeats)])
        return perms[:, n_test:], perms[:, :n_test]
    if criterion == "robustness":
        order = np.argsort(data.reach, kind="stable")  # near first
        return np.tile(order[: n - n_test], (repeats, 1)), np.tile(order[n - n_test:], (repeats, 1))
    raise ProtocolError(f"criterion must be one of {CRITERIA}, found '{criterion}'")


def _rmse(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return ((x - y) ** 2).mean(dim=(-2, -1)).sqrt()


def train_batched(method: str, a: np.ndarray, b: np.ndarray, train_idx: np.ndarray, test_idx: np.ndarray,
                  settings: TrainSettings, seed: int, progress: str | None = None) -> dict:
    """Train `repeats` independent models at once; returns curves [R, epochs] and test errors [R]. `progress`: a
    progress bar over the epochs with that description (stderr, with an ETA)."""
    torch.manual_seed(seed)
    R, n_train = train_idx.shape
    A, B = torch.as_tensor(a, dtype=torch.float32), torch.as_tensor(b, dtype=torch.float32)
    a_tr, b_tr = A[torch.as_tensor(train_idx)], B[torch.as_tensor(train_idx)]  # [R, n, F]
    a_te, b_te = A[torch.as_tensor(test_idx)], B[torch.as_tensor(test_idx)]
    model = MOTION_MODELS[method](a.shape[1], b.shape[1], repeats=R)
    opt = torch.optim.Adam(model.parameters(), lr=settings.lr, fused=True)  # one kernel for all tensors
    gen = torch.Generator().manual_seed(seed)
    train_curve, val_curve = np.zeros((R, settings.epochs)), np.zeros((R, settings.epochs))
    rows = torch.arange(R)[:, None]
    for epoch in tqdm(range(settings.epochs), desc=progress, unit="epoch", disable=progress is None,
                      file=sys.stderr):
        order = torch.argsort(torch.rand(R, n_train, generator=gen), dim=1)  # own minibatch order per repeat
        total, batches = torch.zeros(R), 0
        for start in range(0, n_train, settings.batch):
            idx = order[:, start:start + settings.batch]
            losses = model.losses(a_tr[rows, idx], b_tr[rows, idx])
            loss = sum(losses.values())  # [R]
            opt.zero_grad(set_to_none=True)
            loss.sum().backward()  # repeats are independent: the sum's gradient is each repeat's own
            opt.step()
            total += loss.detach()
            batches += 1
        train_curve[:, epoch] = (total / batches).numpy()
        with torch.no_grad():
            val_curve[:, epoch] = sum(model.losses(a_te, b_te).values()).numpy()
    with torch.no_grad():
        out = {"train_curve": train_curve, "val_curve": val_curve,
               "converged_epoch": convergence_epoch(val_curve, settings.converge_tol)}
        b_hat = model.a_to_b(a_te)
        out["rmse_h2r"] = _rmse(b_hat, b_te).numpy()
        ang = robot_angles(b_hat.numpy()) - robot_angles(b_te.numpy())
        ang = wrap_angle(ang)
        out["rmse_h2r_deg"] = np.degrees(np.sqrt((ang ** 2).mean(axis=(1, 2))))
        if hasattr(model, "b_to_a"):
            out["rmse_r2h"] = _rmse(model.b_to_a(b_te), a_te).numpy()
    out["model"] = model
    return out


def convergence_epoch(val_curve: np.ndarray, tol: float) -> np.ndarray:
    """Per repeat, the first epoch (1-based) whose validation loss is within tol of that repeat's best."""
    best = val_curve.min(axis=1, keepdims=True)
    return np.argmax(val_curve <= best * (1 + tol), axis=1) + 1


def _setting_seed(seed: int, criterion: str, method: str, fraction: float) -> int:
    return zlib.crc32(f"{seed}/{criterion}/{method}/{fraction:.3f}".encode())


def _run_setting(data: PairedPoses, criterion: str, fraction: float, method: str, repeats: int,
                 settings: TrainSettings, seed: int) -> dict:
    train_idx, test_idx = splits(data, criterion, fraction, repeats, seed)
    r = train_batched(method, data.human, data.robot, train_idx, test_idx, settings,
                      _setting_seed(seed, criterion, method, fraction))
    r.pop("model")
    return r


def _single_thread() -> None:
    torch.set_num_threads(1)


def run_protocol(data: PairedPoses, repeats: int = 40, settings: TrainSettings | None = None, seed: int = 0,
                 fractions=TEST_FRACTIONS, methods=METHODS, progress: bool = True, workers: int = 1) -> dict:
    """All methods x criteria x test sizes x repeats. Returns nested results (numpy arrays per repeat).

    With workers > 1 the settings run in that many spawned processes with one thread each: the batched models
    are small, so two single-threaded processes do about twice the work of one process with two threads.
    Every setting has its own seed, so the results do not depend on the number of workers."""

    settings = settings or TrainSettings()
    if repeats < 1:
        raise ProtocolError(f"--repeats must be at least 1, found {repeats}")
    for f in fractions:
        splits(data, "accuracy", f, 1, seed)  # fail before any training on a split that cannot work
    # The CycleAutoencoder settings cost most: start them first so that the workers finish together.
    jobs = sorted(((c, f, m) for c in CRITERIA for f in fractions for m in methods),
                  key=lambda job: job[2] != "cycleae")
    found: dict = {}
    bar = tqdm(total=len(jobs), desc=f"CycleAutoencoder protocol ({repeats} repeats each)", unit="setting",
               disable=not progress)
    if workers <= 1:
        for job in jobs:
            found[job] = _run_setting(data, *job, repeats, settings, seed)
            bar.update(1)
    else:

        with ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_single_thread) as pool:
            futures = {pool.submit(_run_setting, data, *job, repeats, settings, seed): job for job in jobs}
            for fut in as_completed(futures):
                found[futures[fut]] = fut.result()
                bar.update(1)
    bar.close()
    results: dict = {}
    for criterion in CRITERIA:  # a fixed order, whatever order the settings finished in
        for fraction in fractions:
            for method in methods:
                cell = results.setdefault(criterion, {}).setdefault(f"{round(fraction * 100)}", {})
                cell[method] = found[(criterion, fraction, method)]
    return results
