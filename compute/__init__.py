"""Where the networks run: the CPU this is, the precision its device runs natively, and the threads a process may
use. Every command that trains or infers asks here (precision.py, threads.py), so that one machine gets one answer.

- `cpu_name()`: the CPU model and its bf16 kind, as every speed figure names it.
- `precision.resolve(setting, device)`: `auto` (the default everywhere) is bf16 autocast only where the device has
  native bf16 kernels (a CPU whose oneDNN reports bf16 support: AMX or AVX512-BF16; CUDA where
  `torch.cuda.is_bf16_supported()`), fp32 elsewhere. An explicit bf16 where it is emulated warns once.
- `threads.configure()`: torch's intra-op threads from the cores this process may use, shared between the
  processes that run at once.
"""

# Nothing here imports torch at import time (render workers import this and need no torch); the precision is
# `from compute import precision`.
from h2r.compute.cpu import cpu_kind, cpu_name
from h2r.compute.threads import available_cores, configure, worker_init

__all__ = ["available_cores", "configure", "cpu_kind", "cpu_name", "worker_init"]
