"""Joint angles in radians <-> the [0, 1] vectors the networks see (the paper's linear transform per joint)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi): the one wrapping of the project (IK solutions, joint errors)."""
    return (np.asarray(x, float) + np.pi) % (2 * np.pi) - np.pi


def angle_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a - b wrapped to [-pi, pi): a joint off by a whole turn is in the same place."""
    return wrap_angle(np.asarray(a, float) - np.asarray(b, float))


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
        q = np.asarray(q)
        return np.all((q >= np.asarray(self.lower) - tol) & (q <= np.asarray(self.upper) + tol), axis=-1)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    def to_dict(self) -> dict:
        return {"names": list(self.names), "lower": list(self.lower), "upper": list(self.upper)}
