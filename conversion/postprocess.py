"""From a route's per-frame joints to a trajectory the robot can execute, with every change reported per frame.

The steps, in order (`PostprocessConfig` holds every setting and why it has its default):
1. **Radians** come in from a route (conversion/route.py): the joint route maps J_E's [0, 1] outputs back through
   the checkpoint's joint limits (the inverse of the paper's linear normalisation); the pose route's IK gives them.
2. **Unwrapping.** A joint whose range spans a full turn (the UR10's wrists, +-pi) meets itself at 0 and 1: a
   wrist turning past pi shows up as a jump of almost 2 pi. Such jumps are removed (numpy's unwrap), and the
   whole joint is then shifted by whole turns so that it sits as close as it can to the middle of its range.
3. **Smoothing** along time: Savitzky-Golay (scipy) or the One Euro filter (the authors' `OneEuroFilter`
   package), or none. Savitzky-Golay is the default: it is zero-phase (no lag) on a recorded video, which a
   causal filter such as One Euro is not; One Euro is there for streams.
4. **Clamping** to the joint limits: the robot's own (its URDF's, the default) or the task ranges J_E was
   trained in. Clamped frames are flagged.
5. **Timing.** Joint speeds and accelerations, on the moves the robot executes (forward differences between
   consecutive frames, at the trajectory's timing), are checked against the robot's limits
   (speeds from its URDF, accelerations from `max_acceleration`). `timing: scale` slows the whole trajectory
   uniformly by the smallest factor that brings every frame within both limits (the path is unchanged, the
   time stamps stretch); `timing: flag` keeps the video's timing and flags the frames over a limit.
Collisions with the table are checked afterwards, on the final trajectory (`sim/stage.py`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from h2r.robot.joint_space import within_limits
from OneEuroFilter import OneEuroFilter
from scipy.signal import savgol_filter

TWO_PI = 2 * np.pi

# Per-frame flags, in the order they are reported. `no_person`, `implausible_hand` and `unreachable` are the pose
# route's (conversion/pose_route.py): no person found in the frame, a hand in the depth frames that leaps away from
# its track and back (both filled by interpolation), and a hand target the IK could not reach. `scene_mismatch` is a
# silhouette J_E's: most of what it reads stands out of its empty scene (conversion/inference.py), so the scene is
# likely not the camera's (convert.py --background).
FLAGS = ("no_person", "implausible_hand", "scene_mismatch", "unreachable", "unwrapped", "clamped", "over_velocity",
         "over_acceleration", "table_collision", "floor_collision", "pedestal_collision", "self_collision")


@dataclass
class PostprocessConfig:
    unwrap: bool = True
    smoothing: Literal["savgol", "one_euro", "none"] = "savgol"
    # Savitzky-Golay: 9 frames (0.6 s at 15 fps) fitted by a quadratic removes frame-to-frame jitter while
    # keeping a reach-and-grasp (about 1 s) intact.
    savgol_window: int = 9
    savgol_order: int = 2
    # One Euro (Casiez et al. 2012): cutoff in Hz at rest, and how fast the cutoff rises with speed (per rad/s).
    # On a 0.8 rad, 0.16 Hz motion with 0.03 rad jitter at 15 fps (tests/conversion/test_postprocess.py) these
    # cut the frame-to-frame jitter (second differences) to 31%; lower values smooth more and lag more.
    one_euro_min_cutoff: float = 1.0
    one_euro_beta: float = 1.0
    one_euro_d_cutoff: float = 1.0
    limits: Literal["robot", "task"] = "robot"
    timing: Literal["scale", "flag"] = "scale"
    velocity_scale: float = 1.0  # fraction of the robot's rated joint speeds that is allowed
    # rad/s^2 for every joint: the UR has no joint acceleration limit of its own (only torques); 10 rad/s^2 is
    # what Universal Robots' MoveIt configuration uses for time parametrisation.
    max_acceleration: float = 10.0
    clearance: float = 0.0  # metres: a frame is a collision when the robot comes closer than this

    def __post_init__(self) -> None:
        if self.savgol_window < 1 or self.savgol_window % 2 == 0:
            raise ValueError(f"savgol window must be an odd number of frames (1, 3, 5, ...), found "
                             f"{self.savgol_window}")
        if not 0 <= self.savgol_order < self.savgol_window:
            raise ValueError(f"savgol order must be from 0 to the window less one ({self.savgol_window - 1}), found "
                             f"{self.savgol_order}")
        for key in ("velocity_scale", "max_acceleration", "one_euro_min_cutoff", "one_euro_d_cutoff"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) > 0):
                raise ValueError(f"{key} must be a finite number above 0, found {getattr(self, key)}")
        for key in ("one_euro_beta", "clearance"):
            if not (math.isfinite(getattr(self, key)) and getattr(self, key) >= 0):
                raise ValueError(f"{key} must be a finite number of at least 0 (metres for clearance), found "
                                 f"{getattr(self, key)}")


@dataclass
class Trajectory:
    """Joint angles [N, dof] in radians at times [N] in seconds, with per-frame flags."""

    q: np.ndarray
    t: np.ndarray
    flags: dict[str, np.ndarray]  # name -> [N] bool
    time_scale: float = 1.0
    unwrapped_joints: list[str] | None = None
    max_velocity: np.ndarray | None = None  # [dof] rad/s reached, after timing
    max_acceleration: np.ndarray | None = None
    raw: np.ndarray | None = None  # [N, dof] radians before smoothing and clamping (after unwrapping)

    def add_flags(self, flags: dict[str, np.ndarray]) -> None:
        """A route's per-frame flags, or-ed into those post-processing raised (a route's `clamped`, the body
        mapping's target moved into the workspace, joins post-processing's joint-limit one)."""
        for name, value in flags.items():
            value = np.asarray(value, bool)
            self.flags[name] = self.flags[name] | value if name in self.flags else value.copy()

    def frame_flags(self) -> list[list[str]]:
        return [[f for f in FLAGS if f in self.flags and self.flags[f][i]] for i in range(len(self.q))]

    def flagged(self) -> dict[str, list[int]]:
        return {f: np.flatnonzero(self.flags[f]).tolist() for f in FLAGS if f in self.flags}


def unwrap(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Remove 2 pi jumps of full-turn joints, then shift each by whole turns towards the middle of its range.
    Returns (q, [N] frames where a jump was removed, the indices of the full-turn joints)."""
    q = np.array(q, float)
    jumped = np.zeros(len(q), bool)
    full_turn = [j for j in range(q.shape[1]) if upper[j] - lower[j] >= TWO_PI - 1e-6]
    for j in full_turn:
        col = np.unwrap(q[:, j], period=TWO_PI)
        jumped[1:] |= np.abs(np.diff(col - q[:, j])) > np.pi
        mid = 0.5 * (lower[j] + upper[j])
        col -= TWO_PI * np.round((np.median(col) - mid) / TWO_PI)
        q[:, j] = col
    return q, jumped, full_turn


