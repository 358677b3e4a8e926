"""What torch.compile (inductor on the CPU) buys a CycleGAN training step: a probe for the training-speed issue.

    .venv/bin/python bench/compile_speed.py [--out bench/results/compile_speed.json]

For the reference sizes (ResNet-9 ngf 64, 70x70 PatchGAN ndf 64, 128 px, batch 1) and the quick config that
`make demo` trains (configs/quick_cyclegan.yaml, 64 px), one `cyclegan` training step: fp32 eager, bf16 +
channels-last eager, and bf16 + channels-last with every network compiled in place (`nn.Module.compile`, which
keeps the state-dict keys), twice: with an empty inductor cache (a cold compile, as a fresh machine pays it) and
again with the cache the first run filled (the FX graph cache, as every later run on that machine). Each setting
runs in its own process; the first step (where compilation happens) is timed apart from the median of 8 steps
after 2 more warm-up steps. Training does not use compile yet: this says
whether it should. Synthetic inputs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SETTINGS = [("reference 128 px", False, False), ("reference 128 px", True, False), ("reference 128 px", True, True),
            ("reference 128 px", True, True), ("quick 64 px", False, False), ("quick 64 px", True, False),
            ("quick 64 px", True, True), ("quick 64 px", True, True)]


def one(config: str, bf16: bool, compiled: bool) -> dict:
    import torch

    import typed_config
    from translation.models import MODELS
    from translation.train_config import TrainConfig

    flags = [f"--runtime.bf16={bf16}", f"--runtime.channels_last={bf16}"]
    if config.startswith("quick"):
        cfg = typed_config.load(TrainConfig, ROOT / "configs/quick_cyclegan.yaml", flags)
    else:
        cfg = typed_config.load(TrainConfig, None, ["--data.load_size=128", "--data.crop_size=128", *flags])
    torch.manual_seed(0)
    model = MODELS["cyclegan"](cfg, 6, torch.device("cpu"))
    if compiled:
        for net in model.nets.values():
            net.compile()
    size, b = cfg.data.crop_size, cfg.optim.batch_size
    batch = {k: torch.rand(b, 3, size, size) * 2 - 1 for k in ("human", "human_next", "robot")}
    t = time.perf_counter()
    model.train_step(batch)
    first = time.perf_counter() - t
    for _ in range(2):
        model.train_step(batch)
    times = []
    for _ in range(8):
        t = time.perf_counter()
        model.train_step(batch)
        times.append(time.perf_counter() - t)
    times.sort()
    return {"config": config, "precision": "bf16 + channels_last" if bf16 else "fp32", "compiled": compiled,
            "first_step_s": first, "median_s": times[len(times) // 2], "threads": torch.get_num_threads()}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "compile_speed.json")
    p.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.one:
        print(json.dumps(one(args.one[0], args.one[1] == "1", args.one[2] == "1")))
        return
    import os
    import tempfile

    from bench.machine import cpu_name
    from datasets.format import write_json_atomic

    rows, caches, compiled_once = [], {}, set()
    with tempfile.TemporaryDirectory() as tmp:
        for config, bf16, compiled in SETTINGS:
            cache = caches.setdefault(config, f"{tmp}/{len(caches)}")
            cold = compiled and config not in compiled_once  # its cache dir holds no compiled graph yet
            if compiled:
                compiled_once.add(config)
            env = {**os.environ, "TORCHINDUCTOR_CACHE_DIR": cache}
            r = subprocess.run([sys.executable, __file__, "--one", config, str(int(bf16)), str(int(compiled))],
                               capture_output=True, text=True, check=True, cwd=ROOT, env=env)
            rows.append({**json.loads(r.stdout.strip().splitlines()[-1]),
                         "cache": ("cold" if cold else "warm") if compiled else ""})
    print(f"CPU: {cpu_name()}")
    print("| config | precision | compiled (inductor cache) | first step (s) | s/iter (median) | x fp32 eager |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        base = next(b["median_s"] for b in rows if b["config"] == r["config"] and b["precision"] == "fp32")
        r["speedup_vs_fp32_eager"] = base / r["median_s"]
        done = f"yes ({r['cache']})" if r["compiled"] else "no"
        print(f"| {r['config']} | {r['precision']} | {done} | {r['first_step_s']:.1f} | {r['median_s']:.3f} | "
              f"{r['speedup_vs_fp32_eager']:.2f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(args.out, {"cpu": cpu_name(), "rows": rows})
    print(args.out)


if __name__ == "__main__":
    main()
