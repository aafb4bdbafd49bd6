# SPDX-License-Identifier: Apache-2.0
"""The one error type of the core."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario (or a parameter set from it) that cannot be run as written.

    `field` is the dotted path of the offending key (``gains.mu``, ``obstacles[3]``),
    so every message reads as one line: ``gains.mu: must be > 0, got -1``.
    """

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


class UnreachableError(ScenarioError):
    """The planner found no collision-free way (`planning.Unreachable`): ``target:
    unreachable: <reason>``. Raised before any motion; `lbcs simulate` exits 1 on it."""


class ScenarioFileError(ScenarioError):
    """A scenario file that `lbcs_ros.io.files` cannot read as YAML; `field` is the file, the
    message the reason alone (every caller prints the file's name before it)."""

    def __init__(self, path: str, reason: str) -> None:
        reason = " ".join(reason.split())  # one line, whatever the file held
        ValueError.__init__(self, reason)
        self.field = path
        self.reason = reason
