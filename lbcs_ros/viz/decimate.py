# SPDX-License-Identifier: Apache-2.0
"""Decimation: never hand matplotlib more points than the figure can show.

A 100,000-step run drawn point by point makes a slow figure and a huge SVG, but a plain
stride would hide the spikes that matter (a steering angle past phi_max for one step).
`minmax_indices` keeps, per pixel column, each series' smallest and largest sample, so
every extreme stays visible; `path_indices` does the same job for an x-y path by keeping
only the samples that move to another half-pixel cell.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

IntArray = NDArray[np.int64]


def minmax_indices(series: Sequence[np.ndarray] | np.ndarray, buckets: int) -> IntArray:
    """Sorted sample indices that keep each series' min and max in each of `buckets`
    runs of consecutive samples, and the first and last sample.

    All series have the same length. With at most 2 * `buckets` samples nothing is
    dropped. NaN samples never win a min or max (a bucket of NaNs keeps one of them).
    """
    arrays = [np.asarray(s, dtype=float) for s in ([series] if isinstance(series, np.ndarray)
                                                   and series.ndim == 1 else series)]
    n = len(arrays[0]) if arrays else 0
    buckets = max(int(buckets), 1)
    if n <= 2 * buckets:
        return np.arange(n, dtype=np.int64)
    k = -(-n // buckets)  # samples per bucket, rounded up
    rows = -(-n // k)
    pad = rows * k - n
    keep = [np.array([0, n - 1], dtype=np.int64)]
    base = np.arange(rows, dtype=np.int64) * k
    for a in arrays:
        if len(a) != n:
            raise ValueError("minmax_indices: series differ in length")
        lo = np.where(np.isnan(a), np.inf, a)
        hi = np.where(np.isnan(a), -np.inf, a)
        # Pad with the last value: it never changes a bucket's min or max.
        lo = np.pad(lo, (0, pad), mode="edge").reshape(rows, k)
        hi = np.pad(hi, (0, pad), mode="edge").reshape(rows, k)
        keep.append(np.minimum(base + np.argmin(lo, axis=1), n - 1))
        keep.append(np.minimum(base + np.argmax(hi, axis=1), n - 1))
    return np.unique(np.concatenate(keep))


def path_indices(x: np.ndarray, y: np.ndarray, width_px: int, height_px: int,
                 limits: tuple[float, float, float, float] | None = None) -> IntArray:
    """Sorted indices of an x-y path worth drawing in a `width_px` x `height_px` axes.

    A path of at most 2 (width + height) points is kept whole. A longer one keeps the
    first and last point and every point that enters another half-pixel cell of
    `limits` (xmin, xmax, ymin, ymax; default: the path's extent); if that is still too
    many (a path that dithers between cells), an even stride of those.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = len(x)
    cap = 2 * (max(int(width_px), 1) + max(int(height_px), 1))
    if n <= cap:
        return np.arange(n, dtype=np.int64)
    if limits is None:
        limits = (float(np.nanmin(x)), float(np.nanmax(x)), float(np.nanmin(y)),
                  float(np.nanmax(y)))
    xmin, xmax, ymin, ymax = limits
    sx = max(xmax - xmin, 1e-300) / (2 * max(int(width_px), 1))
    sy = max(ymax - ymin, 1e-300) / (2 * max(int(height_px), 1))
    cx = np.floor((x - xmin) / sx)
    cy = np.floor((y - ymin) / sy)
    moved = np.empty(n, dtype=bool)
    moved[0] = True
    moved[1:] = (cx[1:] != cx[:-1]) | (cy[1:] != cy[:-1])
    moved[-1] = True
    kept = np.flatnonzero(moved).astype(np.int64)
    if len(kept) > cap:
        stride = -(-len(kept) // cap)
        kept = np.unique(np.concatenate([kept[::stride], [n - 1]])).astype(np.int64)
    return kept


def boundary_indices(subsystem: np.ndarray) -> IntArray:
    """The last sample of each interval of constant subsystem and the first of the next."""
    first = np.flatnonzero(np.diff(subsystem)) + 1
    return np.unique(np.concatenate([first - 1, first])).astype(np.int64)


def runs_by_subsystem(kept: IntArray, subsystem: np.ndarray,
                      connect: bool) -> dict[int, list[IntArray]]:
    """Split the kept samples into runs of constant subsystem, grouped by p.

    The segment between two kept samples belongs to the subsystem of its first one.
    With `connect` each run also takes the first sample of the next run (a path stays
    continuous); without it (the Lyapunov function jumps at a switch) it does not.
    """
    out: dict[int, list[IntArray]] = {}
    if len(kept) == 0:
        return out
    p = np.asarray(subsystem)[kept]
    starts = np.concatenate([[0], np.flatnonzero(np.diff(p)) + 1])
    ends = np.concatenate([starts[1:], [len(kept)]])
    for s, e in zip(starts, ends, strict=True):
        stop = e + 1 if connect and e < len(kept) else e
        out.setdefault(int(p[s]), []).append(kept[s:stop])
    return out


def join_runs(runs: Sequence[IntArray], values: np.ndarray) -> np.ndarray:
    """`values` at the runs' indices, one array, with NaN between runs (one Line2D)."""
    parts: list[np.ndarray] = []
    for i, r in enumerate(runs):
        if i:
            parts.append(np.array([np.nan]))
        parts.append(np.asarray(values, dtype=float)[r])
    return np.concatenate(parts) if parts else np.array([], dtype=float)
