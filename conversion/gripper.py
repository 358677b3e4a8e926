"""The gripper, the seventh output of every route: a state per frame (0 open .. 1 closed), grasp / release events,
and the object's pick and place points.

    track = from_motion(tcp)                        # any route: the TCP's own motion (the fallback of every route)
    track = from_phases(truth["phase"], hand)       # the demos' ground truth (evaluation, the instrument check)
    f1, timing = event_f1(track.events, truth_track.events, tolerance=3)

**The motion rule** (`from_motion`, the estimate every route gives today): a pick-and-place hand comes down to
the object, pauses while it closes, carries it up and over, comes down again, pauses while it opens, and leaves.
So the TCP's height has two deep valleys: low points it rises from by at least `prominence` (3 cm) on both sides.
The two deepest, in time, are the pick and the place (each visit's own depth: a route may put the place a few cm
higher than the pick, so no one height threshold serves both); each event is the frame the hand arrives, the first
of the valley within `arrive_band` (1 cm) of its bottom. The state is closed from the grasp to the release. Where
fewer than two valleys exist, no event is given (the state stays open) and the track says so. It needs only the
TCP, so it serves the joint route (its trajectory's TCP), the pose route (synthetic estimator or MediaPipe) and a
video with no hand visible alike; it knows nothing of the hand's own shape, and a demo that goes down low for
another reason misleads it (docs/method.md).

**The truth** (`from_phases`): the demonstrator closes its hand when the grasp phase begins and opens it when the
hand arrives at the goal (the start of the release pause, the last part of the place phase); the block is
carried between them (render/human_demos.py).

Events are `{"kind": "grasp"|"release", "frame", "time_s", "tcp"}`; the grasp's TCP is where the object was
picked, the release's where it was placed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from h2r.datasets.format import PHASES  # the demonstrator's phases, as truth.npz indexes them

# How each source estimates the gripper (recorded in trajectory.json's `gripper_estimate`).
METHODS = {
    "motion": "the TCP's own motion: closed from its arrival at the first of its two deepest height valleys (the pick) "
              "to its arrival at the second (the place); conversion/gripper.py from_motion",
    "object": "the object seen in the video: closed from the TCP's closest approach to the block's start to its "
              "closest approach, after that, to where the block ends; conversion/object_sight.py guided_events",
    "truth": "the demonstrator's phases (ground truth): closed from the grasp phase to the hand's arrival at the goal",
}


@dataclass
class GripperTrack:
    """A gripper state per frame and the events that change it."""

    state: np.ndarray  # [N] float, 0 open .. 1 closed
    events: list[dict] = field(default_factory=list)
    source: str = "motion"  # how it was estimated: "motion", "truth", ...
    note: str = ""  # why no events were found, where none were

    def events_at(self, t: np.ndarray, tcp: np.ndarray | None) -> list[dict]:
        """The events with `time_s` from the trajectory's clock `t` [N] and the TCP [N, 3] there."""
        out = []
        for e in self.events:
            i = e["frame"]
            out.append({"kind": e["kind"], "frame": int(i), "time_s": round(float(t[i]), 6),
                        "tcp": None if tcp is None else [round(float(v), 5) for v in tcp[i]]})
        return out

    def object_points(self, tcp: np.ndarray) -> dict:
        """{"pick": TCP at the grasp, "place": TCP at the release} (None where that event is missing)."""
        out = {"pick": None, "place": None}
        for e in self.events:
            key = "pick" if e["kind"] == "grasp" else "place"
            if out[key] is None or key == "place":
                out[key] = [round(float(v), 5) for v in tcp[e["frame"]]]
        return out


def guided_track(tcp: np.ndarray, events: list[dict]) -> GripperTrack:
    """A track from events the object gave (conversion/object_sight.py guided_events)."""
    return GripperTrack(state_from_events(len(tcp), events), events, "object")


