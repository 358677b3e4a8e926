"""Loss curves of a training run, from its metrics.jsonl: one small panel per logged quantity."""

from __future__ import annotations

import json
import math
from pathlib import Path

from h2r.datasets import format as fmt

# Panels in reading order; anything else logged follows.
ORDER = ("cycle_human", "cycle_robot", "idt_human", "idt_robot", "G_gan", "F_gan", "D_X", "D_Y", "diff", "real",
         "seq", "plain_real", "plain_seq", "l2", "gan")
TITLES = {"diff": "L_diff (Eq. 6)", "real": "L_real as trained", "seq": "L_seq as trained",
          "plain_real": "L_real, plain (Eq. 7)", "plain_seq": "L_seq, plain (Eq. 8)", "l2": "L2 (Eq. 5)",
          "cycle_human": "cycle x->G->F", "cycle_robot": "cycle y->F->G", "G_gan": "G adversarial",
          "F_gan": "F adversarial"}


def read_metrics(path: Path) -> list[dict]:
    return [json.loads(ln) for ln in Path(path).read_text().splitlines() if ln.strip()]


def plot_metrics(path: Path, png: Path, title: str = "") -> Path | None:
    import matplotlib  # plots only: matplotlib is slow to import, and only the pictures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # plots only

    rows = read_metrics(path)
    if not rows:
        return None
    keys = [k for k in rows[-1] if k.startswith(("loss/", "val/"))]
    names = sorted(keys, key=lambda k: (ORDER.index(k[5:]) if k[5:] in ORDER else len(ORDER), k))
    cols = 4
    fig, axes = plt.subplots(math.ceil(len(names) / cols), cols, figsize=(3.2 * cols, 2.4 * math.ceil(len(names) /
                                                                                                     cols)),
                             squeeze=False)
    for ax, key in zip(axes.flat, names, strict=False):
        pts = [(r["step"], r[key]) for r in rows if key in r]
        ax.plot([p[0] for p in pts], [p[1] for p in pts], lw=1.2)
        short = key.split("/", 1)[1]
        ax.set_title(("held-out " if key.startswith("val/") else "") + TITLES.get(short, short), fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    fig.suptitle(f"{title} training losses (x: step)", fontsize=10)
    fig.tight_layout()
    fmt.save_figure_atomic(fig, png, dpi=110)
    plt.close(fig)
    return png
