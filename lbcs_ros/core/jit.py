# SPDX-License-Identifier: Apache-2.0
"""The one switch between compiled and interpreted equations.

Every equation of the core is a plain function over floats and float arrays, decorated
with `jit`: numba compiles it (nopython, cached in ``__pycache__`` beside the source), or,
with ``LBCS_JIT=0`` in the environment, the very same function runs as Python, for a
debugger or a profiler. Both give the same numbers (test/test_jit.py runs a sample both
ways): numba is asked for IEEE arithmetic (no fastmath, so no reassociation or fused
multiply-add) and numpy's error model (x / 0 is inf, as it was in the numpy code).

The first import in a fresh install compiles every kernel once (tens of seconds); later
processes load the cache. `lbcs warm` (`lbcs_ros.cli.warm`) does that once, e.g. right
after installing.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

ENABLED = os.environ.get("LBCS_JIT", "1").strip().lower() not in ("0", "false", "no", "off")

if ENABLED:
    import numba

    def jit(fn: F) -> F:
        """Compile `fn` with numba (nopython, cached, IEEE arithmetic, inf on x / 0)."""
        return numba.njit(cache=True, error_model="numpy")(fn)  # type: ignore[no-any-return]
else:
    def jit(fn: F) -> F:
        """LBCS_JIT=0: `fn` itself, interpreted."""
        return fn


def prepare() -> None:
    """Do numba's one-time set-up of its compiler now, e.g. in a thread while a node starts.

    The first kernel call of a process would do it (about half a second). numba's probe for
    BLAS in it imports scipy.linalg (another third of a second); the kernels use no linear
    algebra, so the probe is told there is none.
    """
    if not ENABLED:
        return
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    probe = "scipy.linalg.cython_blas"
    hide = probe not in sys.modules
    with global_compiler_lock:
        if hide:
            sys.modules[probe] = None  # type: ignore[assignment]  # import -> ImportError
        try:
            cpu_target.typing_context.refresh()
            cpu_target.target_context.refresh()
        finally:
            if hide and sys.modules.get(probe, "") is None:
                del sys.modules[probe]
