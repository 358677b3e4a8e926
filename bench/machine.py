"""The machine a benchmark ran on, as every speed figure must name it: the CPU model and whether it has AMX-BF16
(bf16 autocast is about 2.5x fp32 with AMX, about 1.3x with AVX512-BF16 only)."""

from __future__ import annotations

from pathlib import Path


def cpu_name() -> str:
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        import platform

        return platform.processor() or platform.machine()
    model = next((ln.split(":", 1)[1].strip() for ln in info.splitlines() if ln.startswith("model name")), "unknown")
    kind = "AMX-BF16" if "amx_bf16" in info else ("AVX512-BF16, no AMX" if "avx512_bf16" in info else "no bf16 units")
    return f"{model} ({kind})"
