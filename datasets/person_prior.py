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
  height read from the static body's top row (`body_height`), and the arm drawn from the leant shoulder;
- with `moving`, a share of the frames **as against the video's own median** (`moving_silhouette`): what
  `convert.py --background median` shows of a person, the still body gone, the place a leant trunk left shown.
The robot frame's joints are the label: the robot reaches where the drawn hand is. The person is assumed to stand
where the scene says (`human.stand_position`, the robot base's place by default), and (upright) to be 1.60-1.88 m
tall.
`loss.robot_label_person` mixes such frames into J_E's robot labels (translation/train_data.py).
"""

from __future__ import annotations

import cv2
import numpy as np

# The shoulder the arm is drawn from, for a person facing +x (the table): the right is -y; "either" draws one of them.
ARMS = {"either": 0, "right": -1, "left": 1}
STATIC_SHARE = 0.5  # a pixel set in at least this share of a video's silhouettes is the body's
STATIC_MIN_FRAMES = 10  # fewer frames than this say too little about what stays still
ARM_REACH = 0.38  # shoulder to the middle of the palm, as a share of the body's height (upper arm, forearm, hand)
UPPER_ARM, FOREARM = 0.186, 0.196  # its two bones: shoulder to elbow; elbow to the palm's middle (forearm, half a hand)
# The bones sum to 0.382, 0.002 of the height (3.5 mm) past ARM_REACH: a hand the lean brought to ARM_REACH from the
# shoulder keeps a slight bend at the elbow (elbow_ik), as a reaching arm does, instead of the straight-arm case.
LEAN_MAX = np.radians(45)  # the most a person leans in from the hips to reach
# How the leaning prior turns the static body's upper half in the image. "flat": as a flat cut-out in the person's
# frontal plane (the world y-z plane) would turn: from this camera, a lean towards the table turns that plane edge-on
# and the trunk narrows to a streak. "round": as a round body about the trunk's axis would: the axis turns and
# foreshortens as it does in 3D, the width across it stays, as a torso's does. "filled": flat, with a torso of a
# person's proportions (0.30 of 1.75 m wide, the head 0.10 round) drawn over it along the leant trunk, as a 3D body
# projects, so that the streak keeps a torso's width.
TRUNKS = ("flat", "round", "filled")


def twist_in(neck: np.ndarray, shoulder: np.ndarray, hand: np.ndarray, most: float) -> np.ndarray:
    """`shoulder` turned about the vertical through `neck` towards `hand` (horizontally) by up to `most` radians: a
    person reaching turns the trunk so that the reaching shoulder comes forward, before (and as well as) leaning in."""
    s, d = (shoulder - neck) * [1, 1, 0], (hand - neck) * [1, 1, 0]
    gap = np.arctan2(s[0] * d[1] - s[1] * d[0], s @ d)  # signed angle from the shoulder's side to the hand
    a = np.clip(gap, -most, most)
    c, n = np.cos(a), np.sin(a)
    return neck + np.array([c * s[0] - n * s[1], n * s[0] + c * s[1], shoulder[2] - neck[2]])


def axis_map(pivot: np.ndarray, tip: np.ndarray, to: np.ndarray) -> np.ndarray:
    """The image map [2, 3] that keeps `pivot` (pixels), takes `tip` to `to` and keeps distances across the
    pivot-tip line: a rotation about `pivot` with a stretch along the line only (a round body's axis turning)."""
    a, b = tip - pivot, to - pivot
    la, lb = max(float(np.linalg.norm(a)), 1e-9), float(np.linalg.norm(b))
    u = a / la
    n = np.array([-u[1], u[0]])
    ang = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    lin = rot @ (lb / la * np.outer(u, u) + np.outer(n, n))
    return np.hstack([lin, (pivot - lin @ pivot)[:, None]])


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


def moving_silhouette(person: np.ndarray, body: np.ndarray) -> np.ndarray:
    """bool [H, W]: what a silhouette against a video's own median (datasets.transforms.median_background) shows of a
    person drawn as `person` whose video's static body is `body`: where the person covers the body, the median is
    the person too and nothing shows; where the body is uncovered (the trunk leant out of its place), the median's
    person differs from the scene behind and shows; the rest of the person shows as against the empty scene."""
    return person ^ body


def static_body(silhouettes: np.ndarray) -> np.ndarray:
    """bool [H, W]: the pixels set in at least STATIC_SHARE of one video's silhouettes (bool or uint8 [T, H, W])."""
    return np.asarray(silhouettes > 0).mean(0) >= STATIC_SHARE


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

    @staticmethod
    def elbow_ik(shoulder: np.ndarray, hand: np.ndarray, h: float, side: float, rng: np.random.Generator) -> np.ndarray:
        """The elbow of an arm of a person's proportions (upper arm UPPER_ARM, forearm and hand to the palm's middle
        FOREARM, of the height `h`) from `shoulder` to `hand` (world): where the two bones meet, hanging down and a
        little out to the arm's side (`side`, +y left), turned about the shoulder-hand line by up to 20 degrees; on
        the line when the hand is beyond the arm's reach (the arm straight, stretched to it)."""
        a, b = UPPER_ARM * h, FOREARM * h
        v = hand - shoulder
        d = float(np.linalg.norm(v))
        u = v / max(d, 1e-9)
        if d >= a + b:
            return shoulder + a / (a + b) * v
        d = max(d, abs(a - b) + 1e-6)
        cos = np.clip((a * a + d * d - b * b) / (2 * a * d), -1.0, 1.0)
        pole = np.array([0.0, 0.3 * np.sign(side), -1.0])
        w = pole - (pole @ u) * u
        w /= max(np.linalg.norm(w), 1e-9)
        t = np.radians(rng.uniform(-20, 20))  # turn w about u
        w = np.cos(t) * w + np.sin(t) * np.cross(u, w)
        return shoulder + a * (cos * u + np.sqrt(1 - cos * cos) * w)

    def draw_arm(self, img: np.ndarray, shoulder: np.ndarray, hand: np.ndarray, elbow: np.ndarray,
                 px_per_m: float, beyond: float = 0.0) -> np.ndarray:
        """An upper arm and a forearm (9 and 8 cm thick at `px_per_m`) through three world points, into `img`; with
        `beyond` (m), the hand goes on past `hand` (the palm's middle) along the forearm by that much, 6 cm thick."""
        ends = [shoulder, elbow, hand]
        if beyond > 0:
            ends.append(hand + beyond * (hand - elbow) / max(np.linalg.norm(hand - elbow), 1e-9))
        px = [tuple(int(round(v)) for v in uv) for uv in self.cam.project(np.stack(ends))]
        for a, b, m in zip(px, px[1:], (0.09, 0.08, 0.06)):  # noqa: B905 (the widths outnumber the segments)
            cv2.line(img, a, b, 255, max(1, int(round(m * px_per_m))))
        return img

    def draw(self, img: np.ndarray, hand: np.ndarray, rng: np.random.Generator, arm_only: bool = False) -> np.ndarray:
        """`img` (changed in place and returned) with the person drawn in reaching `hand`; `arm_only`: the reaching
        arm alone, shoulder to hand."""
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
        self.draw_arm(img, reach, hand, elbow, scale)
        return img


class PersonPrior:
    """Labelled person-like silhouettes from robot frames: `frame(silhouette, robot_mask, tcp, rng)` erases the robot,
    lays one of `bodies` (static_body of each unlabelled person video) and draws an arm to the TCP."""

    def __init__(self, bodies: list[np.ndarray], camera, stand: np.ndarray, arm: str = "either", lean: bool = False,
                 reach: float = ARM_REACH, lean_max: float = LEAN_MAX, lean_extra: float = 0.0,
                 hand_beyond: float = 0.0, twist_max: float = 0.0, elbow: str = "midpoint", trunk: str = "flat",
                 moving: float = 0.0):
        if not bodies:
            raise ValueError("the person prior needs the static body of at least one person video")
        self.bodies, self.person, self.lean = bodies, StickPerson(camera, stand, arm), lean
        # With lean: the arm's reach (share of the height), the most lean, and up to how much more than the reach
        # needs (radians, drawn per frame: people lean in a little for near hands too).
        self.reach, self.lean_max, self.lean_extra = reach, lean_max, lean_extra
        self.hand_beyond = hand_beyond  # with lean: how far (m) the drawn hand goes on past the TCP (fingers)
        self.twist_max = twist_max  # with lean: the most (radians) the trunk turns the reaching shoulder to the hand
        if elbow not in ("midpoint", "bones"):
            raise ValueError(f"the prior's elbow is 'midpoint' or 'bones', found {elbow!r}")
        self.elbow = elbow  # with lean: 'midpoint' (StickPerson.elbow) or 'bones' (StickPerson.elbow_ik)
        if trunk not in TRUNKS:
            raise ValueError(f"the prior's leant trunk is one of {list(TRUNKS)}, found {trunk!r}")
        self.trunk = trunk  # with lean: how the static body's upper half turns in the image (TRUNKS)
        if not 0 <= moving <= 1:
            raise ValueError(f"the prior's share of moving silhouettes is in [0, 1], found {moving}")
        self.moving = moving  # the share of frames drawn as against the video's own median (moving_silhouette)
        self.heights = [body_height(b, camera, stand) for b in bodies] if lean else None

    def frame(self, silhouette: np.ndarray, robot_mask: np.ndarray, tcp: np.ndarray,
              rng: np.random.Generator) -> np.ndarray:
        """uint8 [H, W, 3] silhouette (white on black, the robot frame's) -> the person's body with a drawn arm
        whose hand is at `tcp` (world), everything else of the frame kept; in a share `moving` of the frames, the
        body as a silhouette against the video's own median shows it (`moving_silhouette`), the arm whole: a moving
        arm differs from the still torso behind it."""
        img = np.ascontiguousarray(silhouette[..., 0]).copy()
        img[robot_mask] = 0
        k = int(rng.integers(len(self.bodies)))
        body = self.bodies[k]
        if body.shape != img.shape:
            body = cv2.resize(body.astype(np.uint8), img.shape[::-1], interpolation=cv2.INTER_NEAREST) > 0
        trunk, arm = np.zeros_like(img), np.zeros_like(img)  # the body laid in, and the arm drawn
        if self.lean:
            self._leaning(trunk, arm, body, self.heights[k], np.asarray(tcp, float), rng)
        else:
            trunk[body] = 255
            self.person.draw(arm, np.asarray(tcp, float), rng, arm_only=True)
        if self.moving > 0 and rng.random() < self.moving:
            trunk = moving_silhouette(trunk > 0, body).astype(np.uint8) * 255
        np.maximum(img, np.maximum(trunk, arm), out=img)
        return np.repeat(img[..., None], 3, axis=-1)

    def _leaning(self, img: np.ndarray, arm: np.ndarray, body: np.ndarray, h: float, hand: np.ndarray, rng) -> None:
        """Lays `body` (a person `h` m tall) into `img` with its trunk leant in as far as the hand needs (lean_in),
        and draws the arm from the leant shoulder into `arm`: the static body's pixels above the hips turn about the
        hips' pixel as the projected trunk does (an affine map in the image, TRUNKS), those below stay."""
        p = self.person
        c, side, hip, neck = p.stance(h, rng)
        shoulder = neck + [0, side, -0.02]
        if self.twist_max > 0:
            shoulder = twist_in(neck, shoulder, hand, self.twist_max)
        extra = rng.uniform(0, self.lean_extra) if self.lean_extra > 0 else 0.0
        rot = lean_in(hip, shoulder, hand, rng.uniform(0.85, 1.0) * self.reach * h, self.lean_max, extra)
        # The image map of the trunk's turn (TRUNKS). flat: the one affine map that takes the hips', the neck's and a
        # point on the shoulder line's pixels to where they go (foreshortening included: a lean towards the camera
        # shortens the trunk in the image, not the shoulders); round: the hips' and the neck's only, the width kept.
        side_pt = neck + [0, 0.15, 0]
        src = p.cam.project(np.stack([hip, neck, side_pt]))
        dst = p.cam.project(np.stack([hip, hip + rot @ (neck - hip), hip + rot @ (side_pt - hip)]))
        if self.trunk == "round":
            m = axis_map(src[0], src[1], dst[1])
        else:
            m = cv2.getAffineTransform(src.astype(np.float32), dst.astype(np.float32))
        hv = src[0, 1]
        upper = body.copy()
        upper[max(0, int(round(hv))):] = False
        turned = cv2.warpAffine(upper.astype(np.uint8), m, img.shape[::-1], flags=cv2.INTER_NEAREST) > 0
        img[(body & ~upper) | turned] = 255
        if self.trunk == "filled":
            scale = p._px_per_m(c + [0, 0, 1.0]) * h / 1.75
            a, b, top = (tuple(int(round(v)) for v in uv) for uv in p.cam.project(np.stack(
                [hip, hip + rot @ (neck - hip), hip + rot @ (neck + [0, 0, 0.11 * h] - hip)])))
            cv2.line(img, a, b, 255, max(1, int(round(0.30 * scale))))
            cv2.circle(img, top, max(1, int(round(0.10 * scale))), 255, -1)
        shoulder = hip + rot @ (shoulder - hip)
        elbow = p.elbow_ik(shoulder, hand, h, side, rng) if self.elbow == "bones" else p.elbow(shoulder, hand, rng)
        p.draw_arm(arm, shoulder, hand, elbow, p._px_per_m(c + [0, 0, 1.0]), self.hand_beyond)
