"""What `make demo` will do on this machine, and about how long it will take; what is left when some is done.

    python plan.py [--runs runs] [--demos data/demo] [--judge-steps 3000] [--pose-steps 2000] [--pose-width 16]
        [--joint-run encoder]

`make demo` prints this first. Each stage's time is what it took in `make demo` on a reference machine of the same
precision (bf16 or fp32: their networks' speeds differ by more than a scale), times this CPU's speed against that
one's: a fixed training workload (one forward and backward pass of the joint run's generator G, one thread, in the
precision `auto` picks) for the training stages, a fixed scalar workload (plain Python arithmetic, as PyBullet's
TinyRenderer is scalar code) for the render stages, each the fast end of a 12 s window (`calibrate`). The two lanes
run at once, one core each (lane 1 starts with the frames every later stage reads; lane 2 with the pose estimator's
frames and its training, which read none of them), so the whole is the longer lane and the end. Finished stages
(their outputs exist) count nothing. It is an estimate: a machine's speed drifts by up to 2x over hours. `make demo`
records what each stage took in RUNS/stage_times.jsonl (compute/clock.py); this prints them beside the estimate when
they are there, and each finished stage prints the pace against this plan and what is left at that pace.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from h2r.compute import precision
from h2r.compute.cpu import has_avx512
from h2r.datasets.format import write_text_atomic
from h2r.translation.model_base import build_generator
from h2r.translation.train_config import TrainConfig

from h2r import compute, typed_config

ROOT = Path(__file__).resolve().parent  # the configs and .venv are the checkout's, wherever this runs from


@dataclass(frozen=True)
class Stage:
    name: str  # as make demo's clock records it
    # lane 1 (one core): frames (the robot frames, the demos and the judge's frames, which every other lane's stage
    # but the pose head reads), then joint; lane 2 (the other core, at once): pose_head (reads none of the frames),
    # then pose (once the frames are there too); then end, on both cores
    lane: str
    scale: str  # what its time scales with: "net" (the training workload) or "scalar" (the render workload)
    done: str  # the output that says it is finished: {runs}/... or {demos}/...
    what: str
    steps: str = ""  # for a training stage: where its steps come from (a config, or --judge-steps / --pose-steps)


# each part of a lane, and the lane it runs in
LANES = {"frames": "joint", "joint": "joint", "pose_head": "pose", "pose": "pose", "end": "end"}
JOINT_RUNS = ("encoder", "full")  # make demo's JOINT_RUN: J_E alone (model.encoder_alone), or the full joint run


def stages(joint_run: str = "encoder") -> tuple[Stage, ...]:
    """make demo's stages, in their lanes, for its JOINT_RUN: the frames (the robot's, the demos, the judge's) first
    in lane 1, J_D in lane 1 and the judge in lane 2; J_E alone takes a third of the full run's time, so the renderer
    stage follows it in lane 1, and goes to lane 2 beside the full run."""
    if joint_run not in JOINT_RUNS:
        raise ValueError(f"joint run: expected one of {', '.join(JOINT_RUNS)}, found {joint_run!r}")
    full = joint_run == "full"
    beside = "pose" if full else "joint"  # the renderer stage's lane
    joint = Stage("joint_run", "joint", "net", "{runs}/quick_joint/checkpoints/final.pt", "the joint run",
                  "configs/quick_joint.yaml") if full else \
        Stage("joint_encoder", "joint", "net", "{runs}/quick_joint/checkpoints/final.pt",
              "the joint run's J_E alone (model.encoder_alone)", "configs/quick_joint.yaml")
    renderer = Stage("renderer", beside, "net", "{runs}/quick_renderer_alone/checkpoints/final.pt",
                     "the renderer stage (G alone)", "configs/quick_renderer.yaml")
    judge = Stage("judge", "pose", "net", "{runs}/judge/judge.pt", "the judge", "judge")
    pose = (Stage("pose_frames", "pose_head", "scalar", "{demos}/pose_train/dataset.json",
                  "the pose estimator's frames (17,435)"),
            Stage("pose_estimator", "pose_head", "net", "{runs}/pose_estimator/estimator.pt", "the pose estimator",
                  "pose"),
            Stage("pose_convert", "pose", "net", "{runs}/converted_pose/index.json", "the test demos, pose route"))
    decoder = Stage("joint_decoder", "joint", "net", "{runs}/quick_joint_decoder/checkpoints/final.pt", "J_D",
                    "configs/quick_joint_decoder.yaml")
    # the join and the joint route's conversion read lane 1's trainings alone: with J_E alone they end lane 1, beside
    # the judge; with the full run the renderer stage is lane 2's, so they wait for both lanes
    after = "end" if full else "joint"
    route = (Stage("join", after, "net", "{runs}/quick_renderer/checkpoints/final.pt", "join (G into the joint run)"),
             Stage("joint_convert", after, "net", "{runs}/converted/index.json", "the test demos, joint route"))
    # in each lane's own order
    lanes = (decoder, joint, *pose, renderer, judge, *route) if full else \
        (joint, renderer, decoder, *route, *pose, judge)
    return (
        Stage("robot_frames", "frames", "scalar", "{demos}/robot/dataset.json", "the robot frames (1,200)"),
        Stage("human_frames", "frames", "scalar", "{demos}/human/dataset.json", "the human demos (20 + 500 frames)"),
        Stage("judge_frames", "frames", "scalar", "{demos}/judge/dataset.json", "the judge's frames (4,000)"),
        *lanes,
        Stage("report", "end", "net", "{runs}/report/index.html", "the report (every route, MediaPipe too)"),
    )


# What each stage took in make demo on a reference machine, in seconds (compute/clock.py's records), at the steps
# given, with the calibrations measured there the same hour (ms): per precision, as `auto` picks it.
DEMO_STEPS = {"configs/quick_joint_decoder.yaml": 2000, "configs/quick_joint.yaml": 2000,
              "configs/quick_renderer.yaml": 1500, "judge": 3000, "pose": 1500}  # every reference's steps
REFERENCE = {
    # make demo from a fresh clone of 3ace76a (docs/results.md), its clock's stage times; the calibration is the median
    # of six windows (`calibrate`) taken the same hour (28.9-41.4 ms, 18.9-33.4: the run's own start-up window read a
    # slow spell). It ran J_E alone: the full joint run is J_E alone's time times their ratio in one run on this
    # machine (87988ea's data, JOINT_RUN=full: 703.3 s against 229.4).
    "bf16": {
        "cpu": "AMD EPYC (AVX512-BF16, no AMX), 2 cores", "net_ms": 31.6, "scalar_ms": 20.2, "steps": DEMO_STEPS,
        "seconds": {"robot_frames": 17.9, "human_frames": 56.9, "joint_decoder": 148.4, "joint_encoder": 259.2,
                    "renderer": 402.7, "pose_frames": 380.3, "pose_estimator": 362.3, "pose_convert": 18.3,
                    "judge_frames": 47.3, "judge": 185.1, "join": 3.9, "joint_convert": 19.2, "report": 53.0,
                    "joint_run": round(259.2 * 703.3 / 229.4, 1)},
    },
    # make demo from a fresh clone of f79ed87 under the restriction (docs/results.md), its clock's stage times; the
    # calibration is the median of six windows under the restriction the hour the bf16 reference ran, on a machine at
    # that run's pace (its bf16 stages within 10% of the bf16 reference's: J_D 145.8 s against 148.4). It ran J_E
    # alone: the full joint run is 358ad51's restricted run (924.8 s at 42.3 ms, its own start-up calibration) scaled
    # by f79ed87's start-up calibration (61.3 ms).
    "fp32": {
        "cpu": "AMD EPYC under ONEDNN_MAX_CPU_ISA=AVX2 ATEN_CPU_CAPABILITY=avx2, 2 cores", "net_ms": 59.6,
        "scalar_ms": 20.3, "steps": DEMO_STEPS,
        "seconds": {"robot_frames": 19.0, "human_frames": 58.1, "joint_decoder": 214.5, "joint_encoder": 424.8,
                    "renderer": 752.4, "pose_frames": 349.8, "pose_estimator": 843.5, "pose_convert": 14.7,
                    "judge_frames": 45.0, "judge": 325.4, "join": 5.4, "joint_convert": 19.9, "report": 63.5,
                    "joint_run": round(924.8 * 61.3 / 42.3, 1)},
    },
    # make demo from a fresh clone of dd48200 on a CPU with AVX2 only (2026-12-25, 25:58), its clock's stage times and
    # its plan's own start-up calibration, given at the references' steps and sizes: J_E alone 408.0 s at 1,500
    # steps (x 2,000 / 1,500), the renderer stage 500.5 s at G 24 x 4 (/ renderer_size_factor(24, 4)), the estimator
    # 505.0 s at width 16 and 2,000 steps (/ pose_width_factor(16) x 1,500 / 2,000). It rendered the person's frames
    # with both of PERSON_FRAMES_SINCE_REFERENCES's changes in ("person_frames"). It ran J_E alone: the full joint run
    # is J_E alone's time times their ratio in the fp32 reference.
    "fp32, AVX2 CPU": {
        "cpu": "AMD EPYC with AVX2 only (no AVX-512), 2 cores", "net_ms": 78.0, "scalar_ms": 41.7,
        "steps": DEMO_STEPS, "person_frames": "dd48200: the reach and the robot's unload in",
        "seconds": {"robot_frames": 21.2, "human_frames": 61.1, "joint_decoder": 283.1, "joint_encoder": 544.0,
                    "judge_frames": 55.6, "judge": 465.9, "pose_frames": 368.2, "pose_estimator": 1247.7,
                    "pose_convert": 23.8, "renderer": 1051.4, "join": 5.0, "joint_convert": 26.2, "report": 60.9},
        "derived": {"joint_run": ("fp32", "joint_encoder")},
    },
}


CALIBRATION_SECONDS = 12.0  # the window both workloads share; the references were calibrated the same way
CALIBRATION_QUANTILE = 0.1


def calibrate(seconds: float = CALIBRATION_SECONDS) -> tuple[float, float, str, bool]:
    """This CPU's speed: the fast end (`CALIBRATION_QUANTILE`) of the times (ms) of one forward and backward pass of
    the joint run's generator G (configs/quick_joint.yaml: a ResNet generator at 64 px, batch 1) on one thread, in the
    precision `auto` picks here, and of a fixed plain-Python arithmetic loop (the speed of scalar code, as the
    renderer's), taken in turn (two passes, one loop) over `seconds`; that precision's description, and whether it is
    bf16.

    The fast end, over a long window: this machine's speed jumps between levels (the scalar loop at 20, 31 or 60 ms)
    for 5-30 s at a time, while make demo's stages, minutes each, keep a steady pace. A few passes at a process's
    start, or a median over 8 s, read a slow spell (51.6 ms where the stages then ran at 30) and told the whole
    50% long; the fast end reads the machine, not the moment (docs/results.md)."""
    import torch  # imported when the plan is made: `--help` needs none of it

    cfg = typed_config.load(TrainConfig, ROOT / "configs/quick_joint.yaml", [])
    prec = precision.resolve(cfg.runtime.bf16, "cpu")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        torch.manual_seed(0)
        fmt = torch.channels_last if precision.channels_last(cfg.runtime.channels_last, prec) else \
            torch.contiguous_format
        net = build_generator(cfg).to(memory_format=fmt)
        x = torch.randn(1, 3, cfg.data.crop_size, cfg.data.crop_size).contiguous(memory_format=fmt)

        def net_pass() -> float:
            t0 = time.perf_counter()
            with precision.autocast(prec):
                y = net(x)
            y.float().square().mean().backward()
            return time.perf_counter() - t0

        net_pass(), net_pass()  # the first two build oneDNN's kernels
        nets, scalars = [], []
        end = time.perf_counter() + seconds
        while time.perf_counter() < end or len(scalars) < 3:
            nets += [net_pass(), net_pass()]
            scalars.append(_scalar_loop())
    finally:
        torch.set_num_threads(before)
    return 1000 * _quantile(nets), 1000 * _quantile(scalars), prec.describe(), prec.bf16


def _quantile(times: list[float], q: float = CALIBRATION_QUANTILE) -> float:
    return sorted(times)[int(q * (len(times) - 1))]


def _scalar_loop() -> float:
    """Seconds of a fixed plain-Python arithmetic loop."""
    t0 = time.perf_counter()
    acc = 0.0
    for i in range(300_000):
        acc += (i * 1.000001) % 7.0
    return time.perf_counter() - t0


def _steps(source: str, judge_steps: int, pose_steps: int) -> int | None:
    if not source:
        return None
    if source == "judge":
        return judge_steps
    if source == "pose":
        return pose_steps
    return typed_config.load(TrainConfig, ROOT / source, []).optim.steps


def setup_seconds(now: float | None = None) -> float | None:
    """How long the set-up took when it has just been done (the .venv stamp written in the last 15 minutes, within
    half an hour of the venv's creation): from the venv's creation to the stamp. None when it was done earlier (make
    demo then spends nothing on it) or the stamp is an update's."""
    stamp, venv = ROOT / ".venv/.installed", ROOT / ".venv/pyvenv.cfg"
    if not (stamp.is_file() and venv.is_file()):
        return None
    now = time.time() if now is None else now
    made, done = venv.stat().st_mtime, stamp.stat().st_mtime
    # a stamp renewed long after the venv was made (pyproject.toml changed) is an update, not a fresh set-up
    if now - done > 900 or done - made > 1800:
        return None
    return max(0.0, done - made)


def reference_kind(bf16: bool) -> str:
    """The REFERENCE nearest this CPU: bf16 where `auto` picks it; in fp32, a CPU without AVX-512 its own (its cores
    are not an AVX-512 CPU's restricted to AVX2 kernels: the calibrations alone under-tell the difference)."""
    return "bf16" if bf16 else ("fp32" if has_avx512() else "fp32, AVX2 CPU")


def reference_seconds(kind: str, stage: str) -> float:
    """What `stage` took in the reference make demo of `kind`; for a stage that reference never ran, its `derived`
    time: a stage it ran, times the ratio of the two in the reference named there (the same precision)."""
    ref = REFERENCE[kind]
    if stage in ref["seconds"]:
        return ref["seconds"][stage]
    other, like = ref["derived"][stage]
    return ref["seconds"][like] * REFERENCE[other]["seconds"][stage] / REFERENCE[other]["seconds"][like]


# The pose estimator's stage against its network's width (its first stage's channels): (width / 32) to this power,
# fitted to bench/network_size.py's step times (widths 16 / 24 / 32: 0.31 / 0.60 / 1 of a step, AMD EPYC with
# AVX2 only, fp32, 1 thread; bench/results/estimator_size_avx2.json). Every reference ran at width 32.
POSE_WIDTH_EXPONENT = 1.72
REFERENCE_POSE_WIDTH = 32
POSE_WIDTH = 16  # make demo's POSE_WIDTH


def pose_width_factor(width: int) -> float:
    return (width / REFERENCE_POSE_WIDTH) ** POSE_WIDTH_EXPONENT


# The renderer stage against its G's size (model.g_ngf x model.g_blocks): (width / 32) to WIDTH_EXPONENT, times
# (BLOCKS_OFFSET + blocks) / (BLOCKS_OFFSET + 6), fitted to bench/network_size.py --net renderer's step times (32x3 /
# 24x6 / 24x4 / 16x6: 0.65 / 0.61 / 0.49 / 0.33 of 32x6's, AMD EPYC with AVX2 only, fp32, 1 thread;
# bench/results/renderer_size_avx2.json). Every reference ran G at 32x6.
RENDERER_WIDTH_EXPONENT = 1.66
RENDERER_BLOCKS_OFFSET = 2.6
REFERENCE_RENDERER_SIZE = (32, 6)


def renderer_size_factor(width: int, blocks: int) -> float:
    w, b = REFERENCE_RENDERER_SIZE
    return (width / w) ** RENDERER_WIDTH_EXPONENT * (RENDERER_BLOCKS_OFFSET + blocks) / (RENDERER_BLOCKS_OFFSET + b)


def renderer_size(config: str = "configs/quick_renderer.yaml") -> tuple[int, int]:
    """The renderer stage's G, width x blocks, as its config gives it."""
    return typed_config.load(TrainConfig, ROOT / config, []).model.g_size


# The person's frames cost less than when the references without "person_frames" rendered them, the same frames bit
# for bit: the demonstrator's reach written out (a50658d) and the robot's body out of the client for them (039bb1a,
# `RobotScene.unload_robot`). Each stage's command now over then: a tenth of make demo's sets (the estimator's 15
# demos + 800 frames; 4 demos + 100 frames with their reference renders), 19d62d2's code and the new alternately in
# one run, medians of three (46.5 / 35.8 s and 16.5 / 14.2 s; AMD EPYC with AVX2 only, 2026-12-25). Their start-up
# is in both, so a whole stage gains a little more.
PERSON_FRAMES_SINCE_REFERENCES = {"pose_frames": 0.77, "human_frames": 0.86}


def person_frames_factor(kind: str, stage: str) -> float:
    """What `stage` takes now against what it took in the reference of `kind` for the person's frames' renders."""
    return 1.0 if "person_frames" in REFERENCE[kind] else PERSON_FRAMES_SINCE_REFERENCES.get(stage, 1.0)


def estimate(net_ms: float, scalar_ms: float, kind: str, runs: Path, demos: Path, judge_steps: int,
             pose_steps: int, joint_run: str = "encoder", pose_width: int = REFERENCE_POSE_WIDTH) -> dict:
    """Each stage's estimated seconds here (0 where finished), the lanes' and the whole's (the longer lane + end),
    from the reference of this CPU kind (`reference_kind`), for make demo's JOINT_RUN and the estimator's
    POSE_WIDTH."""
    ref = REFERENCE[kind]
    rows = []
    for s in stages(joint_run):
        done = Path(s.done.format(runs=runs, demos=demos)).exists()
        speed = net_ms / ref["net_ms"] if s.scale == "net" else scalar_ms / ref["scalar_ms"]
        seconds = reference_seconds(kind, s.name) * speed
        steps = _steps(s.steps, judge_steps, pose_steps)
        if steps is not None:
            seconds *= steps / ref["steps"][s.steps]
        seconds *= person_frames_factor(kind, s.name)
        if s.name == "pose_estimator":
            seconds *= pose_width_factor(pose_width)
        if s.name == "renderer":
            seconds *= renderer_size_factor(*renderer_size(s.steps))
        rows.append({"stage": s.name, "lane": s.lane, "what": s.what, "steps": steps, "done": done,
                       "seconds": 0.0 if done else seconds})
    part = {lane: sum(x["seconds"] for x in rows if x["lane"] == lane) for lane in LANES}
    # lane 2 goes on past its head once lane 1's frames are there too
    lanes = {"joint": part["frames"] + part["joint"], "pose": max(part["frames"], part["pose_head"]) + part["pose"],
             "end": part["end"]}
    return {"reference": ref["cpu"], "stages": rows, "lanes": lanes,
            "seconds": max(lanes["joint"], lanes["pose"]) + lanes["end"]}


def measured(runs: Path) -> dict[str, float]:
    """The last time each stage took here (RUNS/stage_times.jsonl, make demo's clock), successful runs only."""
    path = runs / "stage_times.jsonl"
    out: dict[str, float] = {}
    if path.is_file():
        for ln in path.read_text().splitlines():
            try:
                rec = json.loads(ln)
                if rec.get("exit") == 0:
                    out[str(rec["stage"])] = float(rec["seconds"])
            except (ValueError, KeyError, TypeError):
                continue
    return out


def plan(runs: Path, demos: Path, judge_steps: int, pose_steps: int, joint_run: str = "encoder",
         pose_width: int = POSE_WIDTH) -> dict:
    net_ms, scalar_ms, prec, bf16 = calibrate()
    est = estimate(net_ms, scalar_ms, reference_kind(bf16), runs, demos, judge_steps, pose_steps, joint_run,
                   pose_width)
    before = measured(runs)
    err = sys.stderr
    print(f"make demo on {compute.cpu_name()}, {compute.available_cores()} cores; {prec}", file=err)
    titles = {"joint": "lane 1 (one core)", "pose": "lane 2 (the other core, at once)", "end": "then, both cores"}
    for lane in ("joint", "pose", "end"):
        print(f"  {titles[lane]}: about {est['lanes'][lane] / 60:.1f} min", file=err)
        for s in (x for x in est["stages"] if LANES[x["lane"]] == lane):
            steps = f" ({s['steps']:,} steps)" if s["steps"] else ""
            mark = "finished, kept" if s["done"] else f"{s['seconds'] / 60:5.1f} min"
            last = f"   (last time here: {before[s['stage']] / 60:.1f} min)" if s["stage"] in before else ""
            print(f"    {s['what']}{steps}: {mark}{last}", file=err)
    setup = setup_seconds()
    whole = est["seconds"] + (setup or 0.0)
    done = [s["stage"] for s in est["stages"] if s["done"]]
    left = "left" if done else "from nothing"
    print(f"  about {est['seconds'] / 60:.0f} min {left} on this CPU (the calibrations: {net_ms:.1f} ms training, "
          f"{scalar_ms:.0f} ms scalar, against make demo on {est['reference']})"
          + (f"; with the set-up just done ({setup / 60:.1f} min), about {whole / 60:.0f} min in all" if setup
             else ""), file=err)
    if done:
        print(f"  already finished, kept (delete {runs}/ to train again): {', '.join(done)}", file=err)
    return {**est, "net_ms": net_ms, "scalar_ms": scalar_ms, "precision": prec, "setup_seconds": setup,
            "whole_seconds": whole}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python plan.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=Path, default=Path("runs"), help="make demo's RUNS folder")
    p.add_argument("--demos", type=Path, default=Path("data/demo"), help="make demo's DEMO_DIR")
    p.add_argument("--judge-steps", type=int, default=3000, help="make demo's JUDGE_STEPS")
    p.add_argument("--pose-steps", type=int, default=2000, help="make demo's POSE_STEPS")
    p.add_argument("--pose-width", type=int, default=POSE_WIDTH, help="make demo's POSE_WIDTH")
    p.add_argument("--joint-run", choices=JOINT_RUNS, default="encoder",
                   help="make demo's JOINT_RUN: J_E alone (model.encoder_alone) or the full joint run")
    p.add_argument("--json", type=Path, help="also write the estimate here")
    args = p.parse_args(argv)
    for flag in ("judge_steps", "pose_steps", "pose_width"):
        if getattr(args, flag) < 1:
            p.error(f"--{flag.replace('_', '-')} must be 1 or more, found {getattr(args, flag)}")
    out = plan(args.runs, args.demos, args.judge_steps, args.pose_steps, args.joint_run, args.pose_width)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(args.json, json.dumps({**out, "at": time.time()}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
