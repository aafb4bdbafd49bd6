# SPDX-License-Identifier: Apache-2.0
"""`lbcs warm` in a fresh interpreter, then which of the named kernels it left uncompiled."""

from __future__ import annotations

import subprocess
import sys

_CHECK = """
import importlib
from lbcs_ros.cli.warm import warm_kernels
warm_kernels()
kernels = [getattr(importlib.import_module(m), k) for m, k in {names!r}]
missing = [k.__name__ for k in kernels if not k.signatures]
assert not missing, missing
"""


def assert_warm_compiles(names: list[tuple[str, str]]) -> None:
    """Each (module, kernel) has a compiled signature after `warm_kernels()` alone."""
    done = subprocess.run([sys.executable, "-c", _CHECK.format(names=names)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
