"""Depth frames beside a video: what RGB-D cameras save, read into metres, checked, and written by our renderers.

    depth = read_depth(Path("my_demo_depth/"), frames=120, size=(640, 480), scale=0.001)   # [N, H, W] metres
    write_depth_png(path, z_metres)                                                        # 16-bit PNG, millimetres

Forms read (`read_depth`):
- a folder of 16-bit PNG frames, one per video frame in name order, in units of `scale` metres (millimetres,
  scale 0.001, as RealSense's and Azure Kinect's tools save them; the camera file's `depth_scale` sets another);
- an `.npy` array [N, H, W] in metres, or an `.npz` holding one such array (its first, or the one named `depth`).
"Aligned" means what those tools call aligned (registered) to the colour camera: pixel (u, v) of depth frame i
is the same ray as pixel (u, v) of colour frame i, at the colour frame's size. A depth of 0 is a hole (no return)
and becomes NaN; frames of another size or count, an array that is all holes, NaN or negative values in a file,
are refused with the file named.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

DEPTH_DIR = "depth"  # a demo folder's depth frames (rendered with --depth=true), beside rgb/
PNG_SCALE = 0.001  # metres per unit of our 16-bit PNGs (millimetres)
# What lifting a point with the depth at its pixel takes (the pose route's keypoints, the joint route's TCP):
# metres: a point whose depth frame disagrees with the route's own depth by more is hidden behind something
# (or before it): its depth is not its own. The synthetic estimator's own depth is a few cm off; MediaPipe's,
# guessed from where the person stands, tens of cm: half a metre passes both and stops a background.
DEPTH_AGREE = 0.5
# metres: a depth camera sees a limb's near surface; the keypoints are its middle (the palm's, the elbow's),
# about this much farther along the ray (on the synthetic estimator's demos: 1, 2, 3 cm put the hand 2.1, 1.4, 1.0
# cm from its truth, median; 2 is a real hand's half thickness, 3 fits this renderer's hand: docs/results.md)
DEPTH_SURFACE = 0.02


def manifest_entry() -> dict:
    """What a rendered dataset's manifest records of its depth frames (`--depth=true`): folder, format, units, what
    the values are."""
    return {"folder": DEPTH_DIR, "format": "16-bit PNG", "scale_m": PNG_SCALE,
            "values": "z along the camera's optical axis (PyBullet's z-buffer, linearised)"}


class DepthError(ValueError):
    """Depth frames that cannot be used: names the file, what was expected and what was found."""


def write_depth_png(path: Path, z: np.ndarray, scale: float = PNG_SCALE) -> None:
    """A 16-bit PNG of depth `z` [H, W] metres in units of `scale` (0 where z is not finite or beyond 16 bits)."""
    units = np.where(np.isfinite(z), np.round(np.asarray(z, np.float64) / scale), 0)
    units[(units < 0) | (units > 65535)] = 0
    if not cv2.imwrite(str(path), units.astype(np.uint16)):
        raise OSError(f"{path}: could not write the depth frame")


def depth_png_units(path: Path) -> np.ndarray:
    """One 16-bit PNG depth frame's raw units, float32 [H, W] (0 a hole); a DepthError naming the file otherwise."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.ndim != 2 or img.dtype != np.uint16:
        shape = None if img is None else f"{img.dtype} {list(img.shape)}"
        raise DepthError(f"{path}: expected a single-channel 16-bit PNG depth frame, found {shape}")
    return img.astype(np.float32)


def read_depth_frame(path: Path, size: tuple[int, int] | None = None, scale: float = PNG_SCALE) -> np.ndarray:
    """One depth frame of ours (a 16-bit PNG in units of `scale`) as float32 [H, W] metres, holes NaN; checked
    against `size` (width, height) where given."""
    units = depth_png_units(path)
    if size is not None and units.shape != (size[1], size[0]):
        raise DepthError(f"{path}: a depth frame of {units.shape[1]}x{units.shape[0]}, expected {size[0]}x{size[1]}")
    return np.where(units > 0, units * np.float32(scale), np.nan).astype(np.float32)


