"""The machine a benchmark ran on, as every speed figure must name it: the CPU model and its bf16 kind (compute/cpu.py,
which also names an ONEDNN_MAX_CPU_ISA restriction)."""

from h2r.compute.cpu import cpu_name

__all__ = ["cpu_name"]