def smooth(q: np.ndarray, fps: float, cfg: PostprocessConfig) -> np.ndarray:
    n = len(q)
    if cfg.smoothing == "none" or n < 3:
        return q.copy()
    if cfg.smoothing == "savgol":

        window = min(cfg.savgol_window, n if n % 2 else n - 1)  # odd, at most the sequence
        if window <= cfg.savgol_order:
            return q.copy()
        return savgol_filter(q, window, cfg.savgol_order, axis=0, mode="interp")

    out = np.empty_like(q)
    for j in range(q.shape[1]):
        f = OneEuroFilter(fps, cfg.one_euro_min_cutoff, cfg.one_euro_beta, cfg.one_euro_d_cutoff)
        for i in range(n):
            out[i, j] = f(float(q[i, j]), i / fps)
    return out


def derivatives(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint velocity and acceleration [N, dof] as the robot executes them: frame i's velocity is the forward
    difference to frame i + 1 (the move it makes next; the last frame holds, 0), its acceleration the change from
    the move that brought it there to the move it makes next (0 at the first frame, which starts from its own
    speed, and at the last). A central difference would be blind to a joint that alternates every frame."""
    v, a = np.zeros_like(q, dtype=float), np.zeros_like(q, dtype=float)
    if len(q) < 2:
        return v, a
    step = np.diff(q, axis=0) / dt  # [N-1] the velocity of each move between consecutive frames
    v[:-1] = step
    a[1:-1] = np.diff(step, axis=0) / dt
    return v, a


def postprocess(radians: np.ndarray, fps: float, task_limits: tuple[np.ndarray, np.ndarray],
                robot_limits: tuple[np.ndarray, np.ndarray], max_velocity: np.ndarray, names: list[str],
                cfg: PostprocessConfig) -> Trajectory:
    """A route's joints `radians` [N, dof] at `fps` -> the trajectory (steps 1-5 of the module docstring).
    `task_limits`: the route's joint ranges (a checkpoint's normalisation: full-turn joints are unwrapped towards
    their middle, and `limits: task` clamps to them); `robot_limits`: the robot's URDF limits; `max_velocity`: its
    rated joint speeds (rad/s)."""
    lo, hi = (np.asarray(a, float) for a in task_limits)
    q = np.array(radians, float)
    flags = {f: np.zeros(len(q), bool) for f in ("unwrapped", "clamped", "over_velocity", "over_acceleration")}
    unwrapped: list[str] = []
    if cfg.unwrap:
        q, flags["unwrapped"], full_turn = unwrap(q, lo, hi)
        unwrapped = [names[j] for j in full_turn]
    raw = q.copy()
    q = smooth(q, fps, cfg)
    clo, chi = (np.asarray(a, float) for a in (robot_limits if cfg.limits == "robot" else (lo, hi)))
    flags["clamped"] = ~within_limits(q, clo, chi)
    q = np.clip(q, clo, chi)
    dt = 1.0 / fps
    vmax = np.asarray(max_velocity, float) * cfg.velocity_scale
    v, a = derivatives(q, dt)
    over_v = np.abs(v) > vmax + 1e-9
    over_a = np.abs(a) > cfg.max_acceleration + 1e-9
    scale = 1.0
    if cfg.timing == "scale":
        # Time stretched by s divides speeds by s and accelerations by s^2.
        need_v = float(np.max(np.abs(v) / vmax)) if len(q) else 0.0
        need_a = float(np.sqrt(np.max(np.abs(a)) / cfg.max_acceleration)) if len(q) else 0.0
        scale = max(1.0, need_v, need_a)
        v, a = v / scale, a / scale**2
    else:
        flags["over_velocity"], flags["over_acceleration"] = np.any(over_v, axis=1), np.any(over_a, axis=1)
    t = np.arange(len(q)) * dt * scale
    return Trajectory(q, t, flags, scale, unwrapped, np.abs(v).max(0) if len(q) else v,
                      np.abs(a).max(0) if len(q) else a, raw)
