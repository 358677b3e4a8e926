"""Threads that fit the process: torch's (and OpenCV's) intra-op threads from the cores this process may use.

torch's default is every core of the machine, whatever the process's CPU affinity (taskset, a container's cpuset)
and whatever else runs: two processes that each take every core wait at each other's OpenMP barriers, which costs
far more than the cores they share. `configure()` takes, in this order: an explicit count (a config's
`runtime.threads`, a command's `--threads`), the H2R_THREADS environment variable (how `make demo` splits the cores
between a training and the renders beside it), OMP_NUM_THREADS (torch's own), and else the cores in
`os.sched_getaffinity`. Render workers take one thread each (`worker_init`): PyBullet's TinyRenderer is one thread.
"""

from __future__ import annotations

import os
import sys

import cv2


def available_cores() -> int:
    """The cores this process may run on (its affinity mask), not the machine's count."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def _env_count(name: str) -> int | None:
    raw = os.environ.get(name, "").strip()
    if not raw:
        return None
    try:
        n = int(raw)
    except ValueError:
        raise ValueError(f"{name}={raw!r}: expected a whole number of threads (1 or more)") from None
    if n < 1:
        raise ValueError(f"{name}={raw!r}: expected a whole number of threads (1 or more)")
    return n


def configure(requested: int = 0) -> int:
    """Set torch's and OpenCV's intra-op threads for this process; returns the count. `requested` > 0 wins; 0
    takes H2R_THREADS, then OMP_NUM_THREADS, then the cores of this process's affinity mask."""
    if requested < 0:
        raise ValueError(f"threads: expected 0 (the cores this process may use) or more, found {requested}")
    n = requested or _env_count("H2R_THREADS") or _env_count("OMP_NUM_THREADS") or available_cores()
    n = min(n, available_cores()) if not requested else n
    import torch  # torch is imported when a network runs: `python -m compute` answers without it

    if torch.get_num_threads() != n:
        torch.set_num_threads(n)
    try:

        cv2.setNumThreads(n)
    except ImportError:
        pass
    return n


def worker_init() -> None:
    """For a worker process of a pool that already uses every core between its workers: one thread each (torch's
    only where the worker has imported it; OMP_NUM_THREADS for whatever it imports later)."""
    os.environ["OMP_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    try:

        cv2.setNumThreads(1)
    except ImportError:
        pass
