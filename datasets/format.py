"""Names and version of the on-disk formats the project writes (see datasets/FORMAT.md), in one place.

Writers and readers both import from here, so a path is spelled once.
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from h2r.sim.config import RenderConfig

from h2r import typed_config

FORMAT_VERSION = 1

MANIFEST = "dataset.json"  # written last: a folder without it is not (yet) a dataset
SHARDS_DIR = "shards"
SHARD_META = "shard.json"
LABELS = "labels.npz"
RGB_DIR = "rgb"
MASKS = "masks.npz"  # robot masks of a shard, bit-packed: one file instead of one per frame
PREVIEW = "preview.png"

KIND_ROBOT_FRAMES = "robot_frames"
KIND_HUMAN_DEMOS = "human_demos"
# The synthetic demonstrator's phases, in order: a demo's truth.npz `phase` indexes them (the manifest lists them too).
PHASES = ("reach", "grasp", "carry", "place", "withdraw")

# Human demonstrations: one folder per sequence (demo or random-motion sequence).
DEMOS_DIR = "demos"
RANDOM_DIR = "random"
SEQUENCE_META = "sequence.json"
TRUTH = "truth.npz"  # ground truth: for evaluation; training readers do not load it unless asked
VIDEO = "video.mp4"
REFERENCE_DIR = "reference"  # the UR10 at the reference configuration of every frame: the ideal translation
REFERENCE_VIDEO = "reference.mp4"


def shard_name(index: int) -> str:
    return f"shard_{index:05d}"


def frame_name(index: int) -> str:
    return f"{index:06d}.png"


def pack_masks(masks) -> dict:
    """Boolean masks [N, H, W] -> arrays for masks.npz (bits packed along W)."""

    masks = np.asarray(masks, dtype=bool)
    return {"bits": np.packbits(masks, axis=-1), "shape": np.array(masks.shape)}


def unpack_masks(arrays):
    """masks.npz arrays -> boolean masks [N, H, W]."""

    n, h, w = (int(v) for v in arrays["shape"])
    return np.unpackbits(arrays["bits"], axis=-1, count=w).astype(bool).reshape(n, h, w)


class DatasetFormatError(ValueError):
    """A dataset folder that cannot be read: says what was expected, what was found, and where."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(path: Path, text: str) -> None:
    """Write text to a temporary file in the same folder, then rename it over `path`."""
    write_bytes_atomic(path, text.encode())


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Bytes (an encoded image, an NPZ) written to a temporary file in the same folder, then renamed over `path`."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_npz_atomic(path: Path, **arrays) -> None:
    """NumPy arrays as an .npz, atomically."""

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_bytes_atomic(path, buf.getvalue())


def write_json_atomic(path: Path, data: Any) -> None:
    """JSON (sorted keys, indented) written atomically. NaN and infinities, which JSON does not have, become null
    (a metric over no frames, say): a reader in any language can parse the file."""
    write_text_atomic(path, json.dumps(_finite(data), indent=2, sort_keys=True, allow_nan=False) + "\n")


def _finite(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    if hasattr(x, "dtype") and hasattr(x, "tolist"):  # numpy scalars and arrays
        return _finite(x.tolist())
    return x


def save_figure_atomic(fig, path: Path, **kwargs) -> None:
    """A matplotlib figure saved under a temporary name, then renamed (the format follows path's suffix)."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        fig.savefig(tmp, **kwargs)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def read_json(path: Path, what: str) -> dict:
    path = Path(path)
    if not path.is_file():
        raise DatasetFormatError(f"{path}: expected the {what} file, found nothing")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DatasetFormatError(f"{path}: the {what} is not valid JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise DatasetFormatError(f"{path}: expected a JSON object, found {type(data).__name__}")
    return data


def read_npz(path: Path, what: str, required=()) -> dict:
    """All arrays of an .npz file, with errors that name the file: missing, unreadable, or lacking `required`."""

    path = Path(path)
    if not path.is_file():
        raise DatasetFormatError(f"{path}: expected {what}, found nothing")
    try:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise DatasetFormatError(f"{path}: not a readable .npz file ({exc})") from exc
    missing = [k for k in required if k not in arrays]
    if missing:
        raise DatasetFormatError(f"{path}: missing arrays {missing}")
    return arrays


def check_version(data: dict, path: Path) -> None:
    found = data.get("format_version")
    if found != FORMAT_VERSION:
        raise DatasetFormatError(
            f"{path}: written with format_version {found!r}, this version of the project reads "
            f"format_version {FORMAT_VERSION}; re-render the dataset or use the matching project version"
        )


def plain_name(value: Any, key: str, path: Path) -> str:
    """A name a manifest holds for a folder inside its dataset (a demo, a shard): one path component, no '..', not
    absolute, so that nothing read or written for it can lie outside the dataset (or outside an output folder
    named after it). A DatasetFormatError naming the key, the value and the file otherwise."""
    if (not isinstance(value, str) or value in ("", ".", "..") or "/" in value or "\\" in value or "\0" in value
            or Path(value).is_absolute()):
        raise DatasetFormatError(f"{path}: {key} is {value!r}; expected a plain folder name inside the dataset "
                                 "(such as 'demo_000' or 'shard_00000': no '/', no '..', not an absolute path)")
    return value


def inside(child: Path, parent: Path, what: str) -> Path:
    """`child`, resolved (symlinks and '..'), if it lies inside `parent` (resolved); else a DatasetFormatError: checked
    before anything is written to or removed from `child`."""
    real, root = Path(child).resolve(), Path(parent).resolve()
    if real != root and root not in real.parents:
        raise DatasetFormatError(f"{what}: {child} resolves to {real}, outside {root}; refused before anything is "
                                 "written")
    return real


# Writes refused for want of room: the disk full, the user's quota, or the process's file-size limit.
NO_SPACE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG}


def out_of_space(exc: BaseException | None) -> bool:
    """Whether `exc` (or an exception it was raised from) is a write refused for want of room."""
    return _refused_write(exc) is not None


def _refused_write(exc: BaseException | None) -> OSError | None:
    """The OSError in `exc`'s chain (`exc` or one it was raised from) that refused a write for want of room, or
    None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, OSError) and exc.errno in NO_SPACE_ERRNOS:
            return exc
        exc = exc.__cause__ or exc.__context__
    return None


