# SPDX-License-Identifier: Apache-2.0
"""Per-gain-set summary of a sweep: success rate with a 95% Wilson interval, and the best set.

Rates are over the valid runs (n): rows with status "invalid" (the world could not be
placed), "unreachable" (planned landmarks: the planner, which is complete, proved there is
no way through) or "error" (the simulation raised) are counted apart. `replans` totals
the replans after stalls of planned runs. The best gain set is the
one with the highest lower bound of the success interval (ties: the higher rate, then the
shorter mean time), the set that is most surely good rather than luckiest.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from lbcs_ros.sweep.chunk import ERROR, INVALID, UNREACHABLE, Row
from lbcs_ros.sweep.store import unique_rows

Z95 = 1.959963984540054  # the 97.5% quantile of the standard normal


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for k successes in n trials ((0, 1) for n = 0)."""
    if n == 0:
        return 0.0, 1.0
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # At k = 0 and k = n the bound is exactly 0 or 1; the formula leaves rounding there.
    lo = 0.0 if k == 0 else centre - half
    hi = 1.0 if k == n else centre + half
    return lo, hi


@dataclass(frozen=True)
class GainSummary:
    """One gain set's line of the summary table."""

    gains: int
    label: str
    rows: int
    invalid: int
    errors: int
    n: int
    reached: int
    stalled: int
    collided: int
    timeout: int
    step_underflow: int
    success_rate: float
    success_low: float
    success_high: float
    stall_rate: float
    collision_rate: float
    mean_time: float
    mean_path_length: float
    best: bool = False
    unreachable: int = 0
    replans: int = 0
    replanned: int = 0  # runs with at least one replan
    collisions_robot: int | None = None  # moving obstacles only (issue 20): by kind
    collisions_struck: int | None = None
    blocked: int | None = None  # the scanned loop's: at a track's predicted disk, no true one


def summarise(rows: Iterable[Row], labels: Sequence[str]) -> list[GainSummary]:
    """One `GainSummary` per gain set (index into `labels`), best one flagged.

    A (world, gain set) pair found more than once counts once (its first row).
    """
    by_set: dict[int, list[Row]] = {j: [] for j in range(len(labels))}
    for r in unique_rows(rows):
        by_set.setdefault(int(r["gains"]), []).append(r)
    out = [_one(j, labels[j] if j < len(labels) else f"set {j}", rs)
           for j, rs in sorted(by_set.items())]
    ranked = [s for s in out if s.n]
    if not ranked:
        return out
    best = max(ranked, key=lambda s: (s.success_low, s.success_rate,
                                      -s.mean_time if math.isfinite(s.mean_time) else -math.inf))
    return [GainSummary(**{**asdict(s), "best": s.gains == best.gains}) for s in out]


def _one(j: int, label: str, rows: list[Row]) -> GainSummary:
    status = [r["status"] for r in rows]
    valid = [r for r in rows if r["status"] not in (INVALID, ERROR, UNREACHABLE)]
    n = len(valid)
    ok = [r for r in valid if r["status"] == "reached"]
    k = len(ok)
    lo, hi = wilson_interval(k, n)

    def rate(count: int) -> float:
        return count / n if n else math.nan

    def mean(key: str) -> float:
        return sum(float(r[key]) for r in ok) / k if k else math.nan

    stalled = status.count("stalled")
    collided = status.count("collision")
    replans = [int(r.get("replans") or 0) for r in valid]
    kinds = {c: sum(int(r.get(c) or 0) for r in valid)
             if any(r.get(c) is not None for r in rows) else None
             for c in ("collisions_robot", "collisions_struck", "blocked")}
    return GainSummary(
        gains=j, label=label, rows=len(rows), invalid=status.count(INVALID),
        errors=status.count(ERROR), n=n, reached=k, stalled=stalled, collided=collided,
        timeout=status.count("timeout"), step_underflow=status.count("step_underflow"),
        success_rate=rate(k), success_low=lo, success_high=hi, stall_rate=rate(stalled),
        collision_rate=rate(collided), mean_time=mean("time"),
        mean_path_length=mean("path_length"), unreachable=status.count(UNREACHABLE),
        replans=sum(replans), replanned=sum(1 for k in replans if k), **kinds)


def format_table(summaries: Sequence[GainSummary]) -> str:
    """The summary as a fixed-width text table; the best set is marked with *."""
    planned = any(s.unreachable or s.replans for s in summaries)
    moving = any(s.collisions_robot is not None for s in summaries)
    head = ("", "gains", "n", "success [95% CI]", "stall", "collide", "timeout", "invalid",
            "mean time", "mean path", *(("unreachable", "replans") if planned else ()),
            *(("robot's", "struck") if moving else ()))
    body = []
    for s in summaries:
        body.append((
            "*" if s.best else "", s.label, str(s.n),
            f"{_pct(s.success_rate)} [{_pct(s.success_low)}, {_pct(s.success_high)}]",
            _pct(s.stall_rate), _pct(s.collision_rate), _pct(_ratio(s.timeout, s.n)),
            str(s.invalid) + (f" (+{s.errors} errors)" if s.errors else ""),
            _num(s.mean_time, " s"), _num(s.mean_path_length, ""),
            *((str(s.unreachable), f"{s.replans} in {s.replanned} runs") if planned else ()),
            *((str(s.collisions_robot), str(s.collisions_struck)) if moving else ())))
    widths = [max(len(r[i]) for r in (head, *body)) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) if i < 2 else c.rjust(w)
                       for i, (c, w) in enumerate(zip(r, widths, strict=True))).rstrip()
             for r in (head, *body)]
    best = next((s for s in summaries if s.best), None)
    if best is not None:
        line = f"best (highest success lower bound): gain set {best.gains}, {best.label}"
        # Overlapping intervals: the ranking may be chance; say so rather than crown it.
        overlap = [s for s in summaries if s is not best and s.n
                   and s.success_high >= best.success_low]
        if overlap:
            line += (f"; its 95% interval overlaps {len(overlap)} other "
                     f"set{'s' if len(overlap) > 1 else ''}")
        lines.append(line)
    return "\n".join(lines)


def write_summary_csv(path: Path, summaries: Sequence[GainSummary]) -> None:
    names = [f.name for f in fields(GainSummary)
             if not (f.name.startswith("collisions_")
                     and all(getattr(s, f.name) is None for s in summaries))]
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(names)
        for s in summaries:
            d = asdict(s)
            writer.writerow([repr(d[k]) if isinstance(d[k], float) else d[k] for k in names])


def _ratio(a: int, n: int) -> float:
    return a / n if n else math.nan


def _pct(x: float) -> str:
    return "-" if math.isnan(x) else f"{100 * x:.1f}%"


def _num(x: float, unit: str) -> str:
    return "-" if math.isnan(x) else f"{x:.2f}{unit}"
