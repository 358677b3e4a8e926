"""The artifact-evaluation report: a folder that opens from disk in a browser.

    REPORT/index.html      metric table, plots, image grids, videos (relative links only)
    REPORT/metrics.json    every metric per model, what is absent and why, the demos, the judge, the settings
    REPORT/metrics.csv     one row per model (and one for the reference renders)
    REPORT/*.png           bars across models, per-joint trajectories, end-effector error over time, image grids
    REPORT/videos/*.mp4    input | G(x) | J(x) | re-render | reference, H.264

The folder is built under a temporary name and renamed into place when whole.
"""

from __future__ import annotations

import csv
import html
import io
import re
from datetime import UTC, datetime
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from h2r.conversion.outputs import panel, side_by_side  # noqa: E402
from h2r.conversion.pose_route import draw_landmarks  # noqa: E402
from h2r.datasets import format as fmt  # noqa: E402
from h2r.datasets.images import write_png_atomic  # noqa: E402
from h2r.datasets.video import write_video  # noqa: E402

# (key, label, group, which way is better, digits)
METRICS = [
    ("replay_success", "physics replay: task done (share of demos; the block within 3 cm of the goal)",
     "demonstration", "higher", 2),
    ("placed_error_cm", "physics replay: the block's distance from the goal, mean (cm)", "demonstration", "lower", 1),
    ("event_f1", "gripper events: F1 within 3 frames (grasp, release)", "demonstration", "higher", 2),
    ("event_timing_frames", "gripper events: timing error of the matched ones (frames)", "demonstration", "lower", 2),
    ("demo_ee_error_cm", "executed demonstration: TCP to hand, mean (cm; the object seen)", "demonstration",
     "lower", 1),
    ("ee_error_cm", "end-effector error, mean (cm)", "trajectory", "lower", 1),
    ("ee_error_cm_median", "end-effector error, median (cm)", "trajectory", "lower", 1),
    ("ee_error_cm_p90", "end-effector error, 90th percentile (cm)", "trajectory", "lower", 1),
    ("joint_rmse_rad", "joint RMSE vs reference (rad)", "trajectory", "lower", 3),
    ("within_limits", "frames within the joint limits", "feasibility", "higher", 3),
    ("clear_of_table", "frames clear of the table", "feasibility", "higher", 3),
    ("free_of_self_collision", "frames free of self-collision", "feasibility", "higher", 3),
    ("unreachable", "frames whose hand target is out of reach (pose route)", "feasibility", "lower", 3),
    ("mean_abs_dq_rad", "smoothness: mean |dq| per frame (rad)", "feasibility", "lower", 4),
    ("mean_abs_jerk_rad_s3", "smoothness: mean |jerk| (rad/s^3)", "feasibility", "lower", 1),
    ("l_real_distance", "L_real: distance to the joint bank (normalised)", "feasibility", "lower", 4),
    ("ssim_G", "SSIM of G(x) vs reference", "images", "higher", 3),
    ("psnr_G", "PSNR of G(x) vs reference (dB)", "images", "higher", 2),
    ("l1_mask_G", "L1 of G(x) inside the robot mask", "images", "lower", 4),
    ("iou_G", "robot silhouette IoU of G(x)", "images", "higher", 3),
    ("ssim_J", "SSIM of J(x) vs reference", "images", "higher", 3),
    ("psnr_J", "PSNR of J(x) vs reference (dB)", "images", "higher", 2),
    ("l1_mask_J", "L1 of J(x) inside the robot mask", "images", "lower", 4),
    ("iou_J", "robot silhouette IoU of J(x)", "images", "higher", 3),
    ("ssim_render", "SSIM of the re-render vs reference", "images", "higher", 3),
    ("psnr_render", "PSNR of the re-render vs reference (dB)", "images", "higher", 2),
    ("l1_mask_render", "L1 of the re-render inside the robot mask", "images", "lower", 4),
    ("iou_render", "robot silhouette IoU of the re-render (its own mask)", "images", "higher", 3),
    ("iou_render_silhouette", "robot silhouette IoU of the re-render, by G(x)'s method (a G(x) drawing the "
     "trajectory exactly)", "images", "higher", 3),
    ("consistency_iou", "G(x) vs re-render at J_E(x): silhouette IoU", "consistency", "higher", 3),
    ("consistency_ssim", "G(x) vs re-render at J_E(x): SSIM", "consistency", "higher", 3),
    ("consistency_judge_iou", "G(x) vs render at the judge's joints: silhouette IoU", "consistency", "higher", 3),
    ("judge_to_trajectory_cm", "judge on G(x) vs the trajectory: TCP distance, mean (cm)", "consistency", "lower", 1),
    ("judge_to_trajectory_cm_median", "judge on G(x) vs the trajectory: TCP distance, median (cm)", "consistency",
     "lower", 1),
    ("judge_render_to_trajectory_cm_median", "judge on the re-render vs the trajectory: TCP distance, median (cm; "
     "the judge's own floor)", "consistency", "lower", 1),
    ("judge_joint_rmse_rad", "judge on G(x): joint RMSE vs reference (rad)", "judge_error", "lower", 3),
    ("judge_ee_error_cm", "judge on G(x): end-effector error, mean (cm)", "judge_error", "lower", 1),
    ("judge_ee_error_cm_median", "judge on G(x): end-effector error, median (cm)", "judge_error", "lower", 1),
    ("kid", "KID on judge features vs real robot images", "judge", "lower", 3),
    ("person_found", "pose estimator: frames with a person found", "estimator", "higher", 3),
    ("estimator_hand_2d_px_median", "pose estimator: palm pixel error, median (px)", "estimator", "lower", 2),
    ("estimator_hand_2d_px_p90", "pose estimator: palm pixel error, 90th percentile (px)", "estimator", "lower", 2),
    ("estimator_hand_3d_cm_median", "pose estimator: palm world error, median (cm)", "estimator", "lower", 1),
    ("estimator_hand_3d_cm_p90", "pose estimator: palm world error, 90th percentile (cm)", "estimator", "lower", 1),
    ("keypoints_2d_px", "pose estimator: mean keypoint pixel error (px)", "estimator", "lower", 2),
    ("flicker_G", "flicker: warping error of G(x)", "flicker", "lower", 4),
    ("flicker_J", "flicker: warping error of J(x)", "flicker", "lower", 4),
    ("flicker_render", "flicker: warping error of the re-render", "flicker", "lower", 4),
]
BARS = ["replay_success", "ee_error_cm_median", "joint_rmse_rad", "ssim_G", "iou_G", "consistency_judge_iou",
        "judge_ee_error_cm", "kid", "flicker_G"]


