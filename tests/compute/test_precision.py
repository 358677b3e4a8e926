"""compute: the precision `auto` picks for the device, the warning for emulated bf16, and threads that fit."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from h2r.compute import precision
from h2r.compute.cpu import native_bf16_cpu
from h2r.translation.train_config import TrainConfig

from h2r import compute, typed_config

ROOT = Path(__file__).resolve().parents[2]
AVX2 = {"ONEDNN_MAX_CPU_ISA": "AVX2", "ATEN_CPU_CAPABILITY": "avx2"}


def _python(code: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, env={**os.environ, **env}, capture_output=True,
                          text=True, timeout=120)


def test_auto_follows_the_devices_own_report_and_explicit_settings_win():
    auto = precision.resolve("auto", "cpu")
    assert auto.bf16 == native_bf16_cpu() == auto.native
    assert auto.setting == "auto" and auto.device == "cpu"
    assert precision.resolve(None, "cpu").bf16 == auto.bf16
    for value in (False, "fp32", "false"):
        assert not precision.resolve(value, "cpu").bf16
    for value in (True, "bf16", "true"):
        assert precision.resolve(value, "cpu", warn=False).bf16
    with pytest.raises(ValueError, match="expected one of auto"):
        precision.resolve("half", "cpu")
    d = auto.to_dict()
    assert d["precision"] == auto.name and d["cpu"] == compute.cpu_name()


def test_autocast_computes_in_bf16_only_when_chosen():
    x, w = torch.randn(4, 4), torch.randn(4, 4)
    with precision.autocast(precision.resolve(False, "cpu")):
        assert (x @ w).dtype == torch.float32
    with precision.autocast(precision.resolve(True, "cpu", warn=False)):
        assert (x @ w).dtype == torch.bfloat16


def test_an_avx2_only_cpu_gets_fp32_and_an_explicit_bf16_warns_once():
    """ONEDNN_MAX_CPU_ISA=AVX2 gives this process the kernels of an AVX2-only CPU: no native bf16."""
    code = ("from compute import precision, cpu_name\n"
            "a = precision.resolve('auto', 'cpu')\n"
            "b = precision.resolve(True, 'cpu', 'runtime.bf16')\n"
            "precision.resolve(True, 'cpu', 'runtime.bf16')\n"
            "print(a.name, b.name, cpu_name())\n")
    r = _python(code, AVX2)
    assert r.returncode == 0, r.stderr
    auto, explicit, *cpu = r.stdout.split()
    assert (auto, explicit) == ("fp32", "bf16")
    assert "no bf16" in " ".join(cpu)
    assert r.stderr.count("warning:") == 1, r.stderr
    assert "runtime.bf16" in r.stderr and "emulated" in r.stderr


def test_an_avx512_core_without_bf16_units_gets_fp32_though_onednn_reports_bf16(monkeypatch):
    """oneDNN reports bf16 on any AVX512 core (Skylake, Cascade Lake), where it emulates it; auto asks the flags."""
    from h2r.compute import cpu

    monkeypatch.setattr(cpu, "onednn_bf16", lambda: True)
    monkeypatch.setattr(cpu.platform, "machine", lambda: "x86_64")
    for flags, native in (({"avx2", "avx512f", "avx512bw"}, False), ({"avx512f", "avx512_bf16"}, True),
                          ({"avx512f", "amx_bf16"}, True), (set(), True)):  # unreadable flags: oneDNN's word
        monkeypatch.setattr(cpu, "_flags", lambda flags=flags: flags)
        assert precision.resolve("auto", "cpu").bf16 is native, flags
    monkeypatch.setattr(cpu, "onednn_bf16", lambda: False)  # ONEDNN_MAX_CPU_ISA=AVX2 on a CPU with AMX
    assert not precision.resolve("auto", "cpu").bf16
    monkeypatch.setattr(cpu.platform, "machine", lambda: "aarch64")  # not x86: oneDNN's word
    monkeypatch.setattr(cpu, "onednn_bf16", lambda: True)
    monkeypatch.setattr(cpu, "_flags", lambda: {"fp", "asimd"})
    assert precision.resolve("auto", "cpu").bf16


def test_the_config_reads_auto_true_and_false_and_refuses_the_rest(tmp_path):
    assert TrainConfig().runtime.bf16 == "auto"
    for raw, want in (("auto", "auto"), ("true", True), ("false", False)):
        data = typed_config.apply_overrides({}, [f"--runtime.bf16={raw}"], TrainConfig)
        assert typed_config.from_dict(TrainConfig, data).runtime.bf16 == want
    with pytest.raises(typed_config.ConfigError, match="runtime.bf16"):
        typed_config.from_dict(TrainConfig, {"runtime": {"bf16": "half"}})


def test_channels_last_auto_is_nhwc_in_bf16_and_on_cuda_and_nchw_in_fp32_on_a_cpu():
    fp32, bf16 = precision.resolve("fp32", "cpu"), precision.resolve("bf16", "cpu", warn=False)
    cuda = precision.Precision(False, "fp32", "cuda", True)
    assert not precision.channels_last("auto", fp32) and not precision.channels_last(None, fp32)
    assert precision.channels_last("auto", bf16) and precision.channels_last("auto", cuda)
    assert precision.channels_last(True, fp32) and not precision.channels_last(False, bf16)
    with pytest.raises(ValueError, match="channels_last: expected auto, true or false"):
        precision.channels_last("nhwc", fp32)
    for raw, want in (("auto", "auto"), ("true", True), ("false", False)):
        data = typed_config.apply_overrides({}, [f"--runtime.channels_last={raw}"], TrainConfig)
        assert typed_config.from_dict(TrainConfig, data).runtime.channels_last == want


def test_every_shipped_config_leaves_precision_to_the_device():
    """A config that forces bf16 runs emulated, several times slower, on an AVX2-only CPU."""
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        cfg = typed_config.load(TrainConfig, path, [])
        assert cfg.runtime.bf16 == "auto", path


def test_threads_come_from_the_affinity_mask_and_h2r_threads(monkeypatch):
    assert compute.available_cores() == len(os.sched_getaffinity(0))
    before = torch.get_num_threads()
    try:
        monkeypatch.setenv("H2R_THREADS", "1")
        assert compute.configure() == 1 and torch.get_num_threads() == 1
        monkeypatch.setenv("H2R_THREADS", "many")
        with pytest.raises(ValueError, match="H2R_THREADS"):
            compute.configure()
        monkeypatch.delenv("H2R_THREADS")
        monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
        assert compute.configure() == compute.available_cores()
        assert compute.configure(3) == 3
        with pytest.raises(ValueError, match="threads"):
            compute.configure(-1)
    finally:
        torch.set_num_threads(before)


def test_a_training_run_records_what_it_computed_with(tmp_path, tiny_dataset):
    from h2r.translation import checkpoint as ckpt_io
    from h2r.translation.trainer import Trainer

    from tests.conftest import tiny_train_config

    cfg = tiny_train_config(tiny_dataset, mode="joint_decoder", runtime={"bf16": "auto"},
                            optim={"steps": 2, "decay_steps": 1})
    path = Trainer(cfg, tmp_path / "run").run()
    want = precision.resolve("auto", "cpu")
    runtime = json.loads((tmp_path / "run" / "runtime.json").read_text())
    assert runtime["precision"] == want.name and runtime["setting"] == "auto" and runtime["threads"] >= 1
    assert runtime["channels_last"] == precision.channels_last(cfg.runtime.channels_last, want)
    lines = [json.loads(ln) for ln in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert lines and all(ln["runtime/bf16"] == float(want.bf16) for ln in lines)
    assert (tmp_path / "run" / "config.yaml").read_text().startswith(f"# computed in {want.describe()}")
    assert ckpt_io.load(path)["runtime"]["precision"] == want.name
