# SPDX-License-Identifier: Apache-2.0
"""Results files: one row per (world, gain set), appended as chunks finish.

CSV is the working format: rows are appended and flushed after every chunk, so an
interruption (even SIGKILL) keeps every finished chunk; a last line cut off mid-write is
dropped when the file is opened again. A finished sweep's file is rewritten sorted by
(world, gain set), so the same sweep gives the same bytes however it was scheduled.

Parquet (an out path ending in .parquet, with pyarrow importable) cannot be appended to,
so rows go to a CSV journal beside it (``<out>.journal.csv``) and are merged into the
Parquet file whenever a session ends, interrupted or not.
"""

from __future__ import annotations

import contextlib
import csv
import importlib.util
import io
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import IO, Any, Protocol

from lbcs_ros.io.files import decode_text
from lbcs_ros.sweep.chunk import BOOL_COLUMNS, FLOAT_COLUMNS, GAIN_PREFIX, INT_COLUMNS, Row
from lbcs_ros.sweep.errors import SweepError
from lbcs_ros.sweep.signals import deferred_signals


class Store(Protocol):
    """What the runner needs of a results file."""

    path: Path

    def exists(self) -> bool: ...
    def remove(self) -> None: ...
    def read(self) -> list[Row]: ...
    def append(self, rows: Sequence[Row]) -> None: ...
    def close(self, complete: bool) -> None: ...


def open_store(out: Path, columns: tuple[str, ...]) -> tuple[Store, str | None]:
    """The store for `out`, and a warning when Parquet falls back to CSV."""
    if out.suffix == ".parquet":
        if importlib.util.find_spec("pyarrow") is not None:
            return ParquetStore(out, columns), None
        csv_out = out.with_suffix(".csv")
        return CsvStore(csv_out, columns), (f"pyarrow is not installed: writing CSV to "
                                            f"{csv_out} instead of {out}")
    return CsvStore(out, columns), None


def format_value(value: Any) -> str:
    """A cell: empty for None, repr for floats (round-trips exactly, inf and nan too)."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def parse_value(column: str, text: str) -> Any:
    """The typed value of a CSV cell of `column`."""
    if text == "":
        return None
    if column in INT_COLUMNS:
        return int(text)
    if column in FLOAT_COLUMNS:
        return float(text)
    if column in BOOL_COLUMNS:
        if text not in ("True", "False"):
            raise ValueError(f"not True or False: {text!r}")
        return text == "True"
    if column.startswith(GAIN_PREFIX):
        try:
            return float(text)
        except ValueError:
            return text
    return text


class CsvStore:
    """A CSV results file, appended to and flushed per chunk."""

    def __init__(self, path: Path, columns: tuple[str, ...]) -> None:
        self.path = path
        self.columns = columns
        self._file: IO[str] | None = None

    def exists(self) -> bool:
        return self.path.exists()

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)

    def read(self) -> list[Row]:
        """The rows so far; drops a last line cut off mid-write.

        Raises `SweepError` (one line naming the file and line) for a file that is not
        this spec's results: other columns, not UTF-8, not CSV, a bad cell.
        """
        if not self.path.exists():
            return []
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):  # cut mid-write: `append` drops it on disk
            data = data[:data.rfind(b"\n") + 1]
        text = decode_text(data, str(self.path), lambda where, why:
                           SweepError("--out", f"{where}: {why}; pass --restart to overwrite "
                                      "it"))
        reader = csv.reader(io.StringIO(text, newline=""))
        try:
            return self._rows(reader)
        except csv.Error as exc:
            raise SweepError("--out", f"{self.path}: line {reader.line_num}: not CSV "
                             f"({exc}); pass --restart to overwrite it") from None

    def _rows(self, reader: Any) -> list[Row]:
        header = next(reader, None)
        if header is None:
            return []
        if tuple(header) != self.columns:
            raise SweepError("--out", f"{self.path}: its columns are not this spec's "
                             "(pass --restart to overwrite it)")
        rows = []
        for cells in reader:
            line = reader.line_num
            if len(cells) != len(self.columns):
                raise SweepError("--out", f"{self.path}: line {line} has {len(cells)} "
                                 f"cells, not {len(self.columns)}")
            try:
                rows.append({c: parse_value(c, v)
                             for c, v in zip(self.columns, cells, strict=True)})
            except ValueError as exc:
                raise SweepError("--out", f"{self.path}: line {line}: {exc}") from None
        return rows

    def _drop_partial_line(self) -> None:
        with self.path.open("rb+") as f:
            data = f.read()
            if data and not data.endswith(b"\n"):
                f.truncate(data.rfind(b"\n") + 1)

    def append(self, rows: Sequence[Row]) -> None:
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        if self._file is None:
            if self.path.exists():
                self._drop_partial_line()  # the new rows must not continue a cut line
            new = not self.path.exists() or self.path.stat().st_size == 0
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = self.path.open("a", newline="", encoding="utf-8")
            if new:
                writer.writerow(self.columns)
        writer.writerows([format_value(r[c]) for c in self.columns] for r in rows)
        with deferred_signals():  # a chunk's rows land whole, never cut by Ctrl-C
            self._file.write(buf.getvalue())
            self._file.flush()  # a finished chunk survives whatever stops this process

    def close(self, complete: bool) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        if complete and self.path.exists():
            self.write_all(sorted_rows(self.read()))

    def write_all(self, rows: Iterable[Row]) -> None:
        """Replace the file with `rows`, atomically."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(self.columns)
            writer.writerows([format_value(r[c]) for c in self.columns] for r in rows)
        os.replace(tmp, self.path)


