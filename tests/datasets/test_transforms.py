"""The empty scene estimated from a video (datasets.transforms.median_background)."""

import numpy as np
import pytest
from h2r.datasets.transforms import MEDIAN_FRAMES, MEDIAN_MIN_FRAMES, Silhouette, median_background


def moving_square(n: int, size: int = 24):
    """A textured still scene with a white square that crosses it: each pixel is covered in few frames."""
    rng = np.random.default_rng(0)
    scene = rng.integers(0, 200, (size, size, 3), dtype=np.uint8)
    frames = []
    for t in range(n):
        f = scene.copy()
        x = int(round(t * (size - 4) / max(n - 1, 1)))
        f[8:12, x:x + 4] = 255
        frames.append(f)
    return scene, frames


def test_the_median_of_a_moving_person_is_the_scene_behind_them():
    scene, frames = moving_square(40)
    empty = median_background(iter(frames), len(frames), "walk.mp4")  # streamed: read once, in order
    assert empty.dtype == np.uint8 and np.array_equal(empty, scene)
    # What moves stands out of it, what does not is scene.
    fg = Silhouette(empty)(frames[20])[..., 0] > 0
    assert fg[8:12].any() and not fg[:8].any() and not fg[12:].any()


def test_a_long_video_is_sampled_and_a_short_one_refused():
    scene, frames = moving_square(3 * MEDIAN_FRAMES)
    seen = []

    def stream():
        for f in frames:
            seen.append(1)
            yield f

    assert np.array_equal(median_background(stream(), len(frames)), scene)
    assert len(seen) == len(frames)
    _, few = moving_square(MEDIAN_MIN_FRAMES - 1)
    with pytest.raises(ValueError, match=rf"short.mp4: .*at least {MEDIAN_MIN_FRAMES} frames, found {len(few)}"):
        median_background(iter(few), len(few), "short.mp4")
    # A header that promised more frames than the video holds.
    with pytest.raises(ValueError, match=r"cut.mp4: .* could be read \(of 60 listed\)"):
        median_background(iter(few), 60, "cut.mp4")
    with pytest.raises(ValueError, match="differ in size"):
        median_background(iter([np.zeros((8, 8, 3), np.uint8)] * 10 + [np.zeros((8, 9, 3), np.uint8)] * 10), 20)
