"""Rendering in worker processes, each holding one scene (its own PyBullet DIRECT client) for its whole life.

TinyRenderer needs one DIRECT client per process, and building a scene (loading meshes) costs far more than a
frame, so each spawned worker builds its scene once, in the pool's initializer, and reuses it for every job.

Workers die with their parent: on Linux the kernel sends each one SIGKILL when the process that started the pool
ends (prctl PR_SET_PDEATHSIG), however it ends, so no shard is written for a run that is gone (its unfinished
temporary shards are cleaned up by the next run). Elsewhere, a worker checks that its parent is alive before
each job.
"""

from __future__ import annotations

import ctypes
import os
import resource
import signal
import sys
from collections.abc import Callable, Hashable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

from h2r.compute import worker_init

_SCENE = None
_PARENT = None
PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Ask the kernel for SIGKILL when the parent ends (Linux); exit now if it has already ended."""
    if sys.platform.startswith("linux"):

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _init(factory: Callable, cfg, parent: int) -> None:
    global _SCENE, _PARENT
    _PARENT = parent
    die_with_parent(parent)

    worker_init()  # one thread each: the pool's workers share the cores between them
    _SCENE = factory(cfg)


def _call(fn: Callable, args: tuple):
    if os.getppid() != _PARENT:
        os._exit(1)
    return fn(_SCENE, *args), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def in_workers(factory: Callable, cfg, fn: Callable, jobs: dict[Hashable, tuple], workers: int
               ) -> Iterator[tuple[Hashable, object, float]]:
    """Run `fn(scene, *args)` for each job in `workers` spawned processes, each with `scene = factory(cfg)`.

    Yields (job key, result, the worker's peak memory in MB) as jobs finish. `factory` and `fn` must be
    importable top-level callables (they are sent to the workers by name)."""
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_init,
                             initargs=(factory, cfg, os.getpid())) as pool:
        futures = {pool.submit(_call, fn, args): key for key, args in jobs.items()}
        for fut in as_completed(futures):
            result, peak_mb = fut.result()
            yield futures[fut], result, peak_mb
