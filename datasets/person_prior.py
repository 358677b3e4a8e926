"""A person's shape without a human label: silhouettes of the person's own body with an arm drawn to a known point.

J_E reads silhouettes, and a reader trained on the robot's alone reads a person's hand 17-19 cm off: the crossing
from the robot's shape to a person's, not the silhouettes, is what it misses (a reader trained on labelled person
silhouettes reads them at 4-5 cm; docs/results.md). This module makes labelled silhouettes that look like the
person, from two things the joint route has without human labels:
- the person's **static body** (`static_body`): the pixels set in at least half of an unlabelled video's
  silhouettes, the torso and head that hardly move;
- a **drawn arm** (`StickPerson.draw(..., arm_only=True)`): two thick segments of a person's proportions from a
  shoulder to the robot frame's TCP, the robot erased from its frame by its render mask.
The robot frame's joints are the label: the robot reaches where the drawn hand is. The person is assumed to stand
where the scene says (`human.stand_position`, the robot base's place by default), and to be 1.60-1.88 m tall.
`loss.robot_label_person` mixes such frames into J_E's robot labels (translation/train_data.py).
"""

from __future__ import annotations

import cv2
import numpy as np

# The shoulder the arm is drawn from, for a person facing +x (the table): the right is -y; "either" draws one of them.
ARMS = {"either": 0, "right": -1, "left": 1}
STATIC_SHARE = 0.5  # a pixel set in at least this share of a video's silhouettes is the body's
STATIC_MIN_FRAMES = 10  # fewer frames than this say too little about what stays still


def static_body(silhouettes: np.ndarray) -> np.ndarray:
    """bool [H, W]: the pixels set in at least STATIC_SHARE of one video's silhouettes (bool or uint8 [T, H, W])."""
    return np.asarray(silhouettes > 0).mean(0) >= STATIC_SHARE


class StickPerson:
    """Draws a person of random height, lean and elbow bend as thick lines into a silhouette (uint8 [H, W], 255 on
    0), its hand at a given world point; `camera` is the scene camera at the silhouette's size (render.camera.Camera),
    `stand` the world point between the feet."""

    def __init__(self, camera, stand: np.ndarray, arm: str = "either"):
        if arm not in ARMS:
            raise ValueError(f"the person's reaching arm is one of {list(ARMS)}, found {arm!r}")
        self.cam, self.stand, self.arm = camera, np.asarray(stand, float), arm

    def _px_per_m(self, at: np.ndarray) -> float:
        a, b = self.cam.project(np.stack([at, at + [0, 0.1, 0]]))
        return float(np.linalg.norm(a - b) / 0.1)

    def draw(self, img: np.ndarray, hand: np.ndarray, rng: np.random.Generator, arm_only: bool = False) -> np.ndarray:
        """`img` (changed in place and returned) with the person drawn in reaching `hand`; `arm_only`: the reaching
        arm alone, shoulder to hand."""
        r = rng
        h = r.uniform(1.6, 1.88)
        c = self.stand + [r.uniform(-0.05, 0.05), r.uniform(-0.05, 0.05), 0]
        scale = self._px_per_m(c + [0, 0, 1.0])
        side = (r.choice([-1, 1]) if self.arm == "either" else ARMS[self.arm]) * 0.18 * h / 1.75
        hip, neck = c + [0, 0, 0.53 * h], c + [0, 0, 0.82 * h]
        neck = neck + r.uniform(0, 0.25) * (hand - neck) * [1, 1, 0]  # the torso leans towards the hand a little
        reach, other = neck + [0, side, -0.02], neck - [0, side, 0.02]
        elbow = 0.5 * (reach + hand) + [0, 0, -r.uniform(0, 0.15)]
        named = {"hip": hip, "neck": neck, "head": neck + [0, 0, 0.11 * h], "reach": reach, "other": other,
                 "elbow": elbow, "hand": hand, "foot_l": c + [0, 0.1, 0], "foot_r": c + [0, -0.1, 0],
                 "other_hand": other + [0.05, 0, -0.55 * h / 1.75]}
        uv = dict(zip(named, self.cam.project(np.stack(list(named.values()))), strict=True))

        def pt(k):
            return tuple(int(round(v)) for v in uv[k])

        def width(m):
            return max(1, int(round(m * scale)))

        limbs = [("reach", "elbow", 0.09), ("elbow", "hand", 0.08)]
        if not arm_only:
            limbs += [("hip", "neck", 0.32), ("hip", "foot_l", 0.13), ("hip", "foot_r", 0.13),
                      ("other", "other_hand", 0.09)]
            cv2.circle(img, pt("head"), width(0.1), 255, -1)
        for a, b, m in limbs:
            cv2.line(img, pt(a), pt(b), 255, width(m))
        return img


class PersonPrior:
    """Labelled person-like silhouettes from robot frames: `frame(silhouette, robot_mask, tcp, rng)` erases the robot,
    lays one of `bodies` (static_body of each unlabelled person video) and draws an arm to the TCP."""

    def __init__(self, bodies: list[np.ndarray], camera, stand: np.ndarray, arm: str = "either"):
        if not bodies:
            raise ValueError("the person prior needs the static body of at least one person video")
        self.bodies, self.person = bodies, StickPerson(camera, stand, arm)

    def frame(self, silhouette: np.ndarray, robot_mask: np.ndarray, tcp: np.ndarray,
              rng: np.random.Generator) -> np.ndarray:
        """uint8 [H, W, 3] silhouette (white on black, the robot frame's) -> the person's body with a drawn arm
        whose hand is at `tcp` (world), everything else of the frame kept."""
        img = np.ascontiguousarray(silhouette[..., 0]).copy()
        img[robot_mask] = 0
        body = self.bodies[int(rng.integers(len(self.bodies)))]
        if body.shape != img.shape:
            body = cv2.resize(body.astype(np.uint8), img.shape[::-1], interpolation=cv2.INTER_NEAREST) > 0
        img[body] = 255
        self.person.draw(img, np.asarray(tcp, float), rng, arm_only=True)
        return np.repeat(img[..., None], 3, axis=-1)