def _free_mb(path: Path) -> str:
    probe = Path(path)
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        return f"{shutil.disk_usage(probe).free / 2**20:.1f} MB"
    except OSError:
        return "an unknown amount"


def no_space_message(folder: Path, what: str = "--out", exc: BaseException | None = None) -> str:
    """The one message of every command whose write was refused for want of room while it wrote `folder` (its
    `what`). With the error `exc` it names the file refused: when that lies outside `folder` (a --lerobot export,
    --save-model, the cache), that file's folder is the one that filled, not `what`'s; a file-size limit (EFBIG,
    `ulimit -f`) and a quota (EDQUOT) are said to be those, not a full disk. The free space is read when the
    message is made: after the command's own temporaries are removed."""
    refused = _refused_write(exc)
    where = Path(folder)
    filename = getattr(refused, "filename", None)
    if filename:
        path = Path(filename).absolute()
        try:
            path.relative_to(Path(folder).absolute())
            inside = True
        except ValueError:
            inside = False
        if not inside:
            where, what = path.parent, f"a place on another disk for {path.parent}"
    kept = ("What was being written was under a temporary name and is removed; what was finished before is kept")
    if refused is not None and refused.errno == errno.EFBIG:
        return (f"{filename or where}: the file grew past this process's file-size limit (`ulimit -f`: EFBIG), "
                f"not a full disk ({_free_mb(where)} free there now); raise the limit (`ulimit -f unlimited`) and "
                f"run again. {kept}")
    if refused is not None and refused.errno == errno.EDQUOT:
        return (f"{where}: your disk quota is used up writing it (EDQUOT; {_free_mb(where)} free on the disk now); "
                f"free some of your files or give {what}. {kept}")
    return (f"{where}: out of disk space writing it ({_free_mb(where)} free there now, after removing what was "
            f"half-written); free some space or give {what} on another disk. {kept}")


@contextlib.contextmanager
def temporaries_removed_when_full(folder: Path):
    """Around a writer of `folder` that holds its lock (so no `.<name>.tmp-PID` entry is another run's): when the
    disk fills, every temporary entry in `folder` and its sub-folders (the workers' unfinished shards or demos) is
    removed before the error goes on, so the space comes back and nothing half-written stays."""
    try:
        yield
    except OSError as exc:
        if out_of_space(exc):
            folder = Path(folder)
            for stale in [*folder.glob(".*.tmp-*"), *folder.glob("*/.*.tmp-*")]:
                if stale.is_dir() and not stale.is_symlink():
                    shutil.rmtree(stale, ignore_errors=True)
                else:
                    stale.unlink(missing_ok=True)
        raise


def check_output_file(path: Path, flag: str) -> None:
    """Before any work: `path` can be written as a file: not an existing folder, its folder creatable and writable.
    A DatasetFormatError (a folder in the way) or PermissionError naming `flag` and the path otherwise."""
    path = Path(path)
    if path.is_dir():
        raise DatasetFormatError(f"{flag} {path}: is a folder; expected the path of the file to write (e.g. "
                                 f"{path / 'model.pt'})")
    check_writable(path.parent)


def check_writable(folder: Path) -> None:
    """Before any work is done: `folder` (which need not exist yet) can be created and written, as far as the
    nearest existing folder above it says (permissions, a file in the way). A PermissionError naming it otherwise.
    Nothing is created."""
    folder = Path(folder).absolute()
    probe = folder
    try:
        while not probe.exists():
            probe = probe.parent
    except PermissionError as exc:
        raise PermissionError(f"output folder {folder} is not writable: no permission to look into "
                              f"{exc.filename or probe}") from exc
    if not probe.is_dir():
        raise PermissionError(f"output folder {folder} is not writable: {probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise PermissionError(f"output folder {folder} is not writable: no write permission on {probe}")


def dataset_scene(root: Path | str | None) -> tuple[RenderConfig, str]:
    """The render config a dataset's manifest records (robot frames or human demos), and where it came from; the
    defaults when there is no such dataset or record."""
    manifest = Path(root) / MANIFEST if root else None
    if manifest is not None and manifest.is_file():
        cfg = read_json(manifest, "manifest").get("config")
        if isinstance(cfg, dict):
            return typed_config.from_dict(RenderConfig, cfg, f"{manifest} (config)"), str(manifest)
    return RenderConfig(), "defaults (configs/render/default.yaml)"
