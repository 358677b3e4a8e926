"""The protocol's outputs: the paper's Tables I and II as markdown, the results as JSON, and the loss curves.

The numbers come from `pose_mapping/protocol.py` (`run_protocol`); nothing here trains.
"""

from __future__ import annotations

import numpy as np
from h2r.datasets.format import save_figure_atomic
from h2r.pose_mapping.pairs import PairedPoses
from h2r.pose_mapping.protocol import CRITERIA, METHOD_NAMES, METHODS


def _ms(v: np.ndarray) -> str:
    return f"{np.mean(v):.4f} ± {np.std(v):.4f}"


COLUMNS = (("cycleae", "rmse_h2r", "CycleAE H→R"), ("cycleae", "rmse_r2h", "CycleAE R→H"),
           ("reda", "rmse_h2r", "ReDa H→R"), ("reda", "rmse_r2h", "ReDa R→H"), ("direct", "rmse_h2r", "Direct H→R"))


def tables_markdown(results: dict, data: PairedPoses, repeats: int) -> str:
    lines = [f"# CycleAutoencoder protocol on {data.source}", "",
             f"{len(data)} pairs, human {data.human.shape[1]} values, robot {data.robot.shape[1]} values; "
             f"{repeats} repeats per cell; RMSE over all joints of the mapped representation, mean ± std.", ""]
    for number, criterion in ((1, "accuracy"), (2, "robustness")):
        title = "random splits" if criterion == "accuracy" else "train on near reaches, test on far ones"
        lines += [f"## Table {'I' * number}: {criterion} ({title})", "",
                  "| test % | " + " | ".join(c[2] for c in COLUMNS if c[0] in next(iter(results[criterion].values())))
                  + " | Direct H→R (deg) | CycleAE H→R (deg) |",
                  "|---" * (2 + sum(c[0] in next(iter(results[criterion].values())) for c in COLUMNS) + 1) + "|"]
        for frac, cell in results[criterion].items():
            row = [_ms(cell[m][k]) for m, k, _ in COLUMNS if m in cell]
            deg = [f"{np.mean(cell[m]['rmse_h2r_deg']):.2f} ± {np.std(cell[m]['rmse_h2r_deg']):.2f}"
                   if m in cell else "-" for m in ("direct", "cycleae")]
            lines.append(f"| {frac} | " + " | ".join(row + deg) + " |")
        lines.append("")
    lines += ["## Efficiency: epoch of convergence (validation loss within 5% of its best)", "",
              "| criterion | test % | " + " | ".join(METHOD_NAMES[m] for m in METHODS if m in
                                                     next(iter(results["accuracy"].values()))) + " |",
              "|---|---|" + "---|" * sum(m in next(iter(results["accuracy"].values())) for m in METHODS)]
    for criterion in CRITERIA:
        for frac, cell in results[criterion].items():
            lines.append(f"| {criterion} | {frac} | " + " | ".join(
                f"{np.mean(cell[m]['converged_epoch']):.0f} ± {np.std(cell[m]['converged_epoch']):.0f}"
                for m in METHODS if m in cell) + " |")
    return "\n".join(lines) + "\n"


def results_json(results: dict) -> dict:
    out: dict = {}
    for criterion, by_frac in results.items():
        for frac, cell in by_frac.items():
            for method, r in cell.items():
                entry = {k: {"mean": float(np.mean(v)), "std": float(np.std(v)), "per_repeat": np.asarray(v).tolist()}
                         for k, v in r.items() if k.startswith("rmse") or k == "converged_epoch"}
                entry["train_curve_mean"] = r["train_curve"].mean(axis=0).tolist()
                entry["val_curve_mean"] = r["val_curve"].mean(axis=0).tolist()
                out.setdefault(criterion, {}).setdefault(frac, {})[method] = entry
    return out


def plot_curves(results: dict, path) -> None:
    """Training (dashed) and validation (solid) loss per epoch, mean over repeats, per method and criterion."""
    import matplotlib  # plots only: matplotlib is slow to import, and only the pictures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # plots only

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    colors = {"cycleae": "tab:blue", "reda": "tab:orange", "direct": "tab:green"}
    for ax, criterion in zip(axes, CRITERIA, strict=True):
        frac = "20" if "20" in results[criterion] else next(iter(results[criterion]))
        for method, r in results[criterion][frac].items():
            epochs = np.arange(1, r["val_curve"].shape[1] + 1)
            ax.plot(epochs, r["train_curve"].mean(0), "--", color=colors[method], alpha=0.7)
            ax.plot(epochs, r["val_curve"].mean(0), "-", color=colors[method],
                    label=f"{METHOD_NAMES[method]} (converged at {np.mean(r['converged_epoch']):.0f})")
        ax.set_yscale("log")
        ax.set_title(f"{criterion}, {frac}% test")
        ax.set_xlabel("epoch")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("sum of the method's L1 losses (dashed: train, solid: validation)")
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=110)
    plt.close(fig)
