"""plan.py, make demo's plan and estimate, and compute/clock.py, its stage clock."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest
from h2r.compute import clock, precision

import plan
from h2r import compute

ROOT = Path(__file__).resolve().parents[1]


def finish(stage: plan.Stage, runs: Path, demos: Path) -> None:
    path = Path(stage.done.format(runs=runs, demos=demos))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("")


@pytest.mark.parametrize("joint_run", plan.JOINT_RUNS)
@pytest.mark.parametrize("kind", list(plan.REFERENCE))
def test_the_estimate_is_the_longer_lane_and_the_end_scaled_by_this_cpus_speed(tmp_path, kind, joint_run):
    ref, stages = plan.REFERENCE[kind], plan.stages(joint_run)
    secs = {s.name: plan.reference_seconds(kind, s.name) for s in stages}  # every stage has its reference time
    secs["renderer"] *= plan.renderer_size_factor(*plan.renderer_size())  # make demo's G, against the references'
    for name, factor in plan.PERSON_FRAMES_SINCE_REFERENCES.items():  # the person's frames, cheaper since then
        assert 0.5 < factor < 1
        secs[name] *= plan.person_frames_factor(kind, name)  # in the references rendered before
        assert plan.person_frames_factor(kind, name) == (1.0 if "person_frames" in ref else factor)
    runs, demos = tmp_path / "runs", tmp_path / "demos"
    steps = ref["steps"]

    def est(net_ms=ref["net_ms"], judge=steps["judge"]):
        return plan.estimate(net_ms, ref["scalar_ms"], kind, runs, demos, judge, steps["pose"], joint_run)

    same = est()
    lane = {k: sum(secs[s.name] * plan._steps(s.steps, steps["judge"], steps["pose"]) / steps[s.steps]
                   if s.steps else secs[s.name] for s in stages if s.lane == k) for k in plan.LANES}
    # lane 1 renders the frames, then trains; lane 2 goes past its head (the estimator's frames and training) once
    # those frames are there too
    assert lane["frames"] == pytest.approx(secs["robot_frames"] + secs["human_frames"] + secs["judge_frames"])
    want = max(lane["frames"] + lane["joint"], max(lane["frames"], lane["pose_head"]) + lane["pose"]) + lane["end"]
    assert same["seconds"] == pytest.approx(want)
    # a CPU twice as slow at the networks: the training stages take twice as long, the renders as long
    by, base = ({s["stage"]: s["seconds"] for s in e["stages"]} for e in (est(net_ms=2 * ref["net_ms"]), same))
    joint = "joint_run" if joint_run == "full" else "joint_encoder"
    assert by[joint] == pytest.approx(2 * base[joint]) and by["pose_frames"] == base["pose_frames"]
    # twice the judge's steps: twice its time
    assert {s["stage"]: s["seconds"] for s in est(judge=2 * steps["judge"])["stages"]}["judge"] == \
        pytest.approx(2 * base["judge"])
    # an estimator of half the references' width: its stage alone shrinks, by the measured factor
    half = {s["stage"]: s["seconds"] for s in plan.estimate(ref["net_ms"], ref["scalar_ms"], kind, runs, demos,
                                                            steps["judge"], steps["pose"], joint_run, 16)["stages"]}
    assert 0.2 < plan.pose_width_factor(16) < 0.5
    assert half["pose_estimator"] == pytest.approx(plan.pose_width_factor(16) * base["pose_estimator"])
    assert all(half[k] == pytest.approx(v) for k, v in base.items() if k != "pose_estimator")
    # what is left: finished stages count nothing, and the whole shrinks with them
    left = same["seconds"]
    for stage in stages:
        finish(stage, runs, demos)
        now = est()
        assert {s["stage"]: s for s in now["stages"]}[stage.name]["done"] and now["seconds"] <= left
        left = now["seconds"]
    assert left == 0


def test_j_e_alone_takes_a_share_of_the_full_run_and_moves_the_renderer_stage():
    for kind in plan.REFERENCE:
        share = plan.reference_seconds(kind, "joint_encoder") / plan.reference_seconds(kind, "joint_run")
        assert 0.1 < share < 0.6, kind
    lanes = {run: {s.name: s.lane for s in plan.stages(run)} for run in plan.JOINT_RUNS}
    assert lanes["encoder"]["renderer"] == "joint" and lanes["full"]["renderer"] == "pose"
    assert all(lanes[run]["judge"] == "pose" and lanes[run]["joint_decoder"] == "joint" for run in plan.JOINT_RUNS)
    # the join and the joint route's conversion read lane 1's trainings alone: they end lane 1 where the renderer
    # stage is lane 1's, and wait for both lanes where it is lane 2's
    assert lanes["encoder"]["join"] == lanes["encoder"]["joint_convert"] == "joint"
    assert lanes["full"]["join"] == lanes["full"]["joint_convert"] == "end"
    assert {k for run in plan.JOINT_RUNS for k, v in lanes[run].items() if v == "end"} == \
        {"join", "joint_convert", "report"}
    for run in plan.JOINT_RUNS:  # what reads none of the frames starts at once beside them
        assert {k for k, v in lanes[run].items() if v == "pose_head"} == {"pose_frames", "pose_estimator"}
        assert {k for k, v in lanes[run].items() if v == "frames"} == {"robot_frames", "human_frames", "judge_frames"}
    with pytest.raises(ValueError, match="expected one of encoder, full"):
        plan.stages("half")


def test_the_renderer_stage_scales_with_its_gs_size(tmp_path, monkeypatch):
    """The references ran G at 32x6; a smaller G (model.g_ngf, model.g_blocks) shrinks that stage alone, by the
    measured factor; make demo's config is read for its size."""
    assert plan.renderer_size_factor(*plan.REFERENCE_RENDERER_SIZE) == pytest.approx(1.0)
    assert 0.25 < plan.renderer_size_factor(16, 6) < plan.renderer_size_factor(24, 4) < plan.renderer_size_factor(
        32, 3) < 1
    kind = "fp32, AVX2 CPU"
    ref = plan.REFERENCE[kind]

    def est():
        return {s["stage"]: s["seconds"] for s in plan.estimate(ref["net_ms"], ref["scalar_ms"], kind, tmp_path,
                                                                 tmp_path, 3000, 2000)["stages"]}
    monkeypatch.setattr(plan, "renderer_size", lambda config: plan.REFERENCE_RENDERER_SIZE)
    full = est()
    monkeypatch.setattr(plan, "renderer_size", lambda config: (16, 6))
    small = est()
    assert small["renderer"] == pytest.approx(plan.renderer_size_factor(16, 6) * full["renderer"])
    assert all(small[k] == pytest.approx(v) for k, v in full.items() if k != "renderer")
    monkeypatch.undo()
    assert plan.renderer_size("configs/quick_joint.yaml") == (32, 6)  # the joint run's own G: ngf x n_blocks


