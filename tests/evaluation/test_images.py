"""The image metrics of the artifact report, on images whose answer is known."""

import numpy as np

from datasets.transforms import silhouette
from evaluation import images as im


def _scene(seed=0, n=3):
    rng = np.random.default_rng(seed)
    base = np.full((32, 32, 3), 120, np.uint8)
    frames = np.repeat(base[None], n, 0).copy()
    for i in range(n):
        frames[i, 10:20, 8 + i:18 + i] = rng.integers(0, 40, 3)  # a dark square moving right
    return base, frames


def test_ssim_psnr_and_masked_l1():
    _, frames = _scene()
    assert np.allclose(im.ssim(frames, frames), 1.0)
    noisy = np.clip(frames.astype(int) + 20, 0, 255).astype(np.uint8)
    assert np.all(im.ssim(noisy, frames) < 1.0)
    assert np.allclose(im.psnr(noisy, frames), 20 * np.log10(255 / 20), atol=0.01)
    mask = np.zeros((3, 32, 32), bool)
    mask[:, :4, :4] = True
    assert np.allclose(im.masked_l1(noisy, frames, mask), 20 / 255)
    assert np.isnan(im.masked_l1(noisy, frames, np.zeros_like(mask))).all()


def test_silhouette_and_iou():
    empty, frames = _scene()
    sil = silhouette(frames, empty)
    truth = np.zeros_like(sil)
    for i in range(3):
        truth[i, 10:20, 8 + i:18 + i] = True
    assert np.allclose(im.iou(sil, truth), 1.0)
    shifted = np.roll(truth, 5, axis=2)
    assert np.allclose(im.iou(sil, shifted), 50 / 150)  # 10x5 overlap of two 10x10 squares


def test_warping_error_is_low_for_motion_and_high_for_flicker():
    _, frames = _scene(n=6)
    smooth = im.warping_error(frames)
    flicker = frames.copy()
    flicker[1::2] = np.clip(flicker[1::2].astype(int) + 60, 0, 255)
    assert smooth.shape == (5,) and smooth.mean() < 0.01
    assert im.warping_error(flicker).mean() > 5 * smooth.mean()


def test_kid_is_near_zero_for_one_distribution_and_grows_with_a_shift():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(400, 8)), rng.normal(size=(400, 8))
    same, _ = im.kid(a, b, subsets=20, subset_size=100)
    far, _ = im.kid(a, b + 1.0, subsets=20, subset_size=100)
    assert abs(same) < 0.05 and far > 10 * max(abs(same), 1e-3)
