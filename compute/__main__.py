"""What this machine computes with.

    python -m compute              # the CPU, its cores, the threads a process gets, the precision `auto` picks

make demo's plan and its estimate on this CPU are `python plan.py` (at the top of the checkout: it times the
project's own networks, which this layer does not import).
"""

from __future__ import annotations

import argparse
import sys

from h2r.compute import precision

from h2r import compute


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m compute", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.parse_args(argv)
    prec = precision.resolve("auto", "cpu")
    print(f"{compute.cpu_name()}; {compute.available_cores()} cores for this process; threads "
          f"{compute.configure()}; {prec.describe()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
