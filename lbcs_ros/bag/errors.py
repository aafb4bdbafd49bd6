# SPDX-License-Identifier: Apache-2.0
"""The one error type of the bag package."""

from __future__ import annotations


class BagError(Exception):
    """A bag that cannot be read, written, recovered or played as asked.

    `where` names the file, topic or field; `reason` says what is wrong. The message is
    always one line, ``<where>: <reason>``, so a CLI can print it as is.
    """

    def __init__(self, where: str, reason: str) -> None:
        where = " ".join(str(where).split())
        reason = " ".join(str(reason).split())
        super().__init__(f"{where}: {reason}")
        self.where = where
        self.reason = reason
