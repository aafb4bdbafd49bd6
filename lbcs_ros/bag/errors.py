# SPDX-License-Identifier: Apache-2.0
"""The one error type of the bag package, and what its reader and writer share."""

from __future__ import annotations

import abc
from types import TracebackType
from typing import Self

from lbcs_ros.io.files import OneLineError


class BagError(OneLineError):
    """A bag that cannot be read, written, recovered or played as asked.

    `where` names the file, topic or field; `reason` says what is wrong. The message is
    always one line, ``<where>: <reason>``, so a CLI can print it as is.
    """


class Opened(abc.ABC):
    """A bag file used as ``with X(...) as x:``: `open` on entering, `close` on leaving."""

    @abc.abstractmethod
    def open(self) -> Self: ...

    @abc.abstractmethod
    def close(self) -> None: ...

    def __enter__(self) -> Self:
        return self.open()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
