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


def onednn_bf16() -> bool:
    """oneDNN's own answer: does this process get native bf16 kernels? It honours ONEDNN_MAX_CPU_ISA, so an AVX2
    restriction on a CPU with AMX answers False, as an AVX2-only CPU does."""
    import torch  # torch is imported when a network runs: `python -m compute` answers without it

    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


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
