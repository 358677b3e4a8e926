"""Seeing the object: where the block stands before the grasp and after the release, from the video itself, and the
trajectory's grasp and release poses refined onto it.

    seen = find_block(frames, calib, scene, before=grasp_frame, after=release_frame)   # BlockSight or None
    tcp = refine_tcp(tcp, events, seen)                                                # then the IK again

**Finding it** (`find_block`): the block is the scene's own (the synthetic demonstrator's, `scene.block_color`,
`scene.block_size`): pixels whose colour is the block's (`colour_mask`: red well above green and blue, as its
lit faces render), grouped into connected blobs; a blob counts when the ray through its centre meets the plane of
the block's centre on the table top, and its area is within a factor of three of a block's there. Its place is the
median over the frames before the grasp (the block at its start: the person's hand reaches for it and may hide it)
and after the release (at its goal). It needs the camera (the pose route's calibration, or the joint route's render
camera). On a real video with another object nothing is found, and nothing is refined: the trajectory says
`object.seen: false`.

**Refining** (`refine_tcp`): the route's TCP misses the person's hand by a few centimetres (the pose route about
2 cm, the joint route about 10), and a two-finger grasp tolerates about 2 (bench/replay.py's shifted reference); a
place estimated a few cm high drops the block, which then tumbles. So the TCP path is moved by the offset that puts
the grasp's TCP on the seen block's centre and the release's on its seen goal (resting on the table): eased on
from the demo's start until the hand is `clear` (7 cm) above the grasp, held down to the grasp, blended into the
release's offset along the carry, held until the hand has risen `clear` above the release, and eased off by the
end, so the demo starts and ends where the route put it. While the fingers close (from the grasp until the route's
own TCP has risen 2 cm) the TCP stays on the block, and while they open on the goal: a route that jitters by a few
cm from frame to frame (the joint route) would otherwise drag the fingers off it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass
class BlockSight:
    start: np.ndarray | None  # [3] the block's centre before the grasp, world metres (None: not seen)
    goal: np.ndarray | None  # [3] after the release
    frames_seen: tuple[int, int]  # frames it was found in, before the grasp and after the release

    def to_dict(self) -> dict:
        def r(v):
            return None if v is None else [round(float(x), 4) for x in v]
        return {"start": r(self.start), "goal": r(self.goal), "frames_seen": list(self.frames_seen)}


def colour_mask(frame: np.ndarray, colour) -> np.ndarray:
    """[H, W] bool: pixels of the block's hue. The lit faces of a red block render at every brightness; what stays
    is the ratio: the dominant channel well above the other two (skin, wood and clothes of mixed colour fail it)."""
    f = frame.astype(np.int32)
    dom = int(np.argmax(colour))
    others = [c for c in range(3) if c != dom]
    ratio = min(colour[dom] / max(colour[c], 1e-3) for c in others)
    need = min(2.2, 0.5 * ratio)  # the block's own ratio, with room for shading and compression
    return (f[..., dom] > 60) & np.all([f[..., dom] > need * f[..., c] for c in others], axis=0)


def _plane_point(calib, uv: np.ndarray, z: float) -> np.ndarray | None:
    eye = calib.eye
    far = calib.backproject(np.asarray(uv, float)[None], np.ones(1))[0]
    d = far - eye
    if abs(d[2]) < 1e-9:
        return None
    s = (z - eye[2]) / d[2]
    return eye + s * d if s > 0 else None


def _outline(calib, centre: np.ndarray, size: float) -> np.ndarray:
    """The cube's outline in the image: the convex hull of its 8 projected corners (float32 [K, 1, 2])."""
    corners = centre + size / 2 * np.array([[x, y, zz] for x in (-1, 1) for y in (-1, 1) for zz in (-1, 1)])
    return cv2.convexHull(calib.project(corners).astype(np.float32))


# Where on the block the centroid of its red pixels lies, as a fraction of its height above the table: the lit top
# face fills more of the blob than the shaded sides, whose lower pixels blend into the table. 0.75 puts the block
# 1.1 cm (median) from where it stands on the built-in demos' first frames, 1.8 cm at the centre's height (0.5) and
# 2.9 cm at the top face's (1.0); the other seeds' sets agree (bench/replay.py).
CENTROID_HEIGHT = 0.75


def block_in_frame(frame: np.ndarray, calib, scene) -> np.ndarray | None:
    """The block's centre [3] in one frame (module docstring), or None."""
    mask = colour_mask(frame, scene.block_color).astype(np.uint8)
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    z = scene.table_height + CENTROID_HEIGHT * scene.block_size
    (cx, cy), (sx, sy) = scene.table_center, scene.table_size
    best = None
    for k in range(1, n):
        area = stats[k, cv2.CC_STAT_AREA]
        # pixel (i, j) covers [i, i + 1) x [j, j + 1): its centre is at + 0.5 in the camera's pixel coordinates
        p = _plane_point(calib, centroids[k] + 0.5, z)
        if p is None or abs(p[0] - cx) > sx / 2 or abs(p[1] - cy) > sy / 2:
            continue
        p = p - [0.0, 0.0, (CENTROID_HEIGHT - 0.5) * scene.block_size]  # the block's centre
        expected = max(float(cv2.contourArea(_outline(calib, p, scene.block_size))), 1.0)
        if not 1 / 3 <= area / expected <= 3:
            continue
        if best is None or area > best[0]:
            best = (area, p)
    return None if best is None else best[1]


