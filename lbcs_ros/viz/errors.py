# SPDX-License-Identifier: Apache-2.0
"""The one error type of the plotting package."""

from __future__ import annotations


class PlotError(ValueError):
    """A run or a request that cannot be plotted; the message is always one line."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))