def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "model"


def unique_slugs(names: list[str]) -> list[str]:
    """A file-name stem per name, distinct even where names slug alike ("joint model" and "joint_model", or two
    names of non-ASCII letters only): the later ones get _2, _3, ..."""
    out, seen = [], set()
    for name in names:
        base = slug(name)
        stem, k = base, 2
        while stem.lower() in seen:  # case-insensitive file systems would merge A and a
            stem, k = f"{base}_{k}", k + 1
        seen.add(stem.lower())
        out.append(stem)
    return out


def _value(metrics: dict, key: str) -> float | None:
    v = metrics.get(key)
    return None if v is None or not np.isfinite(v) else v


def _csv(value) -> str:
    """A metric's CSV cell: empty where there is no value (never 'nan')."""
    return "" if value is None or not np.isfinite(value) else f"{value:.6g}"


def write_csv(path: Path, models: list[dict], reference: dict) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = ["frames"] + [k for k, *_ in METRICS]
    w.writerow(["model", "checkpoint", *keys])
    for m in models:
        w.writerow([m["name"], m["checkpoint"], *(_csv(m["metrics"].get(k)) for k in keys)])
    if reference:
        w.writerow(["reference renders", "", *(_csv(reference.get(k)) for k in keys)])
    fmt.write_text_atomic(path, buf.getvalue())


