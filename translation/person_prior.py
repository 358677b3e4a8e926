"""A person's shape without a human label: silhouettes of the person's own body with an arm drawn to a known point.

J_E reads silhouettes, and a reader trained on the robot's alone reads a person's hand 17-19 cm off: the crossing
from the robot's shape to a person's, not the silhouettes, is what it misses (a reader trained on labelled person
silhouettes reads them at 4-5 cm; docs/results.md). This module makes labelled silhouettes that look like the
person, from two things the joint route has without human labels:
- the person's **static body** (`static_body`): the pixels set in at least half of an unlabelled video's
  silhouettes, the torso and head that hardly move;
- a **drawn arm** (`StickPerson.draw(..., arm_only=True)`): two thick segments of a person's proportions from a
  shoulder to the robot frame's TCP, the robot erased from its frame by its render mask;
- with `lean`, a **leant trunk** (`PersonPrior(lean=True)`): the static body's upper half turned about the hips
  towards the TCP, as far as an arm of ARM_REACH of the person's height needs (`lean_in`, at most LEAN_MAX), the
  height read from the static body's top row (`body_height`), and the arm drawn from the leant shoulder (the
  static body's upper half turned in the image as a flat cut-out in the person's frontal plane would turn).
The robot frame's joints are the label: the robot reaches where the drawn hand is. The person is assumed to stand
where the scene says (`human.stand_position`, the robot base's place by default), and (upright) to be 1.60-1.88 m
tall.
`loss.robot_label_person` mixes such frames into J_E's robot labels (translation/train_data.py).
"""

from __future__ import annotations

import warnings

import cv2
import numpy as np
from h2r.datasets.transforms import depth_code

# The shoulder the arm is drawn from, for a person facing +x (the table): the right is -y; "either" draws one of them.
ARMS = {"either": 0, "right": -1, "left": 1}
STATIC_SHARE = 0.5  # a pixel set in at least this share of a video's silhouettes is the body's
STATIC_MIN_FRAMES = 10  # fewer frames than this say too little about what stays still
ARM_REACH = 0.38  # shoulder to the middle of the palm, as a share of the body's height (upper arm, forearm, hand)
LEAN_MAX = np.radians(45)  # the most a person leans in from the hips to reach
ARM_DEPTH_PIECES = 6  # a drawn limb segment's depth: this many pieces, each at one depth
def twist_in(neck: np.ndarray, shoulder: np.ndarray, hand: np.ndarray, most: float) -> np.ndarray:
    """`shoulder` turned about the vertical through `neck` towards `hand` (horizontally) by up to `most` radians: a
    person reaching turns the trunk so that the reaching shoulder comes forward, before (and as well as) leaning in."""
    s, d = (shoulder - neck) * [1, 1, 0], (hand - neck) * [1, 1, 0]
    gap = np.arctan2(s[0] * d[1] - s[1] * d[0], s @ d)  # signed angle from the shoulder's side to the hand
    a = np.clip(gap, -most, most)
    c, n = np.cos(a), np.sin(a)
    return neck + np.array([c * s[0] - n * s[1], n * s[0] + c * s[1], shoulder[2] - neck[2]])


def body_height(body: np.ndarray, camera, stand: np.ndarray) -> float:
    """The height in metres (1.5-2.0) of a person standing at `stand` whose static body (bool [H, W], at the camera's
    size) reaches up to its top row; 1.75 for an empty body."""
    rows = np.flatnonzero(body.any(1))
    if not rows.size:
        return 1.75
    z = np.linspace(1.5, 2.0, 51)
    v = camera.project(np.asarray(stand, float) + z[:, None] * [0, 0, 1])[:, 1]
    return float(z[np.argmin(np.abs(v - rows[0]))])


def lean_in(hip: np.ndarray, shoulder: np.ndarray, hand: np.ndarray, reach: float,
            most: float = LEAN_MAX, extra: float = 0.0) -> np.ndarray:
    """The rotation [3, 3] about the hips that tilts the trunk towards `hand` (horizontally) by the least angle, up
    to `most` (radians), that brings `shoulder` within `reach` of it, plus `extra` (up to `most` again): near hands
    need none, far ones a lean, as people do."""
    d = (hand - hip) * [1, 1, 0]
    d = d / max(np.linalg.norm(d), 1e-9)
    k = np.cross([0.0, 0.0, 1.0], d)  # tilting +z towards d
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])

    def tilt(a):
        return np.eye(3) + np.sin(a) * kx + (1 - np.cos(a)) * kx @ kx

    angles = np.linspace(0, most, 31)
    gaps = np.array([np.linalg.norm(hip + tilt(a) @ (shoulder - hip) - hand) for a in angles])
    within = np.flatnonzero(gaps <= reach)
    a = angles[within[0]] if within.size else angles[np.argmin(gaps)]
    return tilt(min(a + extra, most))


