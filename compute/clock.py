"""Run one command and record how long it took: `make demo`'s stage times, beside its own log.

    python -m compute.clock --log runs/stage_times.jsonl --stage joint_run -- python train.py ...

Appends one JSON line per run ({"stage", "seconds", "exit", "cpu", "threads", "at"}) and exits with the command's own
status. `python plan.py` reads the file to say what this machine measured next to what it estimated. Where make demo's
plan (plan.json, beside the log) is there, a finished stage also prints what it took against the plan, and what is left
at the pace the stages since the plan ran at: the plan's start-up estimate corrected by what this machine did.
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
    if code == 0:
        line = pace(args.log, args.stage)
        if line:
            print(line, file=sys.stderr)
    return code


def pace(log: Path, stage: str, now: float | None = None) -> str | None:
    """The line a finished stage prints against the plan beside `log` (plan.json: plan.py --json): what it took and
    what the plan said, and what is left of make demo, the plan's whole scaled by the pace of the stages finished since
    the plan (their measured seconds over their estimated), less the time gone. None without a plan or a timing, or
    with a plan from long before (a stage made by hand after make demo)."""
    try:
        planned = json.loads((log.parent / "plan.json").read_text())
        said = {str(s["stage"]): float(s["seconds"]) for s in planned["stages"]}
        start, whole = float(planned["at"]), float(planned["seconds"])
        took = {}
        for ln in log.read_text().splitlines():
            rec = json.loads(ln)
            if rec.get("exit") == 0 and float(rec.get("at", 0.0)) >= start and said.get(rec["stage"], 0.0) > 0:
                took[str(rec["stage"])] = float(rec["seconds"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    gone = (time.time() if now is None else now) - start
    if stage not in took or gone > 3 * whole + 3600:  # a stage made long after make demo: that plan is not its own
        return None
    ratio = sum(took.values()) / sum(said[s] for s in took)
    left = max(0.0, whole * ratio - gone)
    return (f"[{stage}: {took[stage] / 60:.1f} min, the plan said {said[stage] / 60:.1f}; the stages so far at "
            f"{ratio:.2f}x the plan: about {left / 60:.0f} min left]")


if __name__ == "__main__":
    sys.exit(main())