def plot_bars(path: Path, models: list[dict], reference: dict) -> None:
    keys = [k for k in BARS if any(_value(m["metrics"], k) is not None for m in models)]
    labels = {k: lab for k, lab, *_ in METRICS}
    cols = 4
    rows = max(1, -(-len(keys) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    names = [m["name"] for m in models]
    colors = plt.cm.tab10(np.arange(len(models)) % 10)
    for ax, k in zip(axes.flat, keys, strict=False):
        vals = [_value(m["metrics"], k) for m in models]
        ax.bar(range(len(models)), [np.nan if v is None else v for v in vals], color=colors)
        ref = _value(reference, k)
        if ref is not None:
            ax.axhline(ref, color="k", ls="--", lw=1, label="reference renders")
            ax.legend(fontsize=6)
        ax.set_xticks(range(len(models)), names, fontsize=7, rotation=20)
        ax.set_title(labels[k], fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    fig.tight_layout()
    fmt.save_figure_atomic(fig, path, dpi=100)
    plt.close(fig)


def plot_trajectories(path: Path, models: list[dict], demo_index: int, names: list[str]) -> bool:
    ref = next((m["results"][demo_index].series.get("reference_q") for m in models
                if m["results"][demo_index].series.get("reference_q") is not None), None)
    if ref is None and not any(m["results"][demo_index].q is not None for m in models):
        return False
    fig, axes = plt.subplots(2, 3, figsize=(13, 5.5), sharex=True)
    colors = plt.cm.tab10(np.arange(len(models)) % 10)
    for j, ax in enumerate(axes.flat[:len(names)]):
        if ref is not None:
            ax.plot(ref[:, j], color="k", lw=2, label="reference")
        for c, m in zip(colors, models, strict=True):
            r = m["results"][demo_index]
            if r.q is not None:
                ax.plot(r.q[:, j], color=c, lw=1.4, label=f"{m['name']}: trajectory")
            if r.q_judge is not None:
                ax.plot(r.q_judge[:, j], color=c, lw=1, ls=":", label=f"{m['name']}: judge on G(x)")
        ax.set_title(names[j], fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("frame", fontsize=8)
    axes.flat[0].set_ylabel("rad", fontsize=8)
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(f"joint trajectories, {models[0]['results'][demo_index].name}", fontsize=10)
    fig.tight_layout()
    fmt.save_figure_atomic(fig, path, dpi=100)
    plt.close(fig)
    return True


def plot_ee_error(path: Path, models: list[dict]) -> bool:
    if not any(r.ee_error_cm is not None or r.judge_ee_error_cm is not None for m in models for r in m["results"]):
        return False
    fig, ax = plt.subplots(figsize=(12, 3.6))
    colors = plt.cm.tab10(np.arange(len(models)) % 10)
    for c, m in zip(colors, models, strict=True):
        start = 0
        for i, r in enumerate(m["results"]):
            x = np.arange(len(r)) + start
            if r.ee_error_cm is not None:
                ax.plot(x, r.ee_error_cm, color=c, lw=1.3, label=f"{m['name']}: trajectory" if i == 0 else None)
            if r.judge_ee_error_cm is not None:
                ax.plot(x, r.judge_ee_error_cm, color=c, lw=0.9, ls=":",
                        label=f"{m['name']}: judge on G(x)" if i == 0 else None)
            start += len(r)
    start = 0
    for r in models[0]["results"]:
        ax.axvline(start, color="0.8", lw=0.8)
        ax.text(start + 1, ax.get_ylim()[1] * 0.97, r.name, fontsize=7, va="top", color="0.4")
        start += len(r)
    ax.set_xlabel("frame (demos one after another)", fontsize=8)
    ax.set_ylabel("end-effector error (cm)", fontsize=8)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fmt.save_figure_atomic(fig, path, dpi=100)
    plt.close(fig)
    return True


def _columns(demo, r, i: int, height: int) -> dict[str, np.ndarray]:
    if r.landmarks is not None:

        cols = {"input, landmarks": draw_landmarks(demo.frames[i], r.landmarks[i], height)}
    else:
        cols = {"input": demo.frames[i]}
    if r.G is not None:
        cols["G(x)"] = r.G[i]
    if r.J is not None:
        cols["J(x)"] = r.J[i]
    if r.render is not None:
        cols["re-render"] = r.render[i]
    if demo.reference is not None:
        cols["reference"] = demo.reference[i]
    return cols


def image_grid(path: Path, demo, r, frames: list[int], height: int = 128) -> None:
    rows = [side_by_side(_columns(demo, r, i, height), height) for i in frames]
    write_png_atomic(path, np.concatenate(rows, 0)[:, :, ::-1])


# How a demo's own figures (evaluation.artifacts.PER_DEMO) read in its video's caption.
FIGURE_WORDS = {"iou_G": "G(x) IoU {:.2f}", "iou_J": "J(x) IoU {:.2f}", "iou_render_silhouette": "re-render IoU {:.2f}",
                "ee_error_cm": "TCP to hand {:.1f} cm (median)",
                "judge_to_trajectory_cm": "the judge on G(x) {:.1f} cm from the trajectory (median)",
                "replay_success": "physics replay {:.0%}", "placed_error_cm": "the block {:.1f} cm from the goal"}


def video_caption(model: str, demo: str, figures: dict) -> str:
    """`model on demo`, then the demo's own figures where it has them."""
    said = [FIGURE_WORDS[k].format(v) for k, v in figures.items() if k in FIGURE_WORDS and np.isfinite(v)]
    return f"{model} on {demo}" + (": " + ", ".join(said) if said else "")


def demo_video(path: Path, demo, r, height: int = 192) -> None:
    write_video(path, (side_by_side(_columns(demo, r, i, height), height) for i in range(len(r))), demo.fps)


def replay_video(path: Path, demo, r, height: int = 192) -> bool:
    """The physics replay of a demo (the robot, the gripper and the block), where one was run."""
    if not r.replay_frames:
        return False
    word = "task done" if r.replay["success"] else "failed"
    write_video(path, (panel(f, height, f"replay: {word}") for f in r.replay_frames), demo.fps)
    return True


def _cell(metrics: dict, absent: dict, key: str, group: str, digits: int, best: bool) -> str:
    v = _value(metrics, key)
    if v is None:
        why = absent.get(key) or absent.get(group) or (
            "not defined for this model" if key.endswith("_J") or "render" in key else "not computed")
        return f'<td class="absent" title="{html.escape(why)}">&mdash;</td>'
    return f'<td{" class=best" if best else ""}>{v:.{digits}f}</td>'


def write_html(path: Path, title: str, models: list[dict], reference: dict, info: dict, pictures: dict) -> None:
    e = html.escape
    parts = [f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>{e(title)}</title>
<style>body{{font-family:system-ui,sans-serif;margin:24px;max-width:1400px;color:#222}}
table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}
th{{background:#f2f2f2}}td.name{{text-align:left}}td.best{{font-weight:bold;background:#e8f4e8}}
td.absent{{color:#999;text-align:center}}tr.group td{{background:#fafafa;text-align:left;font-style:italic}}
img{{max-width:100%}}video{{max-width:100%;display:block;margin:6px 0 16px}}.note{{color:#555;font-size:13px}}
</style></head><body><h1>{e(title)}</h1>
<p class="note">{e(info['generated'])} &middot; demos: {e(info['demos'])} ({info['frames']} frames in
{info['demo_count']} sequences) &middot; images compared at {info['size']} px &middot; judge: {e(info['judge'])}</p>
"""]
    if info.get("notes"):
        parts.append("<ul class=note>" + "".join(f"<li>{e(n)}</li>" for n in info["notes"]) + "</ul>")
    parts.append("<h2>Models</h2><table><tr><th>model</th><th>checkpoint</th><th>mode</th><th>step</th></tr>")
    for m in models:
        parts.append(f"<tr><td class=name>{e(m['name'])}</td><td class=name>{e(m['checkpoint'])}</td>"
                     f"<td class=name>{e(m['mode'])}</td><td>{m['step']}</td></tr>")
    parts.append("</table><h2>Metrics</h2><p class=note>Best value per row in bold; &mdash; means absent "
                 "(hover for why). The last column scores the reference renders themselves: what a perfect "
                 "translation gets from the same measurement.</p><table><tr><th>metric</th>")
    parts += [f"<th>{e(m['name'])}</th>" for m in models] + ["<th>reference renders</th></tr>"]
    group = None
    for key, label, grp, better, digits in METRICS:
        vals = [_value(m["metrics"], key) for m in models]
        if all(v is None for v in vals):
            continue
        if grp != group:
            group = grp
            parts.append(f"<tr class=group><td colspan={len(models) + 2}>{e(grp.replace('_', ' '))}</td></tr>")
        present = [v for v in vals if v is not None]
        target = (min if better == "lower" else max)(present) if len(present) > 1 else None
        parts.append(f"<tr><td class=name>{e(label)}</td>")
        for m, v in zip(models, vals, strict=True):
            parts.append(_cell(m["metrics"], m["absent"], key, grp, digits, target is not None and v == target))
        parts.append(_cell(reference, {grp: "a property of the model's outputs"}, key, grp, digits, False) + "</tr>")
    parts.append("</table>")
    for m in models:
        if m["absent"]:
            parts.append(f"<p class=note><b>{e(m['name'])}</b>: " + "; ".join(
                f"{e(k.replace('_', ' '))}: {e(v)}" for k, v in m["absent"].items()) + "</p>")
    parts.append("<h2>Plots</h2>")
    for src, caption in pictures["plots"]:
        parts.append(f'<figure><img src="{e(src)}" alt="{e(caption)}"><figcaption class=note>{e(caption)}'
                     "</figcaption></figure>")
    parts.append("<h2>Frames</h2>")
    for src, caption in pictures["grids"]:
        parts.append(f'<figure><img src="{e(src)}" alt="{e(caption)}"><figcaption class=note>{e(caption)}'
                     "</figcaption></figure>")
    parts.append("<h2>Videos</h2>")
    for src, caption in pictures["videos"]:
        parts.append(f'<p class=note>{e(caption)}</p><video src="{e(src)}" controls muted loop playsinline '
                     'preload="auto"></video>')
    parts.append(f'<p class=note>Numbers: <a href="metrics.json">metrics.json</a>, <a href="metrics.csv">'
                 f"metrics.csv</a>. Written {e(datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC'))}.</p>"
                 "</body></html>")
    fmt.write_text_atomic(path, "".join(parts))
