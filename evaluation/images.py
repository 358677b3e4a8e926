"""Image metrics of translated robot frames: against the ideal translation, against each other over time, and as
a distribution.

- `ssim`, `psnr`: scikit-image's, on uint8 RGB at one size.
- `masked_l1`: mean absolute difference (0-1 scale) inside the reference robot mask.
- `silhouette`: where an image differs from the empty scene (the same camera with no robot in it) by more than
  `threshold` (0-255, mean over channels). On a perfect translation this is the robot, plus the block, which the
  empty scene lacks. `IoU` then compares silhouettes. On the reference renders of the built-in test demos (an
  ideal translation) this method scores IoU 0.73 against the true robot mask at 64 px, 0.90 at 128 px (12 is the
  better threshold of 12 and 24; a 3x3 opening, tried, erased the thin arm at 64 px): the report shows it as the
  reference renders' score, the ceiling for the models. A model's own images (G(x), J(x), at its size, in its
  cut) are compared with the empty scene as the model gives it back (`round_trip`), not as rendered.
- `warping_error`: temporal flicker. Dense optical flow (OpenCV's Farneback) from frame t to frame t+1 of the
  translated sequence warps t+1 back onto t; the mean absolute residual (0-1 scale) is what motion does not
  explain: popping, texture crawl, brightness flicker. The same number on the reference renders is the floor.
- `kid`: Kernel Inception Distance (Binkowski et al. 2018) computed on the judge's features instead of
  Inception's: the unbiased MMD^2 with the cubic polynomial kernel, averaged over subsets, on features centred
  and scaled by the real set's statistics.
"""

from __future__ import annotations

import cv2
import numpy as np
from h2r.datasets.transforms import Preprocess, to_uint8
from skimage.metrics import peak_signal_noise_ratio, structural_similarity


def resize(images: np.ndarray, size: int, nearest: bool = False) -> np.ndarray:
    """[N, H, W(, 3)] -> [N, size, size(, 3)]."""
    if images.shape[1] == size and images.shape[2] == size:
        return images
    interp = cv2.INTER_NEAREST if nearest else (cv2.INTER_AREA if images.shape[1] > size else cv2.INTER_LINEAR)
    is_mask = images.dtype.kind == "b"
    src = images.astype(np.uint8) if is_mask else images
    out = np.stack([cv2.resize(im, (size, size), interpolation=interp) for im in src])
    return out.astype(bool) if is_mask else out


def ssim(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per frame, uint8 [N, H, W, 3] each."""
    win = min(7, a.shape[1] if a.shape[1] % 2 else a.shape[1] - 1)
    return np.array([structural_similarity(x, y, channel_axis=2, data_range=255, win_size=win)
                     for x, y in zip(a, b, strict=True)])


def psnr(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = []
    for x, y in zip(a, b, strict=True):
        out.append(99.0 if np.array_equal(x, y) else peak_signal_noise_ratio(y, x, data_range=255))
    return np.array(out)


def masked_l1(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per frame mean |a - b| / 255 over the pixels of `mask` [N, H, W] (NaN where the mask is empty)."""
    d = np.abs(a.astype(np.float32) - b.astype(np.float32)).mean(-1) / 255.0
    counts = mask.reshape(len(mask), -1).sum(1)
    sums = (d * mask).reshape(len(mask), -1).sum(1)
    return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per frame intersection over union of boolean masks (1 where both are empty)."""
    inter = (a & b).reshape(len(a), -1).sum(1)
    union = (a | b).reshape(len(a), -1).sum(1)
    return np.where(union > 0, inter / np.maximum(union, 1), 1.0)


def warping_error(frames: np.ndarray) -> np.ndarray:
    """[N - 1] mean |frame_t - warp(frame_t+1 -> t)| / 255 (see the module docstring)."""
    if len(frames) < 2:
        return np.zeros(0)
    gray = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in frames]
    h, w = gray[0].shape
    grid = np.stack(np.meshgrid(np.arange(w), np.arange(h)), -1).astype(np.float32)
    out = []
    for t in range(len(frames) - 1):
        flow = cv2.calcOpticalFlowFarneback(gray[t], gray[t + 1], None, 0.5, 3, 9, 3, 5, 1.1, 0)
        maps = grid + flow
        warped = cv2.remap(frames[t + 1], maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        out.append(np.abs(warped.astype(np.float32) - frames[t].astype(np.float32)).mean() / 255.0)
    return np.array(out)


def kid(x: np.ndarray, y: np.ndarray, subsets: int = 50, subset_size: int = 200, seed: int = 0,
        standardize: bool = True) -> tuple[float, float]:
    """KID (mean, std over subsets) between feature sets x [N, F] and the real set y [M, F]. `standardize`
    centres both on the real set's mean and divides by one scalar, the real set's RMS spread per feature: the
    cubic kernel depends on the features' scale, which for the judge's (unnormalised) activations is arbitrary.
    (One scalar, not a per-feature scale: features nearly constant on the real set would blow up.)"""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if standardize:
        mu = y.mean(0)
        scale = np.sqrt(((y - mu) ** 2).mean()) + 1e-12
        x, y = (x - mu) / scale, (y - mu) / scale
    m = min(subset_size, len(x), len(y))
    if m < 2:
        return float("nan"), float("nan")
    d = x.shape[1]
    rng = np.random.default_rng(seed)
    vals = []
    for _ in range(subsets):
        a = x[rng.choice(len(x), m, replace=False)]
        b = y[rng.choice(len(y), m, replace=False)]
        kxx, kyy, kxy = ((a @ a.T) / d + 1) ** 3, ((b @ b.T) / d + 1) ** 3, ((a @ b.T) / d + 1) ** 3
        mmd = ((kxx.sum() - np.trace(kxx)) + (kyy.sum() - np.trace(kyy))) / (m * (m - 1)) - 2 * kxy.mean()
        vals.append(mmd)
    return float(np.mean(vals)), float(np.std(vals))


def paste_box(images: np.ndarray, box: tuple[float, float, float] | None, background: np.ndarray) -> np.ndarray:
    """Images [N, s, s, 3] of a model that sees the fixed `box` of the frame (datasets.transforms.Preprocess),
    put back where the box is in full frames like `background` [H, W, 3] (the empty scene): so that a workspace-crop
    model's G(x) and J(x) compare with full-frame renders and the full-frame judge. No box: `images` unchanged."""
    if box is None:
        return images
    top, left, side = Preprocess(1, 1, tuple(box)).square_pixels(*background.shape[:2])
    out = np.repeat(background[None], len(images), axis=0)
    out[:, top:top + side, left:left + side] = resize(images, side)
    return out


def round_trip(frame: np.ndarray, preprocess: Preprocess, size: int) -> np.ndarray:
    """`frame` [H, W, 3] (the empty scene) as a model with `preprocess` sees it and gives it back, at `size`: cut and
    resized to the model's frames, put back into the full frame (`paste_box`) and resized to `size`, as its G(x) and
    J(x) are. A model that drew the empty scene exactly would give this, not the frame resized directly: with
    `make demo`'s workspace box the two differ along the table's edges by 70 of 4,096 pixels at 64 px, as many as the
    robot's own, so the silhouettes of a model's images are taken against this (docs/results.md)."""
    seen = to_uint8(preprocess(frame)[None])
    return resize(paste_box(seen, preprocess.box, frame), size)[0]