class ParquetStore:
    """A Parquet results file plus the CSV journal of the current session."""

    def __init__(self, path: Path, columns: tuple[str, ...]) -> None:
        self.path = path
        self.columns = columns
        self.journal = CsvStore(path.with_name(path.name + ".journal.csv"), columns)

    def exists(self) -> bool:
        return self.path.exists() or self.journal.exists()

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)
        self.journal.remove()

    def read(self) -> list[Row]:
        import pyarrow.parquet as pq

        rows: list[Row] = []
        if self.path.exists():
            table = pq.read_table(self.path)
            if tuple(table.column_names) != self.columns:
                raise SweepError("--out", f"{self.path}: its columns are not this spec's "
                                 "(pass --restart to overwrite it)")
            rows = table.to_pylist()
        return rows + self.journal.read()

    def append(self, rows: Sequence[Row]) -> None:
        self.journal.append(rows)

    def close(self, complete: bool) -> None:
        """Merge the journal into the Parquet file (sorted), then drop the journal."""
        self.journal.close(complete=False)
        if not self.journal.exists():
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = sorted_rows(self.read())
        table = pa.Table.from_pylist(rows, schema=_schema(self.columns, rows))
        tmp = self.path.with_name(self.path.name + ".tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, self.path)
        with contextlib.suppress(FileNotFoundError):
            self.journal.remove()


def _schema(columns: tuple[str, ...], rows: Sequence[Row]) -> Any:
    import pyarrow as pa

    def kind(c: str) -> Any:
        if c in INT_COLUMNS:
            return pa.int64()
        if c in FLOAT_COLUMNS:
            return pa.float64()
        if c in BOOL_COLUMNS:
            return pa.bool_()
        if c.startswith(GAIN_PREFIX):
            sample = next((r[c] for r in rows if r[c] is not None), 0.0)
            return pa.float64() if isinstance(sample, float) else pa.string()
        return pa.string()

    return pa.schema([(c, kind(c)) for c in columns])


def unique_rows(rows: Iterable[Row]) -> list[Row]:
    """The first row of each (world, gain set) pair, in the order given.

    Runs are deterministic, so a pair written twice (two sweeps on one file, before the
    lock) is the same run twice: it must count once in the summary and the resume.
    """
    seen: set[tuple[Any, Any]] = set()
    out = []
    for r in rows:
        key = (r.get("world"), r.get("gains"))
        if key[0] is None or key not in seen:  # a row without a world is no sweep's: keep
            seen.add(key)
            out.append(r)
    return out


def sorted_rows(rows: Iterable[Row]) -> list[Row]:
    """Unique rows sorted by (world, gain set): a finished file's order."""
    return sorted(unique_rows(rows), key=lambda r: (r["world"], r["gains"]))
