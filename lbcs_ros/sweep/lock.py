# SPDX-License-Identifier: Apache-2.0
"""One writer per results file: ``<out>.lock``, held with `fcntl.flock` while a sweep runs.

Two sweeps on one `--out` would both append the same (world, gain set) pairs. The first
takes an exclusive, non-blocking lock on ``<out>.lock`` and writes its pid into it; a
second is refused with a `SweepError` naming the file and that pid. The kernel drops the
lock when the holder dies (even SIGKILL), so a stale file never blocks a retry; a clean
exit also removes it, leaving no debris.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from lbcs_ros.sweep.errors import SweepError


def lock_path(out: Path) -> Path:
    return out.with_name(out.name + ".lock")


@contextlib.contextmanager
def results_lock(out: Path) -> Iterator[None]:
    """Hold the lock of results file `out` for the block. Raises `SweepError` if taken."""
    path = lock_path(out)
    created = [d for d in (path.parent, *path.parent.parents) if not d.exists()]
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd = _acquire(path, out)
    except BaseException:
        _remove_empty(created)
        raise
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        # Unlink before unlocking: a waiter that opened this inode re-checks it (below).
        with contextlib.suppress(OSError):
            path.unlink()
        os.close(fd)
        _remove_empty(created)


def _remove_empty(folders: list[Path]) -> None:
    """Remove the folders made for the lock if the sweep wrote nothing into them."""
    for folder in folders:  # innermost first
        try:
            folder.rmdir()
        except OSError:  # not empty (results were written), or not ours to remove
            return


def _acquire(path: Path, out: Path) -> int:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            raise SweepError("--out", f"{out} is being written by another lbcs sweep"
                             f"{_holder(path)}; wait for it to finish or choose another "
                             "--out") from None
        # The holder may have removed the file between our open and our lock: then we
        # locked an orphaned inode, and must lock the file now at `path` instead.
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


def _holder(path: Path) -> str:
    try:
        pid = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError):
        return ""
    return f" (pid {pid}, lock {path.name})" if pid.isdigit() else f" (lock {path.name})"
