"""The image metrics of the artifact report, on images whose answer is known."""

import numpy as np
from h2r.datasets.transforms import Preprocess, silhouette, to_uint8
from h2r.evaluation import images as im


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


def test_a_models_images_are_compared_with_the_empty_scene_as_the_model_gives_it_back():
    """A workspace-crop model that draws the empty scene exactly: its frame, cut to 64 px, pasted back and resized,
    differs from the empty scene resized directly along sharp edges (silhouette pixels where nothing stands);
    against `round_trip` it has none, and a robot it draws is found where it is."""
    rng = np.random.default_rng(0)
    empty = np.full((128, 128, 3), 150, np.uint8)
    empty[70:, :] = (170, 110, 60)  # a table top with a sharp edge, and a textured floor below it
    empty[100:] = rng.integers(40, 200, (28, 128, 3))
    pre = Preprocess(64, 64, (0.0625, 0.1875, 0.8047))  # make demo's workspace box
    seen = im.paste_box(to_uint8(pre(empty)[None]), pre.box, empty)  # the model's view of the empty scene
    at64 = im.resize(seen, 64)
    assert silhouette(at64, im.resize(empty[None], 64)[0]).sum() > 20  # the direct comparison sees edges
    assert silhouette(at64, im.round_trip(empty, pre, 64)).sum() == 0
    robot = empty.copy()
    robot[30:60, 60:66] = 20  # a dark link in the box
    drawn = im.resize(im.paste_box(to_uint8(pre(robot)[None]), pre.box, empty), 64)
    sil = silhouette(drawn, im.round_trip(empty, pre, 64))[0]
    assert sil[16:29, 31:32].all() and sil.sum() < 4 * 3 * 15
