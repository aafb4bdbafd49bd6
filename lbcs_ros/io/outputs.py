# SPDX-License-Identifier: Apache-2.0
"""Writing what a command makes: never over one of its inputs, never half a file.

- `input_named`: the input that an output path is (the same file, through a symlink or a
  hard link too, or the same path before the file exists), so that ``--out`` cannot
  replace the scenario or the bag it was made from;
- `write_text_atomically`: the text goes to a temporary file beside the target, which is
  renamed over it only when complete: a full disk leaves the old file (or none), never a
  truncated one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TextIO


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet): compare where they point
        return a.resolve() == b.resolve()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def input_named(out: str | Path, inputs: Iterable[str | Path]) -> Path | None:
    """The first of `inputs` that `out` names (the same file), else None."""
    target = Path(out)
    for path in inputs:
        if _same(target, Path(path)):
            return Path(path)
    return None


def write_text_atomically(path: str | Path, write: Callable[[TextIO], None]) -> None:
    """Call `write` on a temporary file beside `path`, then rename it to `path`.

    Raises OSError (with the temporary file removed) when the text cannot be written
    whole; `path` is then as it was. A `path` that is not a regular file (``/dev/null``,
    a FIFO) is written directly: it cannot be replaced by a rename.
    """
    target = Path(path)
    if target.exists() and not target.is_file():
        with target.open("w", encoding="utf-8") as out:
            write(out)
        return
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                dir=target.parent if str(target.parent) else ".")
    try:
        os.fchmod(fd, target.stat().st_mode & 0o777 if target.exists() else 0o666 & ~_umask())
        with os.fdopen(fd, "w", encoding="utf-8") as out:
            write(out)
            out.flush()
            os.fsync(out.fileno())
        os.replace(name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(name)
        raise
