# SPDX-License-Identifier: Apache-2.0
"""Sweep spec files: a distribution of random worlds times a set of gain sets.

A spec is YAML::

    name: paper_8_2                       # optional; default: the file's stem
    description: free text                # optional
    base: ../scenarios/example_8_2.yaml   # scenario file, relative to the spec file
    worlds: {count: 1000, seed: 0}        # seed optional (0); world i: seeds of (seed, i)
    vary:                                 # optional: what is random per world
      landmarks: {count: 40, area: [0, 30, 0, 30], radius: 0.3, min_gap: 0.0}
      obstacles: {count: 15, area: [0, 30, 0, 30], radius: [0.5, 1.5]}
      start_heading: [-3.14159, 3.14159]  # uniform initial heading (or one number)
      start_goal: {min_distance: 1.0}     # a base with a map: start and goal in free space
      unknown_fraction: 0.5               # that share of the obstacles found only by the scan
    gains:                                # optional (default: the base's gains only)
      grid: {lambda: [0.05, 0.1, 0.2], gamma: [0.05]}    # cartesian product, or
      # list: [{lambda: 0.1, gamma: 0.05}, {lambda: 0.2, gamma: 0.05}]
    overrides: {integration.mode: safe, integration.t_final: 200}  # dotted, onto the base
    planning: {margin: 0.5, spacing: 2.0}  # optional: planned landmarks (scenario planning)

World i is the base scenario with `overrides` applied, then every ``random:`` section of
its landmarks and obstacles re-seeded from (worlds.seed, i) (the seeds in the base file
are not used) after merging the section's `vary` entry into it (count, area, radius,
min_gap: the keys of a scenario's ``random:`` section, except seed); a `vary` entry for a
section the base lists explicitly replaces the list and must then give count and area.
`unknown_fraction` moves that share of each world's
listed obstacles (drawn from the world's obstacle seed) to ``unknown_obstacles`` and adds
a ``lidar`` (the base's, else 360 beams to 12 m): they are found only through the
simulated scan (`lbcs_ros.scenario.unknown`, `lbcs_ros.runtime.scanned_run`).
`start_heading` draws theta of ``start`` uniformly from [lo, hi]. `start_goal` (a base with
a ``map:`` section, whose file is read relative to the base) draws the start's x, y and the
target's position among the map's cells at least r + excess + 1 mm from every blocked cell,
`min_distance` (m, default 1) apart (`lbcs_ros.scenario.world_map.free_start_goal`); the
flood fill does not choose, so a pair the map separates is a row the planner proves
unreachable.

`planning` (optional) plans the landmarks of every world (`lbcs_ros.planning.landmarks`): its keys
are those of a scenario's ``planning:`` section (enabled defaults to true here) and are
merged into the base's after `overrides`; the rows then get the columns `replans` and
`plan_length`, and a world the planner proves unreachable is a row with status
"unreachable".

A gain-set key is a scenario gain (``lambda`` means ``gains.lambda``: mu, varphi, alpha,
gamma, beta, lambda, epsilon) or any dotted scenario key (``integration.dt``), so a grid
can also compare integration modes. Grid values are lists (a single value is a list of
one); list entries must all set the same keys. Gain set j is the j-th of the product
(the last key varying fastest) or of the list.

Every problem raises `SweepError` naming the field: ``gains.grid.lambda: must be > 0,
got -0.1 (scenario field gains.lambda)``. The spec is checked by building worlds until
one can be placed, with every gain set, through the scenario validator, so a bad value
anywhere is reported before any run starts. A single world that cannot be placed is not
an error of the spec: the sweep records it as status "invalid".

`spec_hash` covers everything that decides a row (the base scenario's content, not its
path; worlds.seed; vary; the gain sets; overrides), not `name`, `description` or
`worlds.count`: a sweep can be grown from 100 to 1,000 worlds and resumed. It does not
cover the simulator's code: after changing the core, start over with ``--restart``.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import itertools
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lbcs_ros.core.errors import ScenarioError, UnreachableError
from lbcs_ros.io import checks
from lbcs_ros.io.files import read_yaml
from lbcs_ros.io.limits import MAX_RUNS_PER_SWEEP
from lbcs_ros.scenario.parse import apply_overrides, parse_scenario
from lbcs_ros.scenario.unknown import with_unknown_obstacles
from lbcs_ros.scenario.world_map import with_map_beside
from lbcs_ros.sweep.chunk import Task, row_columns
from lbcs_ros.sweep.errors import SweepError
from lbcs_ros.sweep.worlds import (
    GAIN_NAMES,
    RANDOM_SECTIONS,
    random_section,
    scenario_key,
    with_gains,
    world_mapping,
    world_seeds,
)

SPEC_FORMAT = 1  # part of the hash: bump when a row's meaning changes
_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "base", "worlds", "vary", "gains", "overrides", "planning"),
    "worlds": ("count", "seed"),
    "vary": ("landmarks", "obstacles", "start_heading", "start_goal", "moving_obstacles",
             "unknown_fraction"),
    "moving_obstacles": ("count", "speed", "radius", "robot_speed"),
    "random": ("count", "area", "radius", "min_gap"),
    "gains": ("grid", "list"),
}
_CHECK_WORLDS = 10  # worlds tried when looking for one that places, to check the gain sets


@dataclass(frozen=True)
class SweepSpec:
    """A validated spec. `gain_sets[j]` maps gain-set keys to values."""

    name: str
    description: str
    source: str
    base_path: Path
    base: dict[str, Any]
    world_count: int
    world_seed: int
    vary: dict[str, Any]
    gain_keys: tuple[str, ...]
    gain_sets: tuple[dict[str, Any], ...]
    overrides: dict[str, Any]
    planning: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def planned(self) -> bool:
        return bool(self.planning) and self.planning.get("enabled", True) is True

    @property
    def moving(self) -> bool:
        """Worlds with moving obstacles (issue 20): the rows count collisions by kind."""
        return "moving_obstacles" in self.vary or bool(self.base.get("moving_obstacles"))

    @property
    def columns(self) -> tuple[str, ...]:
        return row_columns(self.gain_keys, self.planned, self.moving)

    def gain_label(self, j: int) -> str:
        """``lambda=0.1 gamma=0.05``; ``base gains`` for a spec without gain sets."""
        items = self.gain_sets[j].items()
        return " ".join(f"{k}={v:g}" if _is_number(v) else f"{k}={v}" for k, v in items) or \
            "base gains"

    def hashed(self) -> dict[str, Any]:
        """The sections that decide the rows, as plain JSON data."""
        out = {"format": SPEC_FORMAT, "base": self.base, "worlds.seed": self.world_seed,
               "vary": self.vary, "gains": list(self.gain_sets), "overrides": self.overrides}
        if self.planning:  # only then: the hashes of specs without it stay as they were
            out["planning"] = self.planning
        return out

    def section_hashes(self) -> dict[str, str]:
        return {k: _digest(v) for k, v in self.hashed().items()}

    @property
    def spec_hash(self) -> str:
        return _digest(self.hashed())

    def n_worlds(self, limit: int | None = None) -> int:
        return self.world_count if limit is None else min(limit, self.world_count)

    def world(self, index: int) -> tuple[dict[str, Any], Task]:
        """World `index` (its mapping, before gains) and a template task (gain set 0)."""
        seeds = world_seeds(self.world_seed, index)
        base = apply_overrides(self.base, self.overrides)
        if self.planning:
            base = apply_overrides(base, {f"planning.{k}": v for k, v in
                                          {"enabled": True, **self.planning}.items()})
        mapping, heading = world_mapping(base, self.vary, seeds)
        lm = seeds.landmarks if _is_random(mapping, "landmarks") else None
        ob = seeds.obstacles if _is_random(mapping, "obstacles") else None
        if "unknown_fraction" in self.vary:
            try:  # the share of the disks only the scan finds, drawn from the world's seed
                mapping = with_unknown_obstacles(mapping, self.vary["unknown_fraction"],
                                                 seeds.obstacles)
            except ScenarioError:
                pass  # a world that cannot be placed: run_task names why ("invalid")
        task = Task(index, 0, lm, ob, heading, (), mapping, self.source)
        return mapping, task

    def task(self, index: int, j: int) -> Task:
        mapping, t = self.world(index)
        return self._task(t, mapping, j)

    def tasks(self, limit: int | None = None) -> Iterator[Task]:
        """Every (world, gain set) run, world-major: world 0 with each gain set, world 1..."""
        for i in range(self.n_worlds(limit)):
            mapping, t = self.world(i)
            for j in range(len(self.gain_sets)):
                yield self._task(t, mapping, j)

    def _task(self, t: Task, mapping: dict[str, Any], j: int) -> Task:
        gains = self.gain_sets[j]
        return Task(t.world, j, t.landmarks_seed, t.obstacles_seed, t.start_heading,
                    tuple(gains.items()), with_gains(mapping, gains),
                    f"{self.source}: world {t.world}, gain set {j}")


def load_spec(path: str | Path, *, max_runs: int = MAX_RUNS_PER_SWEEP) -> SweepSpec:
    """Read and validate a spec file. Raises `SweepError`, one line naming the field."""
    path = Path(path)
    return parse_spec(read_yaml(path, SweepError), path.parent, source=str(path),
                      max_runs=max_runs)


def parse_spec(data: Any, directory: str | Path = ".", source: str = "<spec>", *,
               max_runs: int = MAX_RUNS_PER_SWEEP) -> SweepSpec:
    """Validate a spec mapping; `base` is resolved against `directory`.

    A spec of more than `max_runs` runs (worlds x gain sets) is refused before any world
    or gain set is built (``lbcs sweep --max-runs N`` raises it).
    """
    root = _mapping(data, "spec")
    _check_keys(root, "", "")
    base_path = Path(directory) / _string(_require(root, "base", ""), "base")
    base = read_yaml(base_path, lambda where, why: SweepError("base", f"{where}: {why}"))
    if not isinstance(base, dict):
        raise SweepError("base", f"{base_path} is not a scenario mapping")
    base = with_map_beside(base, base_path.parent)

    worlds = _mapping(_require(root, "worlds", ""), "worlds")
    _check_keys(worlds, "worlds", "worlds")
    count = _whole(_require(worlds, "count", "worlds"), "worlds.count", 1)
    seed = _whole(worlds.get("seed", 0), "worlds.seed", 0)
    overrides = _overrides(root.get("overrides", {}))
    vary = _vary(root.get("vary", {}), apply_overrides(base, overrides))
    _check_runs(count, root.get("gains"), max_runs)
    keys, sets = _gain_sets(root.get("gains"))
    planning = _mapping(root.get("planning") or {}, "planning")
    spec = SweepSpec(
        planning={str(k): v for k, v in planning.items()},
        name=_name(root.get("name", Path(source).stem)),
        description=str(root.get("description", "")), source=source, base_path=base_path,
        base=base, world_count=count, world_seed=seed, vary=vary, gain_keys=keys,
        gain_sets=sets, overrides=overrides)
    _check_worlds(spec, root.get("gains"))
    return spec


# --- sections -----------------------------------------------------------------------------


def _name(value: Any) -> str:
    """A spec's name is the default results file's stem: a name, never a path."""
    name = _string(value, "name")
    if "/" in name or "\\" in name or ".." in name or not name.strip("."):
        raise SweepError("name", f"must be a name, not a path, got {name!r} (the results go "
                         "to NAME.csv in the current folder; use --out to write elsewhere)")
    if not name.isprintable():  # a newline or NUL would break the one-line messages
        raise SweepError("name", f"must be printable text, got {name!r}")
    return name


def _check_runs(count: int, gains: Any, max_runs: int) -> None:
    """Refuse a spec of more than `max_runs` runs before building its gain sets."""
    where, sets = "worlds.count", 1
    if isinstance(gains, dict) and isinstance(gains.get("grid"), dict):
        where = "gains.grid"
        sets = math.prod(len(v) if isinstance(v, list) else 1 for v in gains["grid"].values())
    elif isinstance(gains, dict) and isinstance(gains.get("list"), list):
        where, sets = "gains.list", len(gains["list"])
    runs = count * sets
    if runs > max_runs:
        where = "worlds.count" if count >= sets else where  # name the bigger factor
        raise SweepError(where, f"{count} worlds x {sets} gain sets = {runs} runs, more "
                         f"than the limit of {max_runs} runs per sweep (pass --max-runs "
                         f"{runs} to run them all)")


def _vary(value: Any, base: dict[str, Any]) -> dict[str, Any]:
    vary = _mapping(value if value is not None else {}, "vary")
    _check_keys(vary, "vary", "vary")
    out: dict[str, Any] = {}
    for kind in RANDOM_SECTIONS:
        if kind not in vary:
            continue
        where = f"vary.{kind}"
        section = _mapping(vary[kind], where)
        _check_keys(section, "random", where)
        if random_section(base, kind) is None:
            for key in ("count", "area"):
                if key not in section:
                    raise SweepError(f"{where}.{key}", f"missing (the base lists its {kind}, "
                                     "so the random section needs count and area)")
        if "count" in section:
            _whole(section["count"], f"{where}.count", 0)
        if "area" in section:
            _numbers(section["area"], f"{where}.area", 4)
        out[kind] = dict(section)
    if "start_heading" in vary:
        h = vary["start_heading"]
        lo, hi = (h, h) if _is_number(h) else _numbers(h, "vary.start_heading", 2)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
            raise SweepError("vary.start_heading", f"must be [lo, hi] with lo <= hi, got {h!r}")
        out["start_heading"] = [float(lo), float(hi)]
    if "start_goal" in vary:
        section = _mapping(vary["start_goal"] if vary["start_goal"] is not None else {},
                           "vary.start_goal")
        for key in section:
            if key != "min_distance":
                raise SweepError(f"vary.start_goal.{key}", "unknown key (allowed: min_distance)")
        if "map" not in base:
            raise SweepError("vary.start_goal", "needs a base scenario with a map: section")
        distance = section.get("min_distance", 1.0)
        if not _is_number(distance) or not 0.0 <= float(distance) < math.inf:
            raise SweepError("vary.start_goal.min_distance", f"must be a number >= 0 (m), got "
                             f"{distance!r}")
        out["start_goal"] = {"min_distance": float(distance)}
    if "unknown_fraction" in vary:
        share = vary["unknown_fraction"]
        if not _is_number(share) or not 0.0 <= float(share) <= 1.0:
            raise SweepError("vary.unknown_fraction", f"must be a number in [0, 1], got "
                             f"{share!r}")
        out["unknown_fraction"] = float(share)
    if "moving_obstacles" in vary:
        out["moving_obstacles"] = _vary_moving(vary["moving_obstacles"], base)
    return out


def _vary_moving(value: Any, base: dict[str, Any]) -> dict[str, Any]:
    """`vary.moving_obstacles`: count disks crossing the way from the start to the target
    (`lbcs_ros.scenario.moving.crossing_obstacles`), speed and radius ranges [lo, hi] (or
    one number), timed for a robot at robot_speed (m/s)."""
    where = "vary.moving_obstacles"
    section = _mapping(value, where)
    _check_keys(section, "moving_obstacles", where)
    out: dict[str, Any] = {"count": _whole(_require(section, "count", where), f"{where}.count",
                                           0)}
    for key in ("speed", "radius"):
        v = _require(section, key, where)
        lo, hi = (v, v) if _is_number(v) else _numbers(v, f"{where}.{key}", 2)
        low_ok = lo >= 0.0 if key == "speed" else lo > 0.0
        if not (math.isfinite(lo) and math.isfinite(hi) and low_ok and lo <= hi):
            bound = "0 <=" if key == "speed" else "0 <"
            raise SweepError(f"{where}.{key}", f"must be [lo, hi] with {bound} lo <= hi, got "
                             f"{v!r}")
        out[key] = [float(lo), float(hi)]
    speed = _require(section, "robot_speed", where)
    if not _is_number(speed) or not 0.0 < float(speed) < math.inf:
        raise SweepError(f"{where}.robot_speed", f"must be a number > 0 (m/s), got {speed!r}")
    out["robot_speed"] = float(speed)
    start, target = base.get("start"), base.get("target")
    if not (isinstance(start, list) and isinstance(target, dict) and "position" in target):
        raise SweepError(where, "needs the base's start and target.position")
    return out


def _gain_sets(value: Any) -> tuple[tuple[str, ...], tuple[dict[str, Any], ...]]:
    if value is None:
        return (), ({},)
    gains = _mapping(value, "gains")
    _check_keys(gains, "gains", "gains")
    if len(gains) != 1:
        raise SweepError("gains", "must have exactly one of grid, list")
    if "grid" in gains:
        grid = _mapping(gains["grid"], "gains.grid")
        if not grid:
            raise SweepError("gains.grid", "must set at least one gain")
        axes: list[list[Any]] = []
        for key, values in grid.items():
            where = f"gains.grid.{key}"
            _gain_key(key, where)
            values = values if isinstance(values, list) else [values]
            if not values:
                raise SweepError(where, "must be a non-empty list of values")
            axes.append([_gain_value(key, v, f"{where}[{i}]") for i, v in enumerate(values)])
        keys = tuple(str(k) for k in grid)
        return keys, tuple(dict(zip(keys, combo, strict=True))
                           for combo in itertools.product(*axes))
    entries = gains["list"]
    if not isinstance(entries, list) or not entries:
        raise SweepError("gains.list", "must be a non-empty list of gain mappings")
    sets: list[dict[str, Any]] = []
    for j, entry in enumerate(entries):
        where = f"gains.list[{j}]"
        entry = _mapping(entry, where)
        if not entry:
            raise SweepError(where, "must set at least one gain")
        for key in entry:
            _gain_key(key, f"{where}.{key}")
        if sets and list(entry) != list(sets[0]):
            raise SweepError(where, f"sets {', '.join(map(str, entry))}, but gains.list[0] "
                             f"sets {', '.join(sets[0])}: every set must set the same keys")
        sets.append({str(k): _gain_value(k, v, f"{where}.{k}") for k, v in entry.items()})
    return tuple(sets[0]), tuple(sets)


def _gain_key(key: Any, where: str) -> None:
    if not isinstance(key, str) or not key:
        raise SweepError(where, "a gain-set key must be a name")
    if "." not in key and key not in GAIN_NAMES:
        near = difflib.get_close_matches(key, GAIN_NAMES, n=1)
        hint = (f"did you mean '{near[0]}'?" if near else
                f"a scenario gain ({', '.join(GAIN_NAMES)}) or a dotted scenario key")
        raise SweepError(where, f"unknown gain ({hint})")


def _gain_value(key: str, value: Any, where: str) -> Any:
    if _is_number(value):
        if not math.isfinite(value):
            raise SweepError(where, f"must be finite, got {value}")
        return float(value)
    if "." in key and isinstance(value, str | bool):
        return value  # e.g. integration.mode: [safe, sampled]
    raise SweepError(where, f"must be a number, got {_kind(value)} {value!r}")


def _overrides(value: Any) -> dict[str, Any]:
    out = _mapping(value if value is not None else {}, "overrides")
    for key in out:
        if not isinstance(key, str) or not key or key.startswith(".") or key.endswith("."):
            raise SweepError(f"overrides.{key}", "must be a dotted scenario key "
                             "(integration.t_final)")
    return dict(out)


def _check_worlds(spec: SweepSpec, gains_section: Any) -> None:
    """Build worlds through the scenario validator until one places, for every gain set."""
    placement = None
    for i in range(min(spec.world_count, _CHECK_WORLDS)):
        mapping, _ = spec.world(i)
        try:
            parse_scenario(mapping, source=spec.source)
        except ScenarioError as exc:
            # A world that cannot be placed, or (planning) has no way through, is a row.
            if exc.reason.startswith("placed only") or isinstance(exc, UnreachableError):
                placement = exc
                continue
            raise _spec_error(spec, exc, None, gains_section) from None
        for j in range(len(spec.gain_sets)):
            try:
                parse_scenario(spec.task(i, j).scenario, source=spec.source)
            except UnreachableError:
                continue
            except ScenarioError as exc:
                raise _spec_error(spec, exc, j, gains_section) from None
        return
    assert placement is not None
    raise _spec_error(spec, placement, None, gains_section,
                      f"none of the first {min(spec.world_count, _CHECK_WORLDS)} worlds "
                      f"can be placed: ") from None


def _spec_error(spec: SweepSpec, exc: ScenarioError, j: int | None, gains_section: Any,
                prefix: str = "") -> SweepError:
    """A scenario error as an error of the spec field that caused it."""
    f = exc.field
    reason = f"{prefix}{exc.reason} (scenario field {f})"
    for kind in RANDOM_SECTIONS:
        head = f"{kind}.random"
        if f == head or f.startswith(head + "."):
            sub = f[len(head) + 1:]
            if kind in spec.vary and (not sub or sub.split(".")[0].split("[")[0] in
                                      spec.vary[kind]):
                return SweepError(f"vary.{kind}{'.' + sub if sub else ''}", reason)
    if j is not None:
        for key in spec.gain_keys:
            sk = scenario_key(key)
            if f == sk or f.startswith(sk + "[") or f.startswith(sk + "."):
                where = (f"gains.grid.{key}" if isinstance(gains_section, dict)
                         and "grid" in gains_section else f"gains.list[{j}].{key}")
                return SweepError(where, reason)
    for key in spec.overrides:
        if f == key or f.startswith(key + ".") or f.startswith(key + "["):
            return SweepError(f"overrides.{key}", reason)
    if spec.planning and f.startswith("planning."):
        return SweepError(f, reason)
    return SweepError("base", f"{spec.base_path}: {exc}")


# --- field checks -------------------------------------------------------------------------


def _digest(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _is_random(mapping: dict[str, Any], kind: str) -> bool:
    return random_section(mapping, kind) is not None


_CHECKS = checks.Checks(SweepError)
_is_number = checks.is_number
_kind = checks.kind
_mapping = _CHECKS.mapping
_require = _CHECKS.require
_whole = _CHECKS.whole
_SEED_HINT = {"seed": " (seeds come from worlds.seed and the world index)"}


def _check_keys(mapping: dict[str, Any], schema: str, where: str) -> None:
    _CHECKS.keys(mapping, _KEYS[schema], where, _SEED_HINT if schema == "random" else None)


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise SweepError(where, f"must be a non-empty string, got {_kind(value)} {value!r}")
    return value


def _numbers(value: Any, where: str, size: int) -> list[float]:
    if not isinstance(value, list) or len(value) != size or not all(map(_is_number, value)):
        raise SweepError(where, f"must be a list of {size} numbers, got {value!r}")
    return [float(v) for v in value]
