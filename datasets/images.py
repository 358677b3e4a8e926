"""Image files, read and written in one place: every frame the project reads (robot frames, human frames, reference
renders, users' frame folders) goes through `read_image`, every PNG a renderer writes through `write_png`."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from h2r.datasets import format as fmt


def read_image(path: Path, size: tuple[int, int] | None = None, grayscale: bool = False) -> np.ndarray:
    """An image file as uint8 [H, W, 3] RGB (or [H, W] when grayscale); clear errors for anything else."""
    if not path.is_file():
        raise fmt.DatasetFormatError(f"{path}: expected an image file, found nothing")
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE if grayscale else cv2.IMREAD_COLOR)
    if img is None:
        raise fmt.DatasetFormatError(f"{path}: not a readable image (expected PNG/JPEG)")
    if size is not None and img.shape[:2] != tuple(size):
        raise fmt.DatasetFormatError(
            f"{path}: expected a {size[1]}x{size[0]} image, found {img.shape[1]}x{img.shape[0]}")
    return img if grayscale else img[:, :, ::-1]


def encode_png(image: np.ndarray, path: Path | str = "image") -> bytes:
    """A BGR uint8 image as PNG bytes (imencode + one write is about twice as fast as cv2.imwrite here)."""
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise OSError(f"could not encode {path}")
    return buf.tobytes()


def write_png_atomic(path: Path, image: np.ndarray) -> None:
    """A BGR uint8 image as PNG, under a temporary name and renamed into place."""
    fmt.write_bytes_atomic(path, encode_png(image, path))


def write_png(path: Path, image: np.ndarray) -> None:
    """A BGR uint8 image as PNG (not atomic: the dataset writers write into temporary folders)."""
    Path(path).write_bytes(encode_png(image, path))
