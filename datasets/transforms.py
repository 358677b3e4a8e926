"""The one image preprocessing used for training and for conversion, so that a checkpoint sees at inference
exactly what it saw in training.

A frame (uint8 RGB [H, W, 3], any size) is centre-cropped to a square (or cut to the fixed `box`, the workspace
crop: `sim.camera.workspace_crop`), resized to `load_size` with area interpolation, optionally cropped to
`crop_size` (random in training, centred otherwise) and flipped, then scaled to [-1, 1] as the reference CycleGAN
does (mean 0.5, std 0.5).

A model whose J_E reads silhouettes (`model.encoder_input: silhouette`) first turns the frame into its
`Silhouette` against the empty scene, then preprocesses that the same way; one that reads depth too
(`model.encoder_depth`) has the silhouette's depth in the picture's third channel (`depth_code`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np
import torch


def silhouette(images: np.ndarray, empty: np.ndarray, threshold: float = 12.0, channels=np.mean) -> np.ndarray:
    """Boolean [N, H, W]: pixels that differ from the empty scene `empty` [H, W, 3] (same size) by more than
    `threshold`, the colour difference taken over the channels by `channels` (the mean; the reader R uses the max)."""
    return channels(np.abs(images.astype(np.int16) - empty.astype(np.int16)[None]), axis=-1) > threshold


@dataclass(frozen=True)
class Preprocess:
    load_size: int
    crop_size: int
    # (top, left, side) of a fixed square cut, in fractions of the frame's height (top, side) and width (left);
    # None: the centred square.
    box: tuple[float, float, float] | None = None

    def __post_init__(self):
        if self.crop_size > self.load_size or self.crop_size < 1:
            raise ValueError(f"crop_size must be in [1, load_size={self.load_size}], found {self.crop_size}")
        if self.box is not None:
            top, left, side = self.box
            if not (0 <= top and 0 <= left and 0 < side and top + side <= 1 + 1e-6):
                raise ValueError(f"box (top, left, side) must lie within the frame (fractions), found {self.box}")

    def to_dict(self) -> dict:
        out = {"load_size": self.load_size, "crop_size": self.crop_size, "square": "center_crop",
               "interpolation": "area", "range": [-1, 1]}
        if self.box is not None:
            out.update(square="box", box=[float(v) for v in self.box])
        return out

    @classmethod
    def from_dict(cls, d: dict, load_size: int, crop_size: int) -> Preprocess:
        """A checkpoint's recorded preprocessing (`to_dict`); its sizes default to the given ones."""
        box = d.get("box") if d.get("square") == "box" else None
        return cls(int(d.get("load_size", load_size)), int(d.get("crop_size", crop_size)),
                   tuple(float(v) for v in box) if box is not None else None)

    def square_pixels(self, h: int, w: int) -> tuple[int, int, int]:
        """(top, left, side) in pixels of the square that is resized, in an h x w frame: the centred square, or the
        box."""
        if self.box is None:
            side = min(h, w)
            return (h - side) // 2, (w - side) // 2, side
        side = max(1, round(self.box[2] * h))
        top, left = min(round(self.box[0] * h), h - side), min(round(self.box[1] * w), max(0, w - side))
        if left + side > w:
            raise ValueError(f"the crop box {self.box} does not fit a {w}x{h} frame")
        return top, left, side

    def square(self, frame: np.ndarray) -> np.ndarray:
        """The square part of `frame` that is resized: the centred square, or the box."""
        top, left, side = self.square_pixels(*frame.shape[:2])
        return np.ascontiguousarray(frame[top:top + side, left:left + side])

    def __call__(self, frame: np.ndarray, rng: np.random.Generator | None = None, flip: bool = False) -> torch.Tensor:
        """uint8 [H, W, 3] -> float [3, crop, crop] in [-1, 1]; `rng` draws the crop and (if `flip`) the flip."""
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
            raise ValueError(f"expected an RGB uint8 frame [H, W, 3], found {frame.dtype} {list(frame.shape)}")
        img = self.square(frame)
        side = img.shape[0]
        if side != self.load_size:
            interp = cv2.INTER_AREA if side > self.load_size else cv2.INTER_LINEAR
            img = cv2.resize(img, (self.load_size, self.load_size), interpolation=interp)
        margin = self.load_size - self.crop_size
        if margin:
            dy, dx = (rng.integers(0, margin + 1, 2) if rng is not None else (margin // 2, margin // 2))
            img = img[dy:dy + self.crop_size, dx:dx + self.crop_size]
        if flip and rng is not None and rng.random() < 0.5:
            img = img[:, ::-1]
        t = torch.from_numpy(np.ascontiguousarray(img)).permute(2, 0, 1).float()
        return t / 127.5 - 1.0


def depth_code(z: np.ndarray, near: float, far: float) -> np.ndarray:
    """Depth `z` [H, W] (metres, NaN a hole) as uint8 [H, W]: 255 at `near` down to 1 at `far` (clipped there),
    0 where there is none. Nearer is brighter, so that thickening a silhouette by a max filter spreads the near
    surface, as a thicker limb would."""
    t = np.clip((far - np.asarray(z, np.float32)) / (far - near), 0.0, 1.0)
    return np.where(np.isfinite(z), np.round(1 + 254 * np.nan_to_num(t)), 0).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class Silhouette:
    """What stands in front of the empty scene, without its colours: uint8 [H, W, 3] white where a frame differs
    from `background` (the empty scene, uint8 [H, W, 3]) by more than `threshold` in some channel, black elsewhere.
    A person and the robot are then the same kind of picture, a white shape over black, which is what lets a reader
    trained on robot frames read a person (bench/joint_ceiling.py measures it).

    With `depth_range` (near, far metres along the camera's axis), the third channel holds the silhouette's depth
    instead (`depth_code`: the depth frame aligned to `frame`, 0 off the silhouette and in holes): what one view
    does not show, how far along its ray each pixel lies."""

    background: np.ndarray
    threshold: int = 24
    depth_range: tuple[float, float] | None = None

    def __call__(self, frame: np.ndarray, source: str = "the frame", depth: np.ndarray | None = None) -> np.ndarray:
        bg = self.background
        if bg.shape != frame.shape:
            h, w = frame.shape[:2]
            if abs(bg.shape[1] / bg.shape[0] - w / h) > 0.01:
                raise ValueError(f"{source}: a {w}x{h} frame cannot be compared with the {bg.shape[1]}x{bg.shape[0]} "
                                 "empty scene the model's J_E reads silhouettes against: the video is of another "
                                 "camera than the model's robot frames. Give its own empty scene: --background median "
                                 "(estimated from this video's frames) or --background FILE (a photo of the empty "
                                 "scene from this camera, at the video's size)")
            bg = cv2.resize(bg, (w, h), interpolation=cv2.INTER_AREA)
        fg = silhouette(frame[None], bg, self.threshold, channels=np.max)[0]
        out = np.repeat((fg * 255).astype(np.uint8)[..., None], 3, axis=-1)
        if self.depth_range is not None:
            if depth is None:
                raise ValueError(f"{source}: this J_E reads depth beside the silhouette (model.encoder_depth), and "
                                 "the frame has none: give the video's depth frames (convert.py --depth, or a demo's "
                                 "depth/, rendered with --depth=true)")
            if depth.shape != frame.shape[:2]:
                raise ValueError(f"{source}: a depth frame of {depth.shape[1]}x{depth.shape[0]} for a colour frame of "
                                 f"{frame.shape[1]}x{frame.shape[0]}; expected depth aligned to the colour camera, at "
                                 "its size")
            out[..., 2] = np.where(fg, depth_code(depth, *self.depth_range), 0)
        return out


# The empty scene estimated from a video is the per-pixel median of this many of its frames at most (evenly spaced),
# and of no fewer than MEDIAN_MIN_FRAMES: with fewer, a person who stands still is most of the "empty" scene.
MEDIAN_FRAMES = 101
MEDIAN_MIN_FRAMES = 15


def median_background(frames: Iterable[np.ndarray], count: int, source: str = "the input") -> np.ndarray:
    """The empty scene of a fixed camera estimated from `count` frames (uint8 [H, W, 3], streamed): the per-pixel
    median of up to MEDIAN_FRAMES of them, evenly spaced. Where the person moves, the median is the scene behind
    them; what stays still for more than half the video (a torso that hardly moves) becomes part of the scene, so
    the silhouettes hold what moves (bench/probes/score_joint.py --background median measures what that costs)."""
    if count < MEDIAN_MIN_FRAMES:
        raise ValueError(f"{source}: estimating the empty scene from the video needs at least {MEDIAN_MIN_FRAMES} "
                         f"frames, found {count}; give an image of the empty scene instead (--background FILE)")
    keep = set(np.linspace(0, count - 1, min(count, MEDIAN_FRAMES)).round().astype(int).tolist())
    picked = [f for i, f in enumerate(frames) if i in keep]
    if len(picked) < MEDIAN_MIN_FRAMES:
        raise ValueError(f"{source}: estimating the empty scene needs at least {MEDIAN_MIN_FRAMES} frames, "
                         f"{len(picked)} could be read (of {count} listed)")
    if any(f.shape != picked[0].shape for f in picked):
        raise ValueError(f"{source}: the frames differ in size; one camera's frames share one")
    return np.median(np.stack(picked), axis=0).round().astype(np.uint8)


def silhouette_augment(x: torch.Tensor, max_px: int, rng: np.random.Generator) -> torch.Tensor:
    """Silhouettes [N, C, S, S] in [-1, 1], changed in shape: thickened by a random 0 to `max_px` pixels (one draw
    for the batch) and, in half of them, a random patch of 1/8 to 1/4 of the side cut out. A reader trained on such
    robot silhouettes reads where the arm reaches rather than the robot's exact outline (a person's arm is thicker,
    and parts of it are hidden). Returns a new tensor."""
    size = x.shape[-1]
    k = 2 * int(rng.integers(0, max_px + 1)) + 1
    x = torch.nn.functional.max_pool2d(x, k, stride=1, padding=k // 2) if k > 1 else x.clone()
    for i in range(len(x)):
        if rng.random() < 0.5:
            h, w = (int(v) for v in rng.integers(size // 8, size // 4, 2))
            top, left = int(rng.integers(0, size - h)), int(rng.integers(0, size - w))
            x[i, :, top:top + h, left:left + w] = -1.0
    return x


def to_uint8(images: torch.Tensor) -> np.ndarray:
    """[N, 3, H, W] (or [3, H, W]) in [-1, 1] -> uint8 [N, H, W, 3] (or [H, W, 3])."""
    x = ((images.detach().float().clamp(-1, 1) + 1) * 127.5).round().to(torch.uint8)
    return x.movedim(-3, -1).cpu().numpy()
