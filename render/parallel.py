"""Rendering in worker processes, each holding one scene (its own PyBullet DIRECT client) for its whole life.

TinyRenderer needs one DIRECT client per process, and building a scene (loading meshes) costs far more than a
frame, so each spawned worker builds its scene once, in the pool's initializer, and reuses it for every job.
"""

from __future__ import annotations

import resource
from collections.abc import Callable, Hashable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

_SCENE = None


def _init(factory: Callable, cfg) -> None:
    global _SCENE
    _SCENE = factory(cfg)


def _call(fn: Callable, args: tuple):
    return fn(_SCENE, *args), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def in_workers(factory: Callable, cfg, fn: Callable, jobs: dict[Hashable, tuple], workers: int
               ) -> Iterator[tuple[Hashable, object, float]]:
    """Run `fn(scene, *args)` for each job in `workers` spawned processes, each with `scene = factory(cfg)`.

    Yields (job key, result, the worker's peak memory in MB) as jobs finish. `factory` and `fn` must be
    importable top-level callables (they are sent to the workers by name)."""
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=_init,
                             initargs=(factory, cfg)) as pool:
        futures = {pool.submit(_call, fn, args): key for key, args in jobs.items()}
        for fut in as_completed(futures):
            result, peak_mb = fut.result()
            yield futures[fut], result, peak_mb
