# SPDX-License-Identifier: Apache-2.0
"""`lbcs warm`: compile the core's kernels into numba's cache, once per install."""

from __future__ import annotations

import argparse

from lbcs_ros.core import jit


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "warm", help="compile the core's kernels once (after installing)",
        description="Compile every numba kernel of the core and the nodes into numba's cache "
        "(__pycache__ beside the sources, or NUMBA_CACHE_DIR), so that later processes, the "
        "nodes among them, start without compiling. With LBCS_JIT=0 there is nothing to do.")
    p.set_defaults(func=lambda _args: main())


def main() -> int:
    seconds = jit.warm()
    what = "compiled or loaded" if jit.ENABLED else "interpreted (LBCS_JIT=0): nothing to compile"
    print(f"lbcs warm: kernels {what} in {seconds:.1f} s")
    return 0
