"""The open problem of the joint-grounding paper, measured: do L_real and L_seq fall together?

    python bench/joint_convergence.py --run ours=runs/quick_joint --run paper=/tmp/paper_form \
        [--png docs/joint_convergence.png] [--out bench/results/joint_convergence.json]

Reads the metrics.jsonl of `joint` runs and plots, per run: L_real and L_seq as trained, the plain L_real and
L_seq of Eq. 7-8 (L2 norms, no weights, no tolerance) on training batches and on held-out demo pairs, L_diff,
the cycle losses, and two checks the losses alone cannot give: the spread of J_E over held-out frames (a
collapsed, constant encoder has none, and makes L_real and L_seq trivially small) and J_E's joint error against
the reference joints.
Prints a table of the first and last logged values and writes it as JSON. With `--checkpoint` and `--demos`, also
J_E's per-joint error on every frame of the held-out demos, next to two constant predictors (the bank's mean
pose, and the best constant: the mean of the reference itself).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np
import torch
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import (
    load_truth,
    read_manifest,
)
from h2r.datasets.sequences import open_sequences
from h2r.datasets.transforms import Preprocess
from h2r.evaluation.metrics import joint_sq_error
from h2r.translation.checkpoint import Checkpoint
from h2r.translation.curves import read_metrics
from h2r.translation.joint_branch import JointEncoder

PANELS = [("loss/real", "L_real as trained (Eq. 7, weighted)"), ("loss/seq", "L_seq as trained (Eq. 8, weighted)"),
          ("loss/plain_real", "L_real, plain (train)"), ("val/plain_real", "L_real, plain (held-out)"),
          ("loss/plain_seq", "L_seq, plain (train)"), ("val/plain_seq", "L_seq, plain (held-out)"),
          ("loss/diff", "L_diff (weighted)"), ("loss/cycle_human", "cycle x->G->F (weighted)"),
          ("loss/cycle_robot", "cycle y->F->G (weighted)"), ("loss/cycle_joint", "cycle x->J->F (weighted)"),
          ("val/spread", "J_E spread over held-out frames"),
          ("val/joint_rmse_rad", "J_E joint RMSE vs reference (rad)")]


def smooth(values: list[float], k: int = 4) -> list[float]:
    return [sum(values[max(0, i - k + 1):i + 1]) / len(values[max(0, i - k + 1):i + 1]) for i in range(len(values))]


def per_joint_errors(checkpoint: Path, demos: Path) -> dict:
    ckpt = Checkpoint.read(checkpoint)
    m, pre, space = ckpt.config["model"], ckpt.preprocess, ckpt.joint_space
    names, lower, upper = list(space.names), np.array(space.lower), np.array(space.upper)
    enc = JointEncoder(len(names), pre["crop_size"], ngf=m["joint_ngf"], max_channels=m["joint_max_channels"],
                       hidden=tuple(m["encoder_hidden"]))
    enc.load_state_dict(ckpt.network("J_E"))
    enc.eval()
    prep = Preprocess.from_dict(pre, pre["load_size"], pre["crop_size"])
    z, ref = [], []
    with torch.no_grad():
        for seq in open_sequences(demos, split="test", random_frames=False):
            x = torch.stack([prep(seq.frame(i)) for i in range(len(seq))])
            z.append(enc(x).numpy())
            ref.append(load_truth(demos, seq.name)["robot_joints_norm"])
    z, ref = np.concatenate(z), np.concatenate(ref)
    bank = ckpt.joint_bank
    scale = upper - lower

    def rmse(pred):  # wrapped, in radians (evaluation/metrics.py)
        sq = joint_sq_error(pred * scale, ref * scale)
        return {"per_joint": np.sqrt(sq.mean(0)).tolist(), "all": float(np.sqrt(sq.mean()))}

    return {"joints": names, "frames": int(len(ref)), "demos": read_manifest(demos)["splits"]["test"], "J_E": rmse(z),
            "bank mean pose": rmse(np.broadcast_to(bank.mean(0), ref.shape)),
            "best constant (reference mean)": rmse(np.broadcast_to(ref.mean(0), ref.shape))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", action="append", required=True, help="NAME=RUN_DIR (repeatable)")
    p.add_argument("--png", type=Path, default=ROOT / "docs" / "joint_convergence.png")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "joint_convergence.json")
    p.add_argument("--checkpoint", type=Path, help="a joint checkpoint: per-joint J_E error on the test demos")
    p.add_argument("--demos", type=Path, default=ROOT / "data" / "demo" / "human")
    args = p.parse_args()
    runs = {}
    for item in args.run:
        name, _, folder = item.partition("=")
        runs[name] = read_metrics(Path(folder) / "metrics.jsonl")
    import matplotlib  # plots only: matplotlib is slow to import, and only the pictures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # plots only

    fig, axes = plt.subplots(3, 4, figsize=(15, 8.6))
    summary = {}
    colours = {name: f"C{i}" for i, name in enumerate(runs)}  # one colour per run in every panel
    for ax, (key, title) in zip(axes.flat, PANELS, strict=True):
        for name, rows in runs.items():
            pts = [(r["step"], r[key]) for r in rows if key in r]
            if pts:
                ax.plot([s for s, _ in pts], smooth([v for _, v in pts]), label=name, lw=1.4, color=colours[name])
                quarter = [v for s, v in pts if s > 0.75 * pts[-1][0]]
                summary.setdefault(name, {})[key] = {"first": pts[0][1], "last_quarter_mean": sum(quarter) /
                                                     max(1, len(quarter)), "steps": pts[-1][0]}
        ax.set_title(title, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle("joint mode on the built-in data (x: training step; curves smoothed over 4 log points)", fontsize=10)
    fig.tight_layout()
    args.png.parent.mkdir(parents=True, exist_ok=True)
    fmt.save_figure_atomic(fig, args.png, dpi=100)
    print("| quantity | " + " | ".join(f"{n}: first -> last quarter" for n in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for key, title in PANELS:
        cells = [f"{summary[n][key]['first']:.4f} -> {summary[n][key]['last_quarter_mean']:.4f}"
                 if key in summary.get(n, {}) else "-" for n in runs]
        print(f"| {title} | " + " | ".join(cells) + " |")
    if args.checkpoint:
        summary["per_joint"] = per_joint_errors(args.checkpoint, args.demos)
        pj = summary["per_joint"]
        print("\nJ_E on every held-out demo frame: RMSE against the reference joints (rad)")
        print("| predictor | " + " | ".join(pj["joints"]) + " | all |")
        print("|---|" + "---|" * (len(pj["joints"]) + 1))
        for name in ("J_E", "bank mean pose", "best constant (reference mean)"):
            cells = " | ".join(f"{v:.3f}" for v in pj[name]["per_joint"])
            print(f"| {name} | {cells} | {pj[name]['all']:.3f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fmt.write_json_atomic(args.out, summary)
    print(f"\nwritten {args.png} and {args.out}")


if __name__ == "__main__":
    main()
