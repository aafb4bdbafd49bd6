# SPDX-License-Identifier: Apache-2.0
"""The one switch between compiled and interpreted equations.

Every equation of the core is a plain function over floats and float arrays, decorated with
`jit`: numba compiles it (nopython, IEEE arithmetic without fastmath, numpy's error model:
x / 0 is inf), cached in ``__pycache__`` beside the source; with ``LBCS_JIT=0`` in the
environment the same function runs as Python, for a debugger (test/test_jit.py compares).
A fresh install compiles once, in the first process (`lbcs warm` does it on purpose).
`inline` is `jit` for the small functions of the integrator's inner loop: compiled callers
take their body in (numba's inline="always"): no call, no reference counting of the world's
arrays, one sine and cosine of the heading for a law and (41). Same arithmetic.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

ENABLED = os.environ.get("LBCS_JIT", "1").strip().lower() not in ("0", "false", "no", "off")

if ENABLED:
    import numba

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