def state_from_events(n: int, events: list[dict]) -> np.ndarray:
    """[N] 0/1: closed from each grasp's frame up to the next release's frame (open from the release on)."""
    state = np.zeros(n)
    closed_from = None
    for e in sorted(events, key=lambda e: e["frame"]):
        if e["kind"] == "grasp" and closed_from is None:
            closed_from = e["frame"]
        elif e["kind"] == "release" and closed_from is not None:
            state[closed_from:e["frame"]] = 1.0
            closed_from = None
    if closed_from is not None:
        state[closed_from:] = 1.0
    return state


def from_phases(phase: np.ndarray, hand: np.ndarray, arrive_m: float = 0.002) -> GripperTrack:
    """The demonstrator's gripper: closed from the first grasp-phase frame until the hand arrives at the goal
    (within `arrive_m` of its final place-phase position)."""
    phase = np.asarray(phase)
    grasp = np.flatnonzero(phase == PHASES.index("grasp"))
    place = np.flatnonzero(phase == PHASES.index("place"))
    if not len(grasp) or not len(place):
        return GripperTrack(np.zeros(len(phase)), [], "truth", "no grasp or place phase (random motion)")
    end = np.asarray(hand[place[-1]], float)
    arrived = [i for i in place if np.linalg.norm(np.asarray(hand[i], float) - end) <= arrive_m]
    events = [{"kind": "grasp", "frame": int(grasp[0])}, {"kind": "release", "frame": int(arrived[0])}]
    return GripperTrack(state_from_events(len(phase), events), events, "truth")


def from_motion(tcp: np.ndarray, prominence: float = 0.03, arrive_band: float = 0.01) -> GripperTrack:
    """The gripper from the TCP's motion [N, 3] (world metres, one row per frame; module docstring). `prominence`:
    how far (m) the TCP must rise on both sides of a low point for it to count as a visit down to the object;
    `arrive_band`:
    the hand has arrived once within this height of the visit's lowest point."""
    from scipy.signal import find_peaks  # the motion rule only

    tcp = np.asarray(tcp, float)
    n = len(tcp)
    if n < 3:
        return GripperTrack(np.zeros(n), [], "motion", "too few frames")
    z = tcp[:, 2]
    # The ends count as high: a demo that starts or ends down at the table still has its visits bounded.
    padded = np.r_[z.max(), z, z.max()]
    valleys, props = find_peaks(-padded, prominence=prominence)
    valleys, prom = valleys - 1, props["prominences"]
    if len(valleys) < 2:
        return GripperTrack(np.zeros(n), [], "motion",
                            f"the TCP comes down {len(valleys)} time(s) (by {prominence * 100:.0f} cm or more); a "
                            "pick and a place need two")
    pick, place = sorted(valleys[np.argsort(prom)[-2:]])  # the two deepest visits, in time

    def arrival(v: int) -> int:
        i = v
        while i > 0 and z[i - 1] <= z[v] + arrive_band:
            i -= 1
        return int(i)

    events = [{"kind": "grasp", "frame": arrival(pick)}, {"kind": "release", "frame": arrival(place)}]
    return GripperTrack(state_from_events(n, events), events, "motion")


def event_f1(pred: list[dict], truth: list[dict], tolerance: int = 3) -> dict:
    """Precision, recall and F1 of predicted events against true ones: a prediction counts when a true event of
    the same kind lies within `tolerance` frames (each true event matched once); `timing_frames` are the
    matched events' |frame difference|."""
    used, tp, timing = set(), 0, []
    for e in pred:
        best = None
        for k, g in enumerate(truth):
            d = abs(e["frame"] - g["frame"])
            if k not in used and g["kind"] == e["kind"] and d <= tolerance and (best is None or d < best[1]):
                best = (k, d)
        if best is not None:
            used.add(best[0])
            tp += 1
            timing.append(best[1])
    precision = tp / len(pred) if pred else (1.0 if not truth else 0.0)
    recall = tp / len(truth) if truth else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"precision": precision, "recall": recall, "f1": f1, "matched": tp, "predicted": len(pred),
            "true": len(truth), "timing_frames": timing}
