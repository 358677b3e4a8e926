"""The precision a network runs in: bf16 autocast where the device has native bf16 kernels, fp32 elsewhere.

A setting is `auto` (the default of every config and command), `true` / `bf16` or `false` / `fp32`. `auto` asks
the device: on a CPU, oneDNN's own report (it honours ONEDNN_MAX_CPU_ISA) where the CPU has bf16 units (AMX-BF16,
AVX512-BF16; oneDNN also reports bf16 on AVX512 cores without them, where it is emulated); on CUDA,
`torch.cuda.is_bf16_supported()`; fp32 on anything else. On a CPU without bf16 units, bf16 autocast is emulated and
several times slower than fp32 (docs/results.md has the figures), so an explicit `true` there warns once, naming the
CPU. Weights and optimiser state stay fp32 in every case: autocast changes the arithmetic, not what is stored.
"""

from __future__ import annotations

import contextlib
import sys
from dataclasses import dataclass

import torch
from h2r.compute.cpu import cpu_name, native_bf16_cpu

SETTINGS = ("auto", True, False, "bf16", "fp32")
_warned: set[str] = set()  # device types already warned about (once per process)


@dataclass(frozen=True)
class Precision:
    """What a run computes in, and why: `bf16` (autocast) or not, the `setting` it came from, and the device."""
    bf16: bool
    setting: str  # 'auto', 'bf16' or 'fp32', as asked
    device: str  # 'cpu', 'cuda', ...
    native: bool  # whether the device runs bf16 natively

    @property
    def name(self) -> str:
        return "bf16" if self.bf16 else "fp32"

    def describe(self) -> str:
        why = {("auto", True): "auto: native bf16 on this device", ("auto", False): "auto: no native bf16 here"}
        how = why.get((self.setting, self.native), f"asked for {self.setting}")
        where = cpu_name() if self.device == "cpu" else self.device
        return f"{'bf16 autocast' if self.bf16 else 'fp32'} ({how}; {where})"

    def to_dict(self) -> dict:
        return {"precision": self.name, "setting": self.setting, "native_bf16": self.native, "device": self.device,
                "cpu": cpu_name()}


def native_bf16(device: torch.device | str) -> bool:
    """Whether `device` runs bf16 arithmetic natively (not emulated)."""
    kind = torch.device(device).type
    if kind == "cpu":
        return native_bf16_cpu()
    if kind == "cuda":
        return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
    return False


def _setting(value) -> str:
    if value is True or value == "bf16" or value == "true":
        return "bf16"
    if value is False or value == "fp32" or value == "false":
        return "fp32"
    if value == "auto" or value is None:
        return "auto"
    raise ValueError(f"precision: expected one of auto, true (bf16), false (fp32), found {value!r}")


def resolve(value, device: torch.device | str, what: str = "this run", warn: bool = True) -> Precision:
    """The precision for `value` (`auto`, `true` / `bf16`, `false` / `fp32`; None is `auto`) on `device`. An explicit
    bf16 where the device emulates it warns once per process on stderr, naming the device and what it costs."""
    setting, kind = _setting(value), torch.device(device).type
    native = native_bf16(device)
    bf16 = native if setting == "auto" else setting == "bf16"
    if bf16 and not native and warn and kind not in _warned:
        _warned.add(kind)
        where = cpu_name() if kind == "cpu" else kind
        print(f"warning: {what} asks for bf16, which {where} has no native kernels for: bf16 autocast is emulated "
              "here and several times slower than fp32 (a 3x3 convolution 15-40x, a training step 2-10x; "
              "docs/results.md). Leave it at auto (runtime.bf16: auto, --precision auto) to run in fp32.",
              file=sys.stderr)
    return Precision(bf16, setting, kind, native)


def autocast(precision: Precision):
    """A block computing in `precision`."""
    if not precision.bf16:
        return contextlib.nullcontext()
    return torch.autocast(precision.device, dtype=torch.bfloat16)


def channels_last(value, precision: Precision) -> bool:
    """Whether the networks run channels-last (NHWC) for `value` (`auto`, true or false; None is `auto`) in
    `precision`. `auto`: in bf16 and on CUDA (a bf16 step 1.4x on AMX), not in fp32 on a CPU, where it costs the
    generators (the 64 px joint step 1.03-1.06x, the cyclegan step 1.02-1.10x, interleaved in one process on AMD EPYC
    with and without AVX-512 kernels; docs/results.md). J_D and the pose estimator gain from it in fp32 too (0.74-0.87x
    a step): their configs say true."""
    if value is True or value is False:
        return value
    if value not in ("auto", None):
        raise ValueError(f"channels_last: expected auto, true or false, found {value!r}")
    return precision.bf16 or precision.device != "cpu"
