"""The machine a benchmark ran on, as every speed figure must name it: the CPU model and its bf16 kind (compute/cpu.py,
which also names an ONEDNN_MAX_CPU_ISA restriction); and timing on it as ratios in one run (`interleaved`), since its
speed drifts by up to 2x over hours."""

import sys
import time
from collections.abc import Callable

from h2r.compute.cpu import cpu_name

__all__ = ["cpu_name", "interleaved"]


def interleaved(fns: dict[str, Callable[[], object]], steps: int, progress: bool = True) -> dict[str, float]:
    """Each function's median time over `steps` calls, the functions called in turn (the order reversed every
    round, after two warm-up rounds: oneDNN builds its kernels), so that a machine's drift falls on all alike."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    names, started = list(fns), time.perf_counter()
    for i in range(steps + 2):
        for k in (names if i % 2 == 0 else names[::-1]):
            t = time.perf_counter()
            fns[k]()
            if i >= 2:
                times[k].append(time.perf_counter() - t)
        if progress and i % 5 == 4:
            left = (time.perf_counter() - started) / (i + 1) * (steps + 1 - i)
            print(f"  round {i + 1}/{steps + 2} (ETA {left:.0f} s)", file=sys.stderr)
    return {k: sorted(v)[len(v) // 2] for k, v in times.items()}

