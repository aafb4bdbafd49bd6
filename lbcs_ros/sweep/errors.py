# SPDX-License-Identifier: Apache-2.0
"""The one error type of the sweep package."""

from __future__ import annotations


class SweepError(ValueError):
    """A sweep spec, or a results file, that cannot be used as written.

    `field` names the offending spec key (``gains.grid.lambda``) or option (``--out``), so
    every message reads as one line: ``worlds.count: must be a whole number >= 1, got 0``.
    """

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
