"""One writer per output folder: an OS file lock that dies with its process.

    with output_lock(out, "render robot"):     # raises OutputLocked while another live run holds `out`
        ...

The lock is `flock` on a small file beside the folder, `.<name>.lock` in its parent (beside, not inside: the
report and conversion folders are renamed into place whole, which would take a lock file inside with them). The
kernel releases it when the holding process ends, however it ends (SIGKILL included), so a dead run never leaves
a stale lock behind (at most a stale file, which the next run takes over): its unfinished work is cleaned up and
resumed by the next run, as before. The file holds who has the lock (pid, command, start time) so that the
refusal can name the other run, and is removed when the run ends.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path


class OutputLocked(RuntimeError):
    """Another live process is writing the same output folder."""


def lock_path(folder: Path) -> Path:
    """The lock of the real folder: a symlink to it (or a path through one) takes the same lock."""
    folder = Path(folder).resolve()
    return folder.parent / f".{folder.name}.lock"


@contextlib.contextmanager
def output_lock(folder: Path, what: str) -> Iterator[Path]:
    """Hold the lock of `folder` (its parent is created if missing) for the duration of the block."""
    path = lock_path(folder)
    fd = _acquire(path, folder)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"pid": os.getpid(), "what": what, "command": " ".join(sys.argv),
                                 "since": time.strftime("%Y-%m-%d %H:%M:%S")}).encode())
        yield path
    finally:
        # Unlinked while still held, so a run that opened the old file finds it gone and retries (`_acquire`).
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


def _acquire(path: Path, folder: Path) -> int:
    while True:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise PermissionError(f"output folder {folder} is not writable (its lock file {path} cannot be "
                                  f"created: {exc.strerror or exc})") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_holder(fd)
            os.close(fd)
            raise OutputLocked(f"{folder}: another run is writing this folder ({holder}); wait for it to finish "
                               "or choose another --out") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # the holder removed the file between our open and our lock: take the new one


def _read_holder(fd: int) -> str:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        info = json.loads(os.read(fd, 4096).decode() or "{}")
    except (OSError, ValueError):
        info = {}
    if not info:
        return "its process is still running"
    return f"'{info.get('what')}', pid {info.get('pid')}, since {info.get('since')}: {info.get('command')}"