def read_depth(source: Path, frames: int | None, size: tuple[int, int] | None, scale: float = PNG_SCALE
               ) -> np.ndarray:
    """Depth [N, H, W] float32 metres (holes NaN) from `source` (a folder of 16-bit PNGs in units of `scale`, or an
    .npy / .npz in metres), checked against the colour video's frame count `frames` and size `size` (width, height)
    where given."""
    source = Path(source)
    if source.is_dir():
        files = sorted(f for f in source.iterdir() if f.suffix.lower() == ".png")
        if not files:
            raise DepthError(f"{source}: expected 16-bit PNG depth frames, found none")
        depth = _stack([depth_png_units(f) * np.float32(scale) for f in files], files[0].parent)
    elif source.suffix.lower() in (".npy", ".npz"):
        try:
            if source.suffix.lower() == ".npy":
                depth = np.load(source, allow_pickle=False)
            else:
                with np.load(source, allow_pickle=False) as z:
                    key = "depth" if "depth" in z.files else (z.files[0] if z.files else None)
                    if key is None:
                        raise DepthError(f"{source}: an .npz holding no array")
                    depth = z[key]
        except (ValueError, OSError) as exc:
            raise DepthError(f"{source}: not a readable depth array ({exc})") from exc
        depth = np.asarray(depth, np.float32)
        if depth.ndim != 3:
            raise DepthError(f"{source}: expected depth [frames, height, width] in metres, found shape "
                             f"{list(depth.shape)}")
        bad = ~np.isfinite(depth)
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise DepthError(f"{source}: frame {i} holds NaN or infinite depth; a hole is 0")
        if (depth < 0).any():
            raise DepthError(f"{source}: negative depth (frame {int(np.argwhere(depth < 0)[0][0])}); expected metres")
    else:
        raise DepthError(f"{source}: expected a folder of 16-bit PNG depth frames or an .npy/.npz array in metres")
    if frames is not None and len(depth) != frames:
        raise DepthError(f"{source}: {len(depth)} depth frames for a video of {frames}; expected one per frame")
    if size is not None and depth.shape[1:] != (size[1], size[0]):
        raise DepthError(f"{source}: depth frames of {depth.shape[2]}x{depth.shape[1]}, the video's are "
                         f"{size[0]}x{size[1]}; expected depth aligned to the colour camera, at its size")
    if not (depth > 0).any():
        raise DepthError(f"{source}: every depth value is 0 (a hole): no depth at all")
    return np.where(depth > 0, depth, np.nan).astype(np.float32)


def _stack(frames: list[np.ndarray], where: Path) -> np.ndarray:
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:
        raise DepthError(f"{where}: depth frames of several sizes {sorted(shapes)}; expected one")
    return np.stack(frames)


def depth_at(depth: np.ndarray, uv: np.ndarray, window: int = 5) -> np.ndarray:
    """Depth [K] (metres, NaN where none) at pixels `uv` [K, 2] of one depth frame [H, W]: of the valid values in a
    `window` x `window` square around each, the median of the nearer half (a keypoint on a limb's edge has the
    background beside it, farther; the nearer half is the limb)."""
    h, w = depth.shape
    r = window // 2
    out = np.full(len(uv), np.nan)
    for k, (u, v) in enumerate(np.asarray(uv, float)):
        if not (np.isfinite(u) and np.isfinite(v)):
            continue
        x, y = int(np.floor(u)), int(np.floor(v))
        patch = depth[max(0, y - r):min(h, y + r + 1), max(0, x - r):min(w, x + r + 1)]
        vals = np.sort(patch[np.isfinite(patch)])
        if len(vals):
            out[k] = float(np.median(vals[:max(1, (len(vals) + 1) // 2)]))
    return out
