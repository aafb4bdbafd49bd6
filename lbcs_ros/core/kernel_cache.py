# SPDX-License-Identifier: Apache-2.0
"""numba's cache of the core's kernels, kept in step with all of the core's sources.

numba checks a cached kernel against the stamp of its own file only, but the integrator's
kernels take in the small functions of other files (`core.jit.inline`): after an edit there
(a checkout, an editable install, `colcon build --symlink-install` and a `git pull`) they
would run the old code. So the kernels in the core's ``__pycache__`` are discarded when any
source of the core changed since they were compiled.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

STAMP = "lbcs_core_sources.sha256"
CORE = Path(__file__).resolve().parent


def sources_digest(core: Path) -> str:
    digest = hashlib.sha256()
    for source in sorted(core.glob("*.py")):
        digest.update(source.name.encode() + b"\0" + source.read_bytes() + b"\0")
    return digest.hexdigest()


def discard_stale(core: Path = CORE) -> bool:
    """Remove the cached kernels of `core` if its sources changed; True if any were removed.

    Not with ``NUMBA_CACHE_DIR`` (a place of the user's own), nor where ``__pycache__`` is
    not writable (numba then caches per user; an installed package changes only as a whole).
    """
    cache = core / "__pycache__"
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    try:
        cache.mkdir(exist_ok=True)  # stamped before the first kernel is written into it
    except OSError:
        return False
    if not os.access(cache, os.W_OK):
        return False
    stamp = cache / STAMP
    digest = sources_digest(core)
    try:
        if stamp.read_text(encoding="ascii") == digest:
            return False
    except (OSError, UnicodeDecodeError):
        pass
    removed = False
    try:
        for kernel in cache.glob("*.nb[ic]"):
            kernel.unlink(missing_ok=True)
            removed = True
        partial = cache / f"{STAMP}.{os.getpid()}"
        partial.write_text(digest, encoding="ascii")
        partial.replace(stamp)  # whole, for a process starting beside this one
    except OSError:
        pass
    return removed
