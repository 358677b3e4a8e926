"""The open problem of the joint-grounding paper, measured: do L_real and L_seq fall together?

    python bench/joint_convergence.py --run ours=runs/quick_joint --run paper=/tmp/paper_form \
        [--png docs/joint_convergence.png] [--out bench/results/joint_convergence.json]

Reads the metrics.jsonl of finished `joint` runs and plots, per run: the plain L_real and L_seq of Eq. 7-8 (L2
norms, no weights, no tolerance) on training batches and on held-out demo pairs, L_diff, the cycle losses, and
two checks the losses alone cannot give: the spread of J_E over held-out frames (a collapsed, constant encoder
has none, and makes L_real and L_seq trivially small) and J_E's joint error against the reference joints.
Prints a table of the first and last logged values and writes it as JSON.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from datasets import format as fmt  # noqa: E402
from translation.curves import read_metrics  # noqa: E402

PANELS = [("loss/plain_real", "L_real, plain (train)"), ("val/plain_real", "L_real, plain (held-out)"),
          ("loss/plain_seq", "L_seq, plain (train)"), ("val/plain_seq", "L_seq, plain (held-out)"),
          ("loss/diff", "L_diff (weighted)"), ("loss/cycle_human", "cycle x->G->F (weighted)"),
          ("loss/cycle_robot", "cycle y->F->G (weighted)"), ("loss/cycle_joint", "cycle x->J->F (weighted)"),
          ("val/spread", "J_E spread over held-out frames"),
          ("val/joint_rmse_rad", "J_E joint RMSE vs reference (rad)")]


def smooth(values: list[float], k: int = 4) -> list[float]:
    return [sum(values[max(0, i - k + 1):i + 1]) / len(values[max(0, i - k + 1):i + 1]) for i in range(len(values))]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--run", action="append", required=True, help="NAME=RUN_DIR (repeatable)")
    p.add_argument("--png", type=Path, default=ROOT / "docs" / "joint_convergence.png")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "joint_convergence.json")
    args = p.parse_args()
    runs = {}
    for item in args.run:
        name, _, folder = item.partition("=")
        runs[name] = read_metrics(Path(folder) / "metrics.jsonl")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 5, figsize=(17, 6.2))
    summary = {}
    for ax, (key, title) in zip(axes.flat, PANELS, strict=True):
        for name, rows in runs.items():
            pts = [(r["step"], r[key]) for r in rows if key in r]
            if pts:
                ax.plot([s for s, _ in pts], smooth([v for _, v in pts]), label=name, lw=1.4)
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
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fmt.write_json_atomic(args.out, summary)
    print(f"\nwritten {args.png} and {args.out}")


if __name__ == "__main__":
    main()
