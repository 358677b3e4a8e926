"""Joint angles in radians <-> the [0, 1] vectors the networks see (the paper's linear transform per joint)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Task-space joint ranges of the UR10 (radians), inside its URDF limits (+-2pi, elbow +-pi). They are both the
# sampling box of random motion and the [0, 1] normalisation of every joint (the paper's linear transform "of each
# joint's limits"): +-2pi would squeeze the useful poses into a quarter of [0, 1]. The scene config's
# robot.joint_limits defaults to them (sim/config.py), and every dataset and checkpoint records the limits it used.
UR10_TASK_LIMITS: tuple[tuple[float, float], ...] = (
    (-1.4, 1.4),  # shoulder_pan: +-80 deg around the table direction (+x)
    (-2.6, 0.0),  # shoulder_lift: from leaning back, through vertical, to horizontal forward
    (-2.6, 2.6),  # elbow
    (-np.pi, np.pi),  # wrist_1
    (-np.pi, np.pi),  # wrist_2
    (-np.pi, np.pi),  # wrist_3
)


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi): the one wrapping of the project (IK solutions, joint errors)."""
    return (np.asarray(x, float) + np.pi) % (2 * np.pi) - np.pi


def angle_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a - b wrapped to [-pi, pi): a joint off by a whole turn is in the same place."""
    return wrap_angle(np.asarray(a, float) - np.asarray(b, float))


def within_limits(q: np.ndarray, lower, upper, tol: float = 1e-9) -> np.ndarray:
    """[N] (or one) bool: every joint of the frame inside [lower - tol, upper + tol]: the one limit check of the
    project (post-processing's `clamped` flag, the report's `within_limits`, `convert.py --replay`)."""
    q = np.asarray(q, float)
    return np.all((q >= np.asarray(lower, float) - tol) & (q <= np.asarray(upper, float) + tol), axis=-1)


@dataclass(frozen=True)
class JointSpace:
    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        if not (len(self.names) == len(self.lower) == len(self.upper)):
            raise ValueError(f"{len(self.names)} joint names but {len(self.lower)}/{len(self.upper)} limits")
        for n, lo, hi in zip(self.names, self.lower, self.upper, strict=True):
            if not lo < hi:
                raise ValueError(f"joint '{n}': lower limit {lo} must be below upper limit {hi}")

    @classmethod
    def from_limits(cls, names, limits) -> JointSpace:
        limits = [tuple(map(float, lim)) for lim in limits]
        if len(limits) != len(names):
            raise ValueError(f"expected {len(names)} joint limits ({', '.join(names)}), found {len(limits)}")
        return cls(tuple(names), tuple(lo for lo, _ in limits), tuple(hi for _, hi in limits))

    @property
    def dof(self) -> int:
        return len(self.names)

    def normalize(self, q: np.ndarray) -> np.ndarray:
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        return (np.asarray(q, dtype=np.float64) - lo) / (hi - lo)

    def denormalize(self, u: np.ndarray) -> np.ndarray:
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        return lo + np.asarray(u, dtype=np.float64) * (hi - lo)

    def within(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        return within_limits(q, self.lower, self.upper, tol)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    def to_dict(self) -> dict:
        return {"names": list(self.names), "lower": list(self.lower), "upper": list(self.upper)}
