"""Run one command and record how long it took: `make demo`'s stage times, beside its own log.

    python -m compute.clock --log runs/stage_times.jsonl --stage joint_run -- python train.py ...

Appends one JSON line per run ({"stage", "seconds", "exit", "cpu", "threads", "at"}) and exits with the command's own
status. `python plan.py` reads the file to say what this machine measured next to what it estimated.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from h2r import compute


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m compute.clock", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--log", type=Path, required=True, help="the JSON-lines file to append to")
    p.add_argument("--stage", required=True, help="the stage's name")
    p.add_argument("command", nargs=argparse.REMAINDER, help="-- then the command")
    args = p.parse_args(argv)
    cmd = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not cmd:
        p.error("give the command after --")
    t0 = time.time()
    code = subprocess.call(cmd)
    line = {"stage": args.stage, "seconds": round(time.time() - t0, 1), "exit": code, "cpu": compute.cpu_name(),
            "threads": os.environ.get("H2R_THREADS", ""), "at": round(t0, 1)}
    try:
        args.log.parent.mkdir(parents=True, exist_ok=True)
        with open(args.log, "a") as f:  # one short line in one write: lines from two lanes do not interleave
            f.write(json.dumps(line) + "\n")
    except OSError as exc:  # a timing that cannot be written never fails the stage it timed
        print(f"warning: {args.log}: the stage time was not recorded ({exc})", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