def test_the_reference_is_the_nearest_cpu_kind(monkeypatch):
    monkeypatch.setattr(plan, "has_avx512", lambda: True)
    assert plan.reference_kind(True) == "bf16" and plan.reference_kind(False) == "fp32"
    monkeypatch.setattr(plan, "has_avx512", lambda: False)  # a CPU with AVX2 only: its own reference in fp32
    assert plan.reference_kind(False) == "fp32, AVX2 CPU" and plan.reference_kind(True) == "bf16"


def test_make_demos_plan_names_the_cpu_the_precision_the_lanes_and_what_is_left(tmp_path):
    cmd = [sys.executable, "plan.py", "--runs", str(tmp_path / "runs"), "--demos", str(tmp_path / "demos"),
           "--json", str(tmp_path / "plan.json")]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert compute.cpu_name() in r.stderr and precision.resolve("auto", "cpu").describe() in r.stderr
    assert "lane 1" in r.stderr and "lane 2" in r.stderr and "from nothing" in r.stderr
    out = json.loads((tmp_path / "plan.json").read_text())
    assert 0 < out["seconds"] < 6 * 3600 and out["net_ms"] > 0 and out["scalar_ms"] > 0
    assert out["seconds"] == pytest.approx(max(out["lanes"]["joint"], out["lanes"]["pose"]) + out["lanes"]["end"])
    report = next(s for s in plan.stages() if s.name == "report")
    finish(report, tmp_path / "runs", tmp_path / "demos")
    (tmp_path / "runs" / "stage_times.jsonl").write_text(json.dumps({"stage": "joint_encoder", "seconds": 600.0,
                                                                      "exit": 0}) + "\n")
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert "already finished, kept" in r.stderr and "report" in r.stderr and " left on this CPU" in r.stderr
    assert "last time here: 10.0 min" in r.stderr
    again = {s["stage"]: s for s in json.loads((tmp_path / "plan.json").read_text())["stages"]}
    assert again["report"]["done"] and again["report"]["seconds"] == 0 and not again["joint_encoder"]["done"]
    bad = subprocess.run([*cmd, "--judge-steps", "0"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--judge-steps must be 1 or more, found 0" in bad.stderr


def test_the_clock_records_each_stage_and_keeps_its_exit_status(tmp_path):
    log = tmp_path / "runs" / "stage_times.jsonl"
    for stage, code in (("ok", 0), ("broken", 3)):
        r = subprocess.run([sys.executable, "-m", "compute.clock", "--log", str(log), "--stage", stage, "--",
                            sys.executable, "-c", f"import sys; sys.exit({code})"], cwd=ROOT, timeout=60)
        assert r.returncode == code
    lines = [json.loads(ln) for ln in log.read_text().splitlines()]
    assert [(ln["stage"], ln["exit"]) for ln in lines] == [("ok", 0), ("broken", 3)]
    assert all(ln["seconds"] >= 0 and ln["cpu"] == compute.cpu_name() for ln in lines)
    assert plan.measured(tmp_path / "runs") == {"ok": lines[0]["seconds"]}  # a failed stage is no timing


def test_a_finished_stage_says_what_is_left_at_the_pace_the_stages_since_the_plan_ran(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    log = runs / "stage_times.jsonl"
    stages = [{"stage": "a", "seconds": 100.0}, {"stage": "b", "seconds": 300.0}, {"stage": "kept", "seconds": 0.0}]
    (runs / "plan.json").write_text(json.dumps({"stages": stages, "seconds": 1000.0, "at": 5000.0}))
    records = [{"stage": "a", "seconds": 999.0, "exit": 0, "at": 4000.0},  # before the plan: not this run's
               {"stage": "a", "seconds": 150.0, "exit": 0, "at": 5010.0},
               {"stage": "b", "seconds": 1.0, "exit": 2, "at": 5160.0}]  # failed: no timing
    log.write_text("".join(json.dumps(r) + "\n" for r in records))
    # a at 1.5x the plan: the whole 1,500 s, 160 s gone
    assert clock.pace(log, "a", now=5160.0) == ("[a: 2.5 min, the plan said 1.7; the stages so far at 1.50x the "
                                                  "plan: about 22 min left]")
    assert clock.pace(log, "b", now=5160.0) is None  # it failed
    assert clock.pace(log, "a", now=5000.0 + 10 * 3600) is None  # a plan from hours before: not this stage's
    (runs / "plan.json").unlink()
    assert clock.pace(log, "a", now=5160.0) is None  # no plan: nothing to say


def test_compute_imports_nothing_above_it():
    """compute/ is the bottom layer: every command asks it about the machine; none of its files (its command line
    included) imports the project's networks, data or routes."""
    above = {"translation", "pose", "conversion", "evaluation", "render", "datasets", "sim", "robot", "camera"}
    for f in (ROOT / "compute").glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not {n.split(".")[0] for n in names} & above, f"{f.name} imports {names}"


def test_the_set_up_counts_only_when_it_has_just_been_made(tmp_path, monkeypatch):
    """The set-up's time is the venv's creation to its stamp when both are recent; an old venv whose stamp was
    renewed (an update after pyproject.toml changed) or a stamp from long ago count nothing."""
    import os

    (tmp_path / ".venv").mkdir()
    venv, stamp = tmp_path / ".venv/pyvenv.cfg", tmp_path / ".venv/.installed"
    venv.write_text("")
    stamp.write_text("")
    monkeypatch.setattr(plan, "ROOT", tmp_path)
    now = 1_000_000.0
    for made, done, want in ((now - 200, now - 100, 100.0), (now - 86_400, now - 60, None), (now - 5000, now - 4000,
                                                                                              None)):
        os.utime(venv, (made, made))
        os.utime(stamp, (done, done))
        assert plan.setup_seconds(now) == want
