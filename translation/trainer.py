"""The training loop behind `train.py`: build data and model from a config, step, log, checkpoint, resume.

Output folder layout (`--out DIR`):
    config.yaml          the full config of the run (changed-from-default keys marked in the console)
    checkpoints/         step_NNNNNNN.pt every `log.checkpoint_every` steps (the newest `log.keep_checkpoints`
                         kept) and final.pt; all written atomically
    metrics.jsonl        one line per logged step: mean losses over the window, learning rates
    loss_curves.png      those metrics, plotted at the end of the run
    samples/latest.png   the newest image grid (also in TensorBoard)
    tb/                  TensorBoard events: losses, learning rates, image grids
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
import torchvision
import yaml
from h2r.datasets import format as fmt
from h2r.translation import checkpoint as ckpt_io
from h2r.translation import distributed
from h2r.translation.curves import plot_metrics
from h2r.translation.model_base import TranslationModel
from h2r.translation.models import model_class
from h2r.translation.renderer_stage import check_renderer_of
from h2r.translation.train_config import TrainConfig
from h2r.translation.train_data import TrainingData
from tqdm import tqdm

from h2r import checkpoints as envelope
from h2r import compute, typed_config

StepCallback = Callable[[int, dict[str, float]], None]


def changed_keys(cfg: TrainConfig) -> list[str]:
    """Dotted keys whose value differs from the default, for the start-of-run summary."""
    ref = typed_config.to_dict(TrainConfig())
    ours = typed_config.to_dict(cfg)
    return [f"{s}.{k}" for s in ours for k in ours[s] if ours[s][k] != ref[s][k]]


def remove_leftovers(out: Path) -> None:
    """Temporary files of a run that was killed mid-write (a partial checkpoint, a sample grid): with the folder's
    lock held (train.py), no live run owns them."""
    for pattern in ("checkpoints/.*.pt.tmp-*", "samples/.latest.tmp-*.png", ".*.tmp-*"):
        for f in Path(out).glob(pattern):
            if f.is_file():
                f.unlink(missing_ok=True)


RUN_FILES = ("checkpoints", "tb", "samples", "metrics.jsonl", "loss_curves.png", "runtime.json", "config.yaml")


def clear_run(out: Path) -> None:
    """Remove what a training run writes into `out` (train.py --overwrite), and nothing else of the folder."""

    for name in RUN_FILES:
        path = Path(out) / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


def _load_or_explain(load, path, what: str) -> None:
    """Load a state dict; networks of other sizes are a CheckpointError naming the file, not a traceback."""
    try:
        load()
    except (RuntimeError, KeyError, ValueError) as exc:
        raise envelope.CheckpointError(f"{path}: cannot load {what} into this config's networks (another network "
                                      f"size or mode?): {envelope.reason(exc)}") from exc


class Trainer:
    def __init__(self, cfg: TrainConfig, out: str | Path, resume: str | Path | None = None,
                 ctx: distributed.Context | None = None):
        self.cfg, self.out = cfg, Path(out)
        self.ctx = ctx or distributed.setup(cfg.runtime.device)
        self.threads = compute.configure(cfg.runtime.threads) if self.ctx.device.type == "cpu" else None
        torch.manual_seed(cfg.runtime.seed)
        mode = cfg.model.mode
        resumed = ckpt_io.Checkpoint.read(resume) if resume else None
        if resumed is not None and resumed.mode != mode:
            raise envelope.CheckpointError(f"{resume}: a '{resumed.mode}' checkpoint cannot resume a '{mode}' run")
        # The renderer stage (model.renderer_of) starts from a joint run's networks, J_D among them.
        joint_run = ckpt_io.Checkpoint.read(cfg.model.renderer_of) if cfg.model.renderer_of else None
        if joint_run is not None:
            check_renderer_of(cfg, joint_run)
        # The renderer stage trained alone (model.renderer without renderer_of) reads no J_D: its G draws from the
        # arm sketch, and its J_E and J_D are the joint run's once `python -m translation join` has put G there. J_E
        # alone (model.encoder_alone) reads none either, and loads one only where model.joint_decoder names it.
        decoder = ckpt_io.Checkpoint.read(cfg.model.joint_decoder) \
            if mode == "joint" and not cfg.model.renderer and cfg.model.joint_decoder else None
        self.data = TrainingData(cfg, self.ctx.rank)
        names = self.data.joint_names
        for other, path in ((resumed, resume), (decoder, cfg.model.joint_decoder), (joint_run, cfg.model.renderer_of)):
            if other is not None and mode != "cyclegan":
                ckpt_io.check_joints(other, names, path, f"the robot dataset {cfg.data.robot}")
        if decoder is not None:
            ckpt_io.check_decoder(decoder, cfg.model.joint_decoder, cfg.data.crop_size,
                                  self.data.preprocess.to_dict().get("box"))
        extra = {"bank": self.data.bank, "bank_groups": self.data.bank_groups} if mode == "joint" else {}
        c = cfg.loss
        if ((mode == "joint" and (cfg.model.generator_composite or c.diff_arm_weight > 0))
                or (mode == "joint_decoder" and c.decoder_arm_weight > 0)):
            extra["background"] = self.data.robot_background  # the robot scene G's levers draw over and weigh against
        self.model: TranslationModel = model_class(cfg)(cfg, len(names), self.ctx.device, self.ctx.rank, **extra)
        if mode == "joint" and cfg.model.generator_condition == "sketch":
            self.model.set_sketch(*self.data.robot_geometry, self.data.joint_limits, self.data.preprocess)
        # What the run computes with, printed at its start and kept in config.yaml, runtime.json, every metrics line
        # and the checkpoint, so that a figure says what it was measured with.
        self.runtime = {**self.model.precision.to_dict(), "channels_last": self.model.channels_last,
                        "threads": self.threads, "world_size": self.ctx.world}
        if self.ctx.main:
            print(f"precision: {self.model.precision.describe()}; threads: {self.threads or 'n/a'}", file=sys.stderr)
        if decoder is not None:
            _load_or_explain(lambda: self.model.load_decoder(decoder["networks"]["J_D"]), cfg.model.joint_decoder,
                             "J_D")
        if joint_run is not None and resumed is None:
            self._start_from(joint_run)
        if self.ctx.world > 1:
            for net in self.model.nets.values():
                distributed.broadcast_parameters(net)
            self.model.grad_sync = distributed.average_gradients
        self.step = 0
        if resumed is not None:
            _load_or_explain(lambda: self.model.load_state_dict(resumed), resume, "the run")
            self.step = resumed.step
            if self.step > cfg.optim.steps:  # nothing left to train, and a final.pt at optim.steps never written
                raise envelope.CheckpointError(
                    f"{resume}: the run is at step {self.step}, past optim.steps={cfg.optim.steps}: a run cannot "
                    f"train backwards; give --optim.steps of at least {self.step}, or start a new run (--overwrite)")
            torch.set_rng_state(resumed["rng"]["torch"])
            if torch.cuda.is_available() and resumed["rng"].get("cuda"):
                torch.cuda.set_rng_state_all(resumed["rng"]["cuda"])
        self.ckpt_dir = self.out / "checkpoints"
        self.writer = None
        self._window: list[dict[str, float]] = list(resumed.get("log_window", [])) if resumed is not None else []
        if self.ctx.main:
            self.out.mkdir(parents=True, exist_ok=True)
            self.ckpt_dir.mkdir(exist_ok=True)
            remove_leftovers(self.out)
            fmt.write_text_atomic(self.out / "config.yaml", f"# computed in {self.model.precision.describe()}\n"
                                  + yaml.safe_dump(typed_config.to_dict(cfg), sort_keys=False))
            fmt.write_text_atomic(self.out / "runtime.json", json.dumps(self.runtime, indent=1) + "\n")
            self._trim_metrics()
            if cfg.log.tensorboard:
                # TensorBoard is slow to import, and optional (log.tensorboard)
                from torch.utils.tensorboard import SummaryWriter

                self.writer = SummaryWriter(str(self.out / "tb"), purge_step=self.step or None)
        self._monitored = self.model.monitor_data(self.data)
        self._preview = self.data.batch(2**40, size=min(4, max(1, len(self.data.robot_train))))

    def _start_from(self, joint_run: ckpt_io.Checkpoint) -> None:
        """The renderer stage's start: every network of the joint run, G too unless model.renderer_init: fresh."""
        fresh = self.cfg.model.renderer_init == "fresh"
        for name, net in self.model.nets.items():
            if not (fresh and name == "G"):
                _load_or_explain(lambda net=net, name=name: net.load_state_dict(joint_run.network(name)),
                                 self.cfg.model.renderer_of, f"the joint run's {name}")

    # -- checkpoints ----------------------------------------------------------------------------------------
    def payload(self) -> dict:
        d = self.data
        out = {"mode": self.cfg.model.mode, "step": self.step, "config": typed_config.to_dict(self.cfg),
               "world_size": self.ctx.world, "preprocess": d.preprocess.to_dict(),
               "rng": {"torch": torch.get_rng_state(),
                       "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else []},
               "log_window": list(self._window), "runtime": self.runtime, "untrained": self.model.untrained(),
               **self.model.state_dict()}
        if d.robot is not None:
            lower, upper = d.joint_limits
            out["robot"] = d.robot.manifest.get("robot", "")
            out["joints"] = {"names": d.joint_names, "lower": lower, "upper": upper}
            out["joint_bank"] = d.bank
            out["render_config"] = d.robot.manifest.get("config")  # the scene the robot frames were rendered in
        if d.silhouette is not None:  # what J_E reads: silhouettes against this empty scene
            out["encoder_input"] = {"kind": "silhouette", "threshold": d.silhouette.threshold,
                                    "background": torch.from_numpy(d.silhouette.background.copy())}
            if d.silhouette.depth_range is not None:  # and their depth, normalised over this range (metres)
                out["encoder_input"]["depth_range"] = [float(v) for v in d.silhouette.depth_range]
        return out

    def save(self, path: Path) -> Path:
        return ckpt_io.save(path, self.payload())

    # -- logging --------------------------------------------------------------------------------------------
    def _trim_metrics(self) -> None:
        """On resume, drop logged lines past the resumed step so that the file matches one uninterrupted run. A
        torn line (the run was killed, or the disk filled, mid-write) is dropped too."""
        path = self.out / "metrics.jsonl"
        if path.is_file():
            keep = []
            for ln in path.read_text().splitlines():
                try:
                    step = json.loads(ln)["step"] if ln.strip() else None
                except (ValueError, KeyError, TypeError):
                    continue
                if step is not None and step <= self.step:
                    keep.append(ln)
            fmt.write_text_atomic(path, "".join(ln + "\n" for ln in keep))

    def _log(self, window: list[dict[str, float]], timing: dict[str, float] | None = None) -> dict[str, float]:
        means = {k: float(np.mean([w[k] for w in window if k in w])) for k in window[-1]}
        rates = self.model.learning_rates()
        line = {"step": self.step, **{f"loss/{k}": v for k, v in means.items()}, **{f"lr/{k}": v for k, v in
                                                                                    rates.items()}, **(timing or {}),
                "runtime/bf16": float(self.model.precision.bf16)}
        due = self.step % self.cfg.log.val_every == 0 or self.step == self.cfg.optim.steps
        if self._monitored is not None and due:  # the mode's own held-out figures
            with self.model.eager():
                line.update(self.model.monitor(self._monitored))
        with open(self.out / "metrics.jsonl", "a") as f:
            f.write(json.dumps(line) + "\n")
        if self.writer is not None:
            for k, v in line.items():
                if k != "step":
                    self.writer.add_scalar(k, v, self.step)
        return means

    def _images(self) -> None:
        self.model.nets.eval()  # no batch-norm statistics updated by a picture: the run stays exactly resumable
        with self.model.eager():
            vis = self.model.visuals(self._preview)
        self.model.nets.train()
        n = next(iter(vis.values())).shape[0]
        tiles = torch.stack([vis[k][i].cpu() for i in range(n) for k in vis])
        grid = torchvision.utils.make_grid((tiles + 1) / 2, nrow=len(vis), padding=2, pad_value=1.0)
        if self.writer is not None:
            self.writer.add_image(" | ".join(vis), grid, self.step)
        samples = self.out / "samples"
        samples.mkdir(exist_ok=True)
        tmp = samples / f".latest.tmp-{id(self)}.png"
        torchvision.utils.save_image(grid, tmp)
        tmp.replace(samples / "latest.png")

    # -- the loop -------------------------------------------------------------------------------------------
    def run(self, until: int | None = None, on_step: StepCallback | None = None, progress: bool | None = None) -> Path:
        """Train to `until` (default: optim.steps); returns the path of the last checkpoint written."""
        cfg, log = self.cfg, self.cfg.log
        until = cfg.optim.steps if until is None else min(until, cfg.optim.steps)
        show = (log.progress if progress is None else progress) and self.ctx.main
        bar = None
        if show:
            desc = "renderer" if cfg.model.renderer else cfg.model.mode
            bar = tqdm(total=until, initial=self.step, desc=desc, unit="step", dynamic_ncols=True, file=sys.stderr)
        window = self._window  # restored on resume: the first line after it averages the same steps as unbroken
        last, saved_at = None, -1
        started, started_at = time.perf_counter(), self.step
        step_times: list[float] = []
        while self.step < until:
            t0 = time.perf_counter()
            batch = self.data.batch(self.step)
            self.model.nets.train()
            losses = self.model.train_step(batch)
            self.model.end_step()
            step_times.append(time.perf_counter() - t0)
            bad = [k for k, v in losses.items() if not math.isfinite(v)]
            if bad:
                raise FloatingPointError(f"step {self.step}: loss {bad} is not finite; the last good checkpoint is in "
                                         f"{self.ckpt_dir}")
            self.step += 1
            window.append(losses)
            if on_step is not None:
                on_step(self.step, losses)
            if self.ctx.main:
                if self.step % log.every == 0 or self.step == until:
                    # Seconds per step over the window; the process's first window includes compilation (when
                    # runtime.compile) and is logged apart as time/first_step_s.
                    timing = {"time/step_s": float(np.median(step_times))}
                    if len(step_times) == len(window) and self.step - len(window) == started_at:
                        timing["time/first_step_s"] = step_times[0]
                    means = self._log(window, timing)
                    window, step_times = [], []
                    if bar is not None:
                        bar.set_postfix({k: f"{v:.3g}" for k, v in list(means.items())[:5]}, refresh=False)
                if self.step % log.image_every == 0 or self.step == until:
                    self._images()
                if self.step % log.checkpoint_every == 0:
                    self._window = window
                    last = self.save(envelope.step_path(self.ckpt_dir, self.step))
                    saved_at = self.step
                    envelope.prune(self.ckpt_dir, log.keep_checkpoints)
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        self._window = window
        if self.ctx.main:
            if self.step == cfg.optim.steps:
                last = self.save(self.ckpt_dir / "final.pt")

                plot_metrics(self.out / "metrics.jsonl", self.out / "loss_curves.png", cfg.model.mode)
            elif saved_at != self.step:  # stopped early (`until`): keep where it stopped
                last = self.save(envelope.step_path(self.ckpt_dir, self.step))
            if self.writer is not None:
                self.writer.flush()
        distributed.barrier()
        self.elapsed = time.perf_counter() - started
        return last if last is not None else self.ckpt_dir / "final.pt"

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
