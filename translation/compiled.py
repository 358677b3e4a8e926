"""`runtime.compile`: torch.compile (TorchInductor) for the training networks, with eager as the fallback.

Each network is compiled in place (`nn.Module.compile`), so its parameters, state-dict keys and checkpoints are
those of the eager network; a compiled run resumes an eager one and the other way round. Only the training step
runs compiled: image grids, held-out monitoring and conversion run the same modules eagerly (`eager()`), so
that they compile nothing for shapes and grad modes they use a few times.

Inductor writes C++ on the CPU (Triton on CUDA) and needs a compiler; without one (`compiler_missing`), or when
a graph fails to compile (dynamo's `suppress_errors`), the networks run eagerly with a warning. Compiled graphs
are kept in inductor's FX graph cache (`TORCHINDUCTOR_CACHE_DIR`, default under /tmp): a second run of the same
config on the same machine loads them in seconds instead of compiling for a minute.
"""

from __future__ import annotations

import os
import shutil
import sys
import warnings

import torch
from torch import nn


def compiler_missing(device: torch.device) -> str:
    """Why inductor cannot build kernels for `device` here, or '' when it can."""
    if device.type == "cuda":
        try:
            import triton  # noqa: F401
        except ImportError:
            return "Triton is not installed"
        return ""
    names = [os.environ.get("CXX", ""), "g++", "c++", "clang++"]
    if not any(n and shutil.which(n) for n in names):
        return "no C++ compiler (g++, c++ or clang++, or $CXX) on PATH"
    return ""


def compile_networks(nets: nn.ModuleDict, device: torch.device) -> bool:
    """Compile every network of `nets` in place; False (and a warning) when this machine cannot."""
    why = compiler_missing(device)
    if why:
        warnings.warn(f"runtime.compile: {why}; training runs eagerly", RuntimeWarning, stacklevel=2)
        return False
    # A graph inductor cannot compile runs eagerly (dynamo logs why) instead of stopping the run.
    torch._dynamo.config.suppress_errors = True
    # G and F are called on several inputs per step and J_E on two frames: allow a graph per call site's shape
    # and grad mode without hitting dynamo's default limit of 8.
    torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit, 16)
    for net in nets.values():
        net.compile()
    # Compilation happens lazily in the first steps, with no progress of its own: say so before the bar stalls.
    print(f"runtime.compile: the first steps compile {len(nets)} networks (inductor): about a minute on a 2-core CPU "
          "(68 s for configs/quick_joint.yaml on one AVX2 thread), once per process", file=sys.stderr)
    return True


def eager():
    """Run compiled networks eagerly inside this block (grids, monitoring: a few calls that need no kernels)."""
    return torch.compiler.set_stance("force_eager")
