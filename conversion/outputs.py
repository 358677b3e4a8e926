"""What conversion writes, and reading a trajectory back for `--replay`.

Each converted sequence gets one folder, built under a hidden temporary name and renamed into place when whole
(an existing folder of the same name is replaced only then), so an interrupted conversion never leaves a
half-written result:

    trajectory.csv    time_s, one column per joint (radians, named as the robot names them), gripper, flags
    trajectory.json   joint names and limits, fps, source, checkpoint identity and config, settings, per-frame
                      flags, the trajectory itself, the gripper (state, events, the object's pick and place
                      points) and J_E's raw outputs
    trajectory.npy    [N, dof + 1] float64: the joints in radians, then the gripper (0 open .. 1 closed)
    trajectory.png    each joint over time: J_E's output (unwrapped) and the final trajectory, flagged frames shaded
    G.mp4, J.mp4      G(x) and J(x) = J_D(J_E(x)) (H.264)
    render.mp4        the trajectory executed by the robot in PyBullet (kinematic, the fingers at the gripper state)
    replay.mp4/.json  the same executed in physics with a free block (conversion/replay.py; --demo.replay=false: not)
    side_by_side.mp4  input | G(x) | J(x) | re-render, labelled
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
from collections.abc import Iterator
from glob import escape as glob_escape
from pathlib import Path

import cv2
import numpy as np
from h2r.datasets import format as fmt
from h2r.datasets.video import check_fps

KIND = "h2r_trajectory"
# 2: the gripper (trajectory.json `gripper`, `events`, `object`; a csv column; the .npy's last column). Version 1
# (joints only) is still read, with no gripper.
FORMAT_VERSION = 2
READS = (1, 2)
GRIPPER = "gripper"  # the gripper's column name in trajectory.csv and the LeRobot export


class TrajectoryError(ValueError):
    """A trajectory file that cannot be replayed: names the file and what is wrong."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_dead_temporaries(folder: Path, name: str | None = None) -> None:
    """The `.<name>.tmp-PID` and `.<name>.old-PID` entries of `folder` (every name's, or `name`'s) that a killed run
    left: their PID is no live process. Called as a run starts writing there (conversion, the report)."""
    pattern = f".{glob_escape(name)}.*-*" if name else ".*.*-*"
    for stale in Path(folder).glob(pattern):
        head, _, pid = stale.name.rpartition("-")
        kind = head.rpartition(".")[2]
        pid = pid.split(".")[0]  # a temporary file keeps its suffix: .x.tmp-123.png
        if kind in ("tmp", "old") and pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            if stale.is_dir() and not stale.is_symlink():
                shutil.rmtree(stale, ignore_errors=True)
            else:
                stale.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_folder(final: Path) -> Iterator[Path]:
    """Yield a temporary sibling of `final` to fill; on success it replaces `final`, on failure it is removed."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    remove_dead_temporaries(final.parent, final.name)
    tmp = final.with_name(f".{final.name}.tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = final.with_name(f".{final.name}.old-{os.getpid()}")
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    shutil.rmtree(old, ignore_errors=True)


def trajectory_csv(t: np.ndarray, q: np.ndarray, names: list[str], frame_flags: list[list[str]],
                   gripper: np.ndarray) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["time_s", *names, GRIPPER, "flags"])
    for ti, qi, gi, fl in zip(t, q, gripper, frame_flags, strict=True):
        w.writerow([f"{ti:.6f}", *(f"{v:.6f}" for v in qi), f"{gi:.3f}", ";".join(fl)])
    return buf.getvalue()


def write_trajectory(folder: Path, meta: dict, t: np.ndarray, q: np.ndarray, frame_flags: list[list[str]],
                     gripper: np.ndarray) -> None:
    """trajectory.csv, .json and .npy of joints `q` [N, dof] (radians) and the gripper state [N] (0..1) at times
    `t` [N]; `meta` holds the rest of trajectory.json (the gripper's events and object among it)."""
    names = meta["joints"]["names"]
    gripper = np.asarray(gripper, float)
    fmt.write_text_atomic(folder / "trajectory.csv", trajectory_csv(t, q, names, frame_flags, gripper))
    body = {"kind": KIND, "format_version": FORMAT_VERSION, **meta, "frames": len(q),
            "time_s": [round(float(v), 6) for v in t], "joints_rad": np.round(q, 6).tolist(),
            GRIPPER: np.round(gripper, 3).tolist(), "frame_flags": frame_flags}
    fmt.write_json_atomic(folder / "trajectory.json", body)
    tmp = folder / ".trajectory.npy.tmp"
    with open(tmp, "wb") as f:  # a file object, or np.save would append .npy to the temporary name
        np.save(f, np.concatenate([np.asarray(q, np.float64), gripper[:, None]], axis=1))
    os.replace(tmp, folder / "trajectory.npy")


def _gripper_column(values, n: int, path: Path) -> np.ndarray:
    g = np.asarray(values, float) if values is not None else None
    if g is None:
        return None
    if g.shape != (n,) or not np.all(np.isfinite(g)) or g.min() < 0 or g.max() > 1:
        raise TrajectoryError(f"{path}: expected the gripper as one number from 0 (open) to 1 (closed) per frame "
                              f"({n}), found shape {list(g.shape)}"
                              + (f", range [{np.nanmin(g):g}, {np.nanmax(g):g}]" if g.size else ""))
    return g


def read_trajectory(path: Path, fps: float | None = None, dof: int | None = None) -> dict:
    """{"q" [N, dof], "gripper" [N] or None, "fps", "names", "robot", "scene" (None where unknown), "source"} from
    trajectory.json, a CSV with a time_s column, one column per joint and optionally `gripper`, or an .npy of
    [N, dof] radians or [N, dof + 1] with the gripper last (which needs `fps`; `dof` tells the two apart)."""
    path = Path(path)
    if path.is_dir():
        path = path / "trajectory.json"
    if not path.is_file():
        raise TrajectoryError(f"{path}: expected a trajectory (.json, .csv or .npy), found nothing")
    suffix = path.suffix.lower()
    if suffix == ".json":
        try:
            d = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise TrajectoryError(f"{path}: not readable JSON ({exc})") from exc
        if not isinstance(d, dict) or d.get("kind") != KIND:
            raise TrajectoryError(f"{path}: expected a trajectory written by convert.py (kind '{KIND}'), found "
                                  f"{d.get('kind') if isinstance(d, dict) else type(d).__name__!r}")
        if d.get("format_version") not in READS:
            raise TrajectoryError(f"{path}: trajectory format_version {d.get('format_version')!r}, this version "
                                  f"reads {' and '.join(map(str, READS))}")
        missing = [k for k in ("joints_rad", "joints", "fps") if k not in d]
        names = d.get("joints", {}).get("names") if isinstance(d.get("joints"), dict) else None
        if missing or not isinstance(names, list):
            raise TrajectoryError(f"{path}: expected the keys joints_rad, joints (with names) and fps of a "
                                  f"convert.py trajectory; missing {missing or ['joints.names']}")
        try:
            q = np.asarray(d["joints_rad"], float)
            file_fps = check_fps(d["fps"], f"{path}: fps")
        except (TypeError, ValueError) as exc:
            raise TrajectoryError(f"{path}: joints_rad must be [frames, joints] numbers and fps a frame rate ({exc})"
                                  ) from exc
        out = {"q": q, "fps": fps or file_fps, "names": list(names), "robot": d.get("robot"), "source": str(path),
               "scene": d.get("scene"), "meta": d,
               "gripper": _gripper_column(d.get(GRIPPER), len(q) if q.ndim else 0, path)}
    elif suffix == ".csv":
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
        if not rows or rows[0][:1] != ["time_s"]:
            raise TrajectoryError(f"{path}: expected a CSV whose header starts with time_s and then names the "
                                  f"joints, found {rows[0][:3] if rows else 'an empty file'}")
        header = rows[0]
        names = [h for h in header[1:] if h not in ("flags", GRIPPER)]
        g_col = header.index(GRIPPER) if GRIPPER in header else None
        try:
            table = np.array([[float(v) for v in r[1:1 + len(names)]] for r in rows[1:]], float)
            times = np.array([float(r[0]) for r in rows[1:]], float)
            grip = [float(r[g_col]) for r in rows[1:]] if g_col is not None else None
        except (ValueError, IndexError) as exc:
            raise TrajectoryError(f"{path}: expected numbers in every time and joint column ({exc})") from exc
        dts = np.diff(times)
        if fps is None and (len(times) < 2 or np.any(dts <= 0)):
            raise TrajectoryError(f"{path}: time_s must increase from row to row (or give --fps=N)")
        try:
            rate = fps or check_fps(1.0 / np.median(dts), f"{path}: the rate its time_s column gives")
        except ValueError as exc:
            raise TrajectoryError(str(exc)) from exc
        out = {"q": table, "fps": rate, "names": names, "robot": None,
               "source": str(path), "scene": None, "gripper": _gripper_column(grip, len(table), path)}
    elif suffix == ".npy":
        if fps is None:
            raise TrajectoryError(f"{path}: an .npy trajectory holds no timing; give --fps=N")
        try:
            q = np.load(path, allow_pickle=False)
        except ValueError as exc:
            raise TrajectoryError(f"{path}: not a readable .npy array ({exc})") from exc
        q = np.asarray(q, float)
        grip = None
        if dof is not None and q.ndim == 2 and q.shape[1] == dof + 1:  # the gripper's column last
            q, grip = q[:, :dof], _gripper_column(q[:, dof], len(q), path)
        out = {"q": q, "fps": fps, "names": None, "robot": None, "source": str(path), "scene": None,
               "gripper": grip}
    else:
        raise TrajectoryError(f"{path}: expected a trajectory .json, .csv or .npy, found '{suffix}'")
    q = out["q"]
    if q.ndim != 2 or len(q) == 0:
        raise TrajectoryError(f"{path}: expected a non-empty [frames, joints] array of angles, found shape "
                              f"{list(q.shape)}")
    bad = np.argwhere(~np.isfinite(q))
    if len(bad):
        i, j = (int(v) for v in bad[0])
        joint = out["names"][j] if out["names"] is not None and j < len(out["names"]) else f"column {j}"
        raise TrajectoryError(f"{path}: frame {i}, {joint}: expected a finite angle in radians, found {q[i, j]} "
                              f"({len(bad)} such values in all)")
    if out["names"] is not None and q.shape[1] != len(out["names"]):
        raise TrajectoryError(f"{path}: {len(out['names'])} joint names but {q.shape[1]} columns")
    return out


# -- pictures ----------------------------------------------------------------------------------------------------
def panel(image: np.ndarray, height: int, label: str) -> np.ndarray:
    """`image` resized to `height` (keeping its aspect), with `label` written in its top-left corner."""
    h, w = image.shape[:2]
    width = max(1, round(w * height / h))
    interp = cv2.INTER_AREA if h > height else cv2.INTER_NEAREST
    out = np.ascontiguousarray(cv2.resize(image, (width, height), interpolation=interp))
    scale = max(0.35, height / 400)
    (tw, th), base = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    cv2.rectangle(out, (0, 0), (tw + 6, th + base + 6), (0, 0, 0), -1)
    cv2.putText(out, label, (3, th + 3), cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def side_by_side(frames: dict[str, np.ndarray], height: int = 256) -> np.ndarray:
    """Labelled panels, left to right, at one height."""
    return np.concatenate([panel(img, height, label) for label, img in frames.items()], axis=1)


def plot_trajectory(path: Path, t: np.ndarray, raw: np.ndarray, q: np.ndarray, names: list[str],
                    flags: dict[str, np.ndarray], limits: tuple[np.ndarray, np.ndarray], title: str) -> None:
    """One panel per joint: J_E's output and the final trajectory against time (s, the trajectory's own clock),
    the joint limits dashed, and frames with any flag shaded."""
    import matplotlib  # plots only: matplotlib is slow to import, and only the pictures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # plots only

    n = len(names)
    cols = 2 if n > 3 else 1
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 1.9 * rows + 0.6), sharex=True, squeeze=False)
    any_flag = np.zeros(len(q), bool)
    for f in flags.values():
        any_flag |= f
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    for j, ax in enumerate(axes.flat):
        if j >= n:
            ax.axis("off")
            continue
        for i in np.flatnonzero(any_flag):
            ax.axvspan(t[i] - dt / 2, t[i] + dt / 2, color="tab:red", alpha=0.15, lw=0)
        ax.plot(t, raw[:, j], color="0.6", lw=1, label="J_E (unwrapped)")
        ax.plot(t, q[:, j], color="tab:blue", lw=1.5, label="trajectory")
        low, high = min(q[:, j].min(), raw[:, j].min()), max(q[:, j].max(), raw[:, j].max())
        span = max(high - low, 0.1)
        for lim in (limits[0][j], limits[1][j]):
            if low - span <= lim <= high + span:  # a limit far from the motion would squash the plot
                ax.axhline(lim, color="k", ls="--", lw=0.8)
        ax.set_ylabel(f"{names[j]}\n(rad)", fontsize=8)
        ax.tick_params(labelsize=7)
    axes.flat[0].legend(fontsize=7, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=8)
    flagged = int(any_flag.sum())
    fig.suptitle(f"{title}: {len(q)} frames" + (f", {flagged} flagged (shaded)" if flagged else ", none flagged"),
                 fontsize=9)
    fig.tight_layout()
    fmt.save_figure_atomic(fig, path, dpi=110)
    plt.close(fig)