def static_body(silhouettes: np.ndarray) -> np.ndarray:
    """bool [H, W]: the pixels set in at least STATIC_SHARE of one video's silhouettes (bool or uint8 [T, H, W])."""
    return np.asarray(silhouettes > 0).mean(0) >= STATIC_SHARE


def static_depth(silhouettes: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """float32 [H, W]: the static body's depth, per pixel the median (metres) of one video's depth frames [T, H, W]
    over the frames whose silhouette (bool or uint8 [T, H, W]) holds it; NaN where none does."""
    on = np.asarray(silhouettes > 0) & np.isfinite(depth)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN pixels: NaN, as said
        return np.nanmedian(np.where(on, depth, np.nan), axis=0).astype(np.float32)


class StickPerson:
    """Draws a person of random height, lean and elbow bend as thick lines into a silhouette (uint8 [H, W], 255 on
    0), its hand at a given world point; `camera` is the scene camera at the silhouette's size (sim.camera.Camera),
    `stand` the world point between the feet."""

    def __init__(self, camera, stand: np.ndarray, arm: str = "either"):
        if arm not in ARMS:
            raise ValueError(f"the person's reaching arm is one of {list(ARMS)}, found {arm!r}")
        self.cam, self.stand, self.arm = camera, np.asarray(stand, float), arm

    def _px_per_m(self, at: np.ndarray) -> float:
        a, b = self.cam.project(np.stack([at, at + [0, 0.1, 0]]))
        return float(np.linalg.norm(a - b) / 0.1)

    def stance(self, h: float, rng: np.random.Generator) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
        """Where a person `h` m tall stands (world, up to 5 cm off `stand`), the reaching shoulder's side offset (m,
        +y left), and the hips' and the neck's points, the trunk upright."""
        c = self.stand + [rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 0]
        side = (rng.choice([-1, 1]) if self.arm == "either" else ARMS[self.arm]) * 0.18 * h / 1.75
        return c, side, c + [0, 0, 0.53 * h], c + [0, 0, 0.82 * h]

    @staticmethod
    def elbow(shoulder: np.ndarray, hand: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A bent elbow between a shoulder and a hand (world): their midpoint, up to 15 cm lower."""
        return 0.5 * (shoulder + hand) + [0, 0, -rng.uniform(0, 0.15)]

    def draw_arm(self, img: np.ndarray, shoulder: np.ndarray, hand: np.ndarray, elbow: np.ndarray,
                 px_per_m: float, beyond: float = 0.0, depth: np.ndarray | None = None) -> np.ndarray:
        """An upper arm and a forearm (9 and 8 cm thick at `px_per_m`) through three world points, into `img`; with
        `beyond` (m), the hand goes on past `hand` (the palm's middle) along the forearm by that much, 6 cm thick.
        With `depth` (float [H, W], inf where nothing is drawn), the arm's depth along the camera's axis goes there
        too: each segment in ARM_DEPTH_PIECES pieces, each at its middle's depth less the limb's half thickness (the
        camera sees the near surface), nearer pieces over farther ones."""
        ends = [shoulder, elbow, hand]
        if beyond > 0:
            ends.append(hand + beyond * (hand - elbow) / max(np.linalg.norm(hand - elbow), 1e-9))
        px = [tuple(int(round(v)) for v in uv) for uv in self.cam.project(np.stack(ends))]
        widths = (0.09, 0.08, 0.06)
        for a, b, m in zip(px, px[1:], widths):  # noqa: B905 (the widths outnumber the segments)
            cv2.line(img, a, b, 255, max(1, int(round(m * px_per_m))))
        if depth is not None:
            t = (np.arange(ARM_DEPTH_PIECES + 1) / ARM_DEPTH_PIECES)[:, None]
            pieces = []
            for a, b, m in zip(ends, ends[1:], widths):  # noqa: B905
                pts = a + t * (b - a)
                uv = self.cam.project(pts)
                z = self.cam.depth(0.5 * (pts[1:] + pts[:-1])) - m / 2
                pieces += [(z[k], uv[k], uv[k + 1], m) for k in range(ARM_DEPTH_PIECES)]
            for z, a, b, m in sorted(pieces, key=lambda q: -q[0]):  # 2 px thicker: they cover the drawn arm
                cv2.line(depth, tuple(int(round(v)) for v in a), tuple(int(round(v)) for v in b), float(z),
                         max(1, int(round(m * px_per_m))) + 2)
        return img

    def draw(self, img: np.ndarray, hand: np.ndarray, rng: np.random.Generator, arm_only: bool = False,
             depth: np.ndarray | None = None) -> np.ndarray:
        """`img` (changed in place and returned) with the person drawn in reaching `hand`; `arm_only`: the reaching
        arm alone, shoulder to hand; `depth`: the reaching arm's depth drawn there too (`draw_arm`)."""
        r = rng
        h = r.uniform(1.6, 1.88)
        c, side, hip, neck = self.stance(h, r)
        scale = self._px_per_m(c + [0, 0, 1.0])
        neck = neck + r.uniform(0, 0.25) * (hand - neck) * [1, 1, 0]  # the torso leans towards the hand a little
        reach, other = neck + [0, side, -0.02], neck - [0, side, 0.02]
        elbow = self.elbow(reach, hand, r)
        named = {"hip": hip, "neck": neck, "head": neck + [0, 0, 0.11 * h], "other": other,
                 "foot_l": c + [0, 0.1, 0], "foot_r": c + [0, -0.1, 0],
                 "other_hand": other + [0.05, 0, -0.55 * h / 1.75]}
        uv = dict(zip(named, self.cam.project(np.stack(list(named.values()))), strict=True))

        def pt(k):
            return tuple(int(round(v)) for v in uv[k])

        def width(m):
            return max(1, int(round(m * scale)))

        limbs = [] if arm_only else [("hip", "neck", 0.32), ("hip", "foot_l", 0.13), ("hip", "foot_r", 0.13),
                                     ("other", "other_hand", 0.09)]
        if not arm_only:
            cv2.circle(img, pt("head"), width(0.1), 255, -1)
        for a, b, m in limbs:
            cv2.line(img, pt(a), pt(b), 255, width(m))
        self.draw_arm(img, reach, hand, elbow, scale, depth=depth)
        return img


class PersonPrior:
    """Labelled person-like silhouettes from robot frames: `frame(silhouette, robot_mask, tcp, rng)` erases the robot,
    lays one of `bodies` (static_body of each unlabelled person video) and draws an arm to the TCP.

    With `depths` (static_depth of each video) and `depth_range`, the silhouettes carry their depth in the third
    channel (datasets.transforms.Silhouette): the robot's erased, the body's laid in (its leant part moved along the
    camera's axis as the lean moves it), the arm's drawn at the depth of its world points."""

    def __init__(self, bodies: list[np.ndarray], camera, stand: np.ndarray, arm: str = "either", lean: bool = False,
                 reach: float = ARM_REACH, lean_max: float = LEAN_MAX, lean_extra: float = 0.0,
                 hand_beyond: float = 0.0, twist_max: float = 0.0, depths: list[np.ndarray] | None = None,
                 depth_range: tuple[float, float] | None = None):
        if not bodies:
            raise ValueError("the person prior needs the static body of at least one person video")
        if (depths is None) != (depth_range is None) or (depths is not None and len(depths) != len(bodies)):
            raise ValueError("the person prior's depth needs one static depth per body and the depth range")
        self.depths, self.depth_range = depths, depth_range
        self.bodies, self.person, self.lean = bodies, StickPerson(camera, stand, arm), lean
        # With lean: the arm's reach (share of the height), the most lean, and up to how much more than the reach
        # needs (radians, drawn per frame: people lean in a little for near hands too).
        self.reach, self.lean_max, self.lean_extra = reach, lean_max, lean_extra
        self.hand_beyond = hand_beyond  # with lean: how far (m) the drawn hand goes on past the TCP (fingers)
        self.twist_max = twist_max  # with lean: the most (radians) the trunk turns the reaching shoulder to the hand
        self.heights = [body_height(b, camera, stand) for b in bodies] if lean else None

    def frame(self, silhouette: np.ndarray, robot_mask: np.ndarray, tcp: np.ndarray,
              rng: np.random.Generator) -> np.ndarray:
        """uint8 [H, W, 3] silhouette (white on black, the robot frame's) -> the person's body with a drawn arm
        whose hand is at `tcp` (world), everything else of the frame kept."""
        img = np.ascontiguousarray(silhouette[..., 0]).copy()
        img[robot_mask] = 0
        k = int(rng.integers(len(self.bodies)))
        body = self.bodies[k]
        if body.shape != img.shape:
            body = cv2.resize(body.astype(np.uint8), img.shape[::-1], interpolation=cv2.INTER_NEAREST) > 0
        trunk, arm = np.zeros_like(img), np.zeros_like(img)  # the body laid in, and the arm drawn
        # With depth: the body's depth (metres; NaN none) and the arm's (inf where not drawn), laid in beside them
        trunk_z = arm_z = None
        if self.depths is not None:
            trunk_z = np.full(img.shape, np.nan, np.float32)
            arm_z = np.full(img.shape, np.inf, np.float32)
            body_z = self.depths[k]
            if body_z.shape != img.shape:
                body_z = cv2.resize(body_z, img.shape[::-1], interpolation=cv2.INTER_NEAREST)
        if self.lean:
            self._leaning(trunk, arm, body, self.heights[k], np.asarray(tcp, float), rng,
                          None if trunk_z is None else (trunk_z, arm_z, body_z))
        else:
            trunk[body] = 255
            self.person.draw(arm, np.asarray(tcp, float), rng, arm_only=True, depth=arm_z)
            if trunk_z is not None:
                trunk_z[body] = body_z[body]
        np.maximum(img, np.maximum(trunk, arm), out=img)
        out = np.repeat(img[..., None], 3, axis=-1)
        if self.depths is not None:
            code = np.where(robot_mask, 0, silhouette[..., 2])  # what else the frame shows keeps its depth
            near, far = self.depth_range
            trunk_code = np.where(trunk > 0, depth_code(trunk_z, near, far), 0)
            arm_code = np.where(arm > 0, depth_code(np.where(np.isfinite(arm_z), arm_z, np.nan), near, far), 0)
            out[..., 2] = np.maximum(code, np.maximum(trunk_code, arm_code))  # nearer is brighter: the nearest
        return out

    def _leaning(self, img: np.ndarray, arm: np.ndarray, body: np.ndarray, h: float, hand: np.ndarray, rng,
                 depth: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> None:
        """Lays `body` (a person `h` m tall) into `img` with its trunk leant in as far as the hand needs (lean_in),
        and draws the arm from the leant shoulder into `arm`: the static body's pixels above the hips turn about the
        hips' pixel as the projected trunk does (an affine map in the image), those below stay. With `depth`
        (trunk_z, arm_z, body_z: see `frame`), the depths too: the turned pixels' moved by the lean's change of depth,
        none at the hips' row to the neck's at its row (linear in the image row)."""
        p = self.person
        c, side, hip, neck = p.stance(h, rng)
        shoulder = neck + [0, side, -0.02]
        if self.twist_max > 0:
            shoulder = twist_in(neck, shoulder, hand, self.twist_max)
        extra = rng.uniform(0, self.lean_extra) if self.lean_extra > 0 else 0.0
        rot = lean_in(hip, shoulder, hand, rng.uniform(0.85, 1.0) * self.reach * h, self.lean_max, extra)
        # The image map of the trunk's turn: the one affine map that takes the hips', the neck's and a point on the
        # shoulder line's pixels to where they go (foreshortening included: a lean towards the camera shortens the
        # trunk in the image, not the shoulders).
        side_pt = neck + [0, 0.15, 0]
        src = p.cam.project(np.stack([hip, neck, side_pt]))
        dst = p.cam.project(np.stack([hip, hip + rot @ (neck - hip), hip + rot @ (side_pt - hip)]))
        m = cv2.getAffineTransform(src.astype(np.float32), dst.astype(np.float32))
        hv = src[0, 1]
        upper = body.copy()
        upper[max(0, int(round(hv))):] = False
        turned = cv2.warpAffine(upper.astype(np.uint8), m, img.shape[::-1], flags=cv2.INTER_NEAREST) > 0
        img[(body & ~upper) | turned] = 255
        shoulder = hip + rot @ (shoulder - hip)
        elbow = p.elbow(shoulder, hand, rng)
        p.draw_arm(arm, shoulder, hand, elbow, p._px_per_m(c + [0, 0, 1.0]), self.hand_beyond,
                   depth=None if depth is None else depth[1])
        if depth is not None:
            trunk_z, _, body_z = depth
            lower = body & ~upper
            trunk_z[lower] = body_z[lower]
            moved = cv2.warpAffine(np.where(upper, body_z, np.nan).astype(np.float32), m, img.shape[::-1],
                                   flags=cv2.INTER_NEAREST, borderValue=float("nan"))
            neck_dz = float(p.cam.depth(hip + rot @ (neck - hip))[0] - p.cam.depth(neck)[0])
            rows = np.arange(img.shape[0], dtype=np.float32)[:, None]
            share = np.clip((hv - rows) / max(hv - float(dst[1, 1]), 1e-6), 0.0, 1.5)
            trunk_z[turned] = (moved + share * neck_dz)[turned]
