"""The CPU, named as every speed figure must name it: its model and what bf16 kernels oneDNN runs on it."""

from __future__ import annotations

import functools
import os
import platform
from pathlib import Path


@functools.cache
def _cpuinfo() -> str:
    try:
        return Path("/proc/cpuinfo").read_text()
    except OSError:
        return ""


def _flags() -> set[str]:
    for ln in _cpuinfo().splitlines():
        if ln.startswith("flags"):
            return set(ln.split(":", 1)[1].split())
    return set()


BF16_UNITS = ("amx_bf16", "avx512_bf16")  # the x86 flags of bf16 arithmetic units


def onednn_bf16() -> bool:
    """oneDNN's own answer: does this process get bf16 kernels? It honours ONEDNN_MAX_CPU_ISA, so an AVX2
    restriction on a CPU with AMX answers False, as an AVX2-only CPU does. It also answers True on any AVX512 core
    (Skylake, Cascade Lake), where its bf16 is emulated and slower than fp32: `native_bf16_cpu` asks the flags too."""
    import torch  # torch is imported when a network runs: `python -m compute` answers without it

    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def native_bf16_cpu() -> bool:
    """Whether this process runs bf16 on bf16 units: oneDNN gives it bf16 kernels and, on an x86 CPU whose flags can
    be read, the CPU has AMX-BF16 or AVX512-BF16 (an AVX512 core without them emulates bf16: 2.4x slower than fp32
    per convolution on an Intel Xeon @ 2.00GHz, docs/results.md). Elsewhere oneDNN's report is the answer."""
    flags = _flags()
    x86 = platform.machine().lower() in ("x86_64", "amd64", "i686", "x86")
    if x86 and flags and not any(f in flags for f in BF16_UNITS):
        return False
    return onednn_bf16()


def has_avx512() -> bool:
    """Whether the CPU has AVX-512 (its `avx512f` flag), whatever oneDNN is told to use: a CPU with only AVX2 also
    has narrower, often slower cores than one restricted to AVX2 kernels (docs/results.md)."""
    return "avx512f" in _flags()


def cpu_kind() -> str:
    """'AMX-BF16', 'AVX512-BF16, no AMX' or 'no bf16 units', from the CPU's flags; where the flags have bf16 but
    oneDNN does not use it (ONEDNN_MAX_CPU_ISA), the restriction is named."""
    flags = _flags()
    kind = "AMX-BF16" if "amx_bf16" in flags else ("AVX512-BF16, no AMX" if "avx512_bf16" in flags else
                                                   "no bf16 units")
    if kind != "no bf16 units" and not onednn_bf16():
        isa = os.environ.get("ONEDNN_MAX_CPU_ISA", "?")
        kind = f"restricted to ONEDNN_MAX_CPU_ISA={isa}: no bf16 kernels"
    return kind


@functools.cache
def cpu_name() -> str:
    """'Intel(R) Xeon(R) Processor (AMX-BF16)', say."""
    model = next((ln.split(":", 1)[1].strip() for ln in _cpuinfo().splitlines() if ln.startswith("model name")),
                 None) or platform.processor() or platform.machine()
    return f"{model} ({cpu_kind()})"
