# SPDX-License-Identifier: Apache-2.0
"""The one switch between compiled and interpreted equations.

Each equation is a plain function over floats and float arrays, decorated with `jit`: numba
compiles it (nopython, IEEE arithmetic, numpy's error model: x / 0 is inf), cached in
``__pycache__``; with ``LBCS_JIT=0`` the same function runs as Python (test/test_jit.py
compares). `inline`: compiled callers take the body in (inline="always": no call, no
reference counting of the world's arrays; same arithmetic); their cached kernels go when
any core source changes (`lbcs_ros.core.kernel_cache`). `lbcs warm` compiles after installing.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

from lbcs_ros.core.kernel_cache import discard_stale

F = TypeVar("F", bound=Callable[..., Any])

ENABLED = os.environ.get("LBCS_JIT", "1").strip().lower() not in ("0", "false", "no", "off")

if ENABLED:
    import numba

    discard_stale()  # before a kernel is loaded from the cache
    def jit(fn: F) -> F:
        """Compile `fn` with numba (nopython, cached, IEEE arithmetic, inf on x / 0)."""
        return numba.njit(cache=True, error_model="numpy")(fn)  # type: ignore[no-any-return]

    def inline(fn: F) -> F:
        """`jit`, and inlined into the compiled functions that call `fn`."""
        return numba.njit(cache=True, error_model="numpy",  # type: ignore[no-any-return]
                          inline="always")(fn)
else:
    def jit(fn: F) -> F:
        """LBCS_JIT=0: `fn` itself, interpreted."""
        return fn

    inline = jit


def prepare_jit() -> None:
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
