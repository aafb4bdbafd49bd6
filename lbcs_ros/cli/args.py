# SPDX-License-Identifier: Apache-2.0
"""The command line's argument parser and value types: a usage error is one line, exit 2."""

from __future__ import annotations

import argparse
import math
from typing import NoReturn


class OneLineParser(argparse.ArgumentParser):
    """argparse, with a usage error printed as one line (not the usage block and the error)."""

    def error(self, message: str) -> NoReturn:
        reason = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {reason} (see {self.prog} --help)\n")


def positive_finite(text: str) -> float:
    """A finite number > 0 (``--timeout``, ``--time-scale``): not 0, NaN, inf or < 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value