def find_block(frames, calib, scene, before: int | None, after: int | None) -> BlockSight:
    """The block's start (median over the frames before `before`) and goal (after `after`) in `frames` (an
    iterable of RGB uint8 frames, read once)."""
    starts, goals = [], []
    for i, frame in enumerate(frames):
        in_start = before is not None and i < before
        in_goal = after is not None and i > after
        if not (in_start or in_goal):
            continue
        h, w = frame.shape[:2]
        p = block_in_frame(frame, calib.for_image(w, h), scene)
        if p is not None:
            (starts if in_start else goals).append(p)
    def median(points: list) -> np.ndarray | None:
        return np.median(np.array(points), axis=0) if points else None
    return BlockSight(median(starts), median(goals), (len(starts), len(goals)))


def guided_events(tcp: np.ndarray, seen: BlockSight, arrive_band: float = 0.01) -> list[dict]:
    """Grasp and release where the TCP [N, 3] comes to the seen block, and after that to its seen goal: the events
    when the route's own motion gives none, or gives them far from where the object is. Each is the frame the hand
    arrives: the first of the run of frames, up to the closest approach, within `arrive_band` of it."""
    def arrival(dist: np.ndarray, start: int) -> int:
        i = start + int(np.argmin(dist[start:]))
        while i > start and dist[i - 1] <= dist[i] + arrive_band:
            i -= 1
        return i

    if seen.goal is None or len(tcp) < 3:
        return []
    to_start, to_goal = (np.linalg.norm(tcp - p, axis=1) for p in (seen.start, seen.goal))
    g = arrival(to_start, 0)
    if g >= len(tcp) - 1:
        return []
    return [{"kind": "grasp", "frame": g}, {"kind": "release", "frame": arrival(to_goal, g + 1)}]


def refine_tcp(tcp: np.ndarray, events: list[dict], seen: BlockSight, clear: float = 0.07,
               hold_rise: float = 0.02, approach_frames: int = 4) -> np.ndarray:
    """The TCP path [N, 3] moved so that the grasp lands on the seen block and the release on its seen goal (module
    docstring); unchanged where an event or the block was not seen. `clear` (m): how far above the grasp (release)
    the hand is clear of the block, where the offset is reached (left behind); `hold_rise` (m): the TCP stays on
    the block from the grasp until the route's own TCP has risen this much (and on the goal after the release);
    `approach_frames`: the frames of the straight vertical approach onto the block (and the goal) from `clear`
    above it, and of the retreat straight up from it."""
    tcp = np.array(tcp, float)
    grasp = next((e["frame"] for e in events if e["kind"] == "grasp"), None)
    release = next((e["frame"] for e in events if e["kind"] == "release"), None)
    if grasp is None or release is None or seen.start is None or release <= grasp:
        return tcp
    goal = seen.goal if seen.goal is not None else tcp[release] + seen.start - tcp[grasp]
    d_grasp, d_release = seen.start - tcp[grasp], goal - tcp[release]
    n = len(tcp)

    def first_above(start: int, height: float, step: int) -> int:
        """The first frame from `start` (forwards or backwards) where the route's TCP is above `height`."""
        i = start
        while 0 <= i + step < n and tcp[i, 2] <= height:
            i += step
        return i

    a = first_above(grasp, tcp[grasp, 2] + clear, -1)  # the hand still clear above the block, before the grasp
    b = first_above(release, tcp[release, 2] + clear, 1)  # clear above the goal again, after the release
    lift = min(first_above(grasp, tcp[grasp, 2] + hold_rise, 1), release)  # the route lifts the block
    leave = min(first_above(release, tcp[release, 2] + hold_rise, 1), b)  # and leaves the goal
    offset = np.zeros((n, 3))
    offset[:a + 1] = np.linspace(0.0, 1.0, a + 1)[:, None] * d_grasp  # from the route's start, eased on
    offset[a:grasp + 1] = d_grasp
    w = np.linspace(0.0, 1.0, release - grasp + 1)[:, None]
    offset[grasp:release + 1] = (1 - w) * d_grasp + w * d_release
    offset[release:b + 1] = d_release
    offset[b:] = np.linspace(1.0, 0.0, n - b)[:, None] * d_release  # eased off back to the route's own end
    out = tcp + offset
    out[grasp:lift] = seen.start  # still on the block while the fingers close (a route's jitter would drag them)
    out[release:leave] = goal  # and on the goal while they open
    # Straight down onto the block and the goal, straight up from them: a route that comes in low would sweep the
    # fingers into the block before they close (the joint route's approach runs along the table top).
    k = max(1, int(approach_frames))
    up = np.array([0.0, 0.0, clear])
    # (where it is at the object, the object, which way in time the hand is above it, the frames it may take)
    for at, point, sign, lo, hi in ((grasp, seen.start, -1, 0, grasp), (lift - 1, seen.start, 1, lift, release),
                                    (release, goal, -1, lift, release), (leave - 1, goal, 1, leave, n)):
        for j in range(1, k + 1):
            i = at + sign * j
            if lo <= i < hi:
                out[i] = point + up * (j / k)
    return out
