"""`python -m render check DIR`: read every frame and label of a dataset and report the first bad one.

The readers (`RobotFrames`, `HumanDemos`) validate the manifest and the labels when they open a dataset, but an
image is decoded only when it is used: a corrupt PNG surfaces when training happens to sample it, hours in. This
reads everything once: the labels through the readers' own checks, then every image fully decoded (a truncated
file is an error, not a partly grey frame) at the manifest's size, and every mask file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from h2r.datasets import format as fmt
from h2r.datasets.human_demos import load_truth, read_manifest, sequence_dir
from h2r.datasets.robot_frames import RobotFrames
from h2r.datasets.sequences import image_files
from PIL import Image
from tqdm import tqdm


def _decode(path: Path, size: tuple[int, int]) -> None:
    try:
        with Image.open(path) as im:
            im.load()  # the whole image: a truncated file raises here
            found = (im.height, im.width)
    except (OSError, SyntaxError, ValueError) as exc:
        raise fmt.DatasetFormatError(f"{path}: not a readable image ({exc})") from exc
    if found != tuple(size):
        raise fmt.DatasetFormatError(f"{path}: expected a {size[1]}x{size[0]} image (the manifest's size), found "
                                     f"{found[1]}x{found[0]}")


def check_dataset(root: str | Path, progress: bool = True) -> dict:
    """Every frame and label of the robot or human-demos dataset at `root`; a DatasetFormatError naming the first
    bad file. Returns what was checked."""
    root = Path(root)
    manifest = fmt.read_json(root / fmt.MANIFEST, "manifest")
    fmt.check_version(manifest, root / fmt.MANIFEST)
    kind = manifest.get("kind")
    size = tuple(manifest.get("image_size", (0, 0)))
    if kind == fmt.KIND_ROBOT_FRAMES:

        data = RobotFrames(root, load_masks=True)  # labels and masks, with their own checks
        files = data.files
        what = {"frames": len(files), "shards": len(data.manifest["shards"])}
    elif kind == fmt.KIND_HUMAN_DEMOS:

        manifest = read_manifest(root)
        names = [d["name"] for d in manifest["demos"]] + [r["name"] for r in manifest["random"]]
        files = []
        for name in names:
            d = sequence_dir(root, name)
            truth = load_truth(root, name)
            frames = image_files(d / fmt.RGB_DIR)
            if len(frames) != len(truth["phase"]):
                raise fmt.DatasetFormatError(f"{d / fmt.RGB_DIR}: {len(frames)} frames, its truth.npz has "
                                             f"{len(truth['phase'])} rows")
            masks = fmt.unpack_masks(fmt.read_npz(d / fmt.MASKS, "masks", ("bits", "shape")))
            if masks.shape != (len(frames), *size):
                raise fmt.DatasetFormatError(f"{d / fmt.MASKS}: masks of shape {list(masks.shape)}, expected "
                                             f"{[len(frames), *size]}")
            files += frames
            ref = d / fmt.REFERENCE_DIR / fmt.RGB_DIR
            if ref.is_dir():
                files += image_files(ref)
        what = {"sequences": len(names), "images": len(files)}
    else:
        raise fmt.DatasetFormatError(f"{root / fmt.MANIFEST}: expected kind '{fmt.KIND_ROBOT_FRAMES}' or "
                                     f"'{fmt.KIND_HUMAN_DEMOS}', found {kind!r}")
    for f in tqdm(files, desc=f"check {root}", unit="image", disable=not progress):
        _decode(Path(f), size)
    return {"kind": kind, **what, "image_size": list(np.asarray(size).tolist())}
