# SPDX-License-Identifier: Apache-2.0
"""The documented limits on what one input may ask for, in one place (README: "Limits").

Each is checked up front, before any work, and a refusal names the numbers. A user who
means it raises the limit: `integration.max_steps` in a scenario (``lbcs simulate
--max-steps N``), the sweep's own option for runs per sweep. Files have fixed bounds: no
scenario, spec or bag metadata of ours comes near them.
"""

from __future__ import annotations

import os

MAX_FILE_BYTES = 1 << 20
"""Bytes read from one text or YAML file (scenario, sweep spec, its base, metadata.yaml).
The largest shipped file is a few kB; a bag's metadata.yaml of 1,000 files is ~300 kB."""

MAX_YAML_DEPTH = 64
"""Nesting of mappings and lists in a YAML file, aliases expanded (ours need 6)."""

MAX_YAML_ALIASED = 100_000
"""Values that the aliases (``*name``) of one YAML file add when expanded, together. Our
writers alias shared values (a bag's QoS profiles: tens); an alias bomb adds millions."""

MAX_NUMBER = 1e12
"""Magnitude of any number in a scenario (metres, seconds, gains): the potentials square
and multiply them, and 1e12 keeps every product of (11)/(25) far from overflow."""

MAX_STEPS_PER_RUN = 1_000_000
"""Steps of one offline run, t_final / dt (the default of `integration.max_steps`): 20x the
longest shipped example (6.1: 5,000 s at 0.1 s), and about 0.4 GB of recorded state
(430 bytes a step, measured on 6.1)."""

MAX_PLANNED_LANDMARKS = 10_000
"""Landmarks one planned path may get (its length / planning.spacing, replans at spacing / k
too): a 30 m world at 2 m has about 20. Each costs a few field evaluations when placed (a
target 475 km away took > 10 s to refuse as a spec)."""

MAX_RUN_CSV_BYTES = 256 << 20
"""Bytes of one run CSV read back (`lbcs plot`): a run of MAX_STEPS_PER_RUN steps, 11
columns at 17 digits, is about 210 MB."""

MAX_RUNS_PER_SWEEP = 100_000
"""(world, gain set) runs of one sweep, worlds.count x gain sets (``lbcs sweep --max-runs N``
raises it). The runner holds every run's task, a scenario mapping of 3-4 kB, before the
first one starts: 100,000 is about 0.4 GB. The shipped specs ask for at most 3,000."""

BYTES_PER_RUN_STEP = 430
"""Memory one recorded step of an offline run holds, measured on 6.1 (the table, the stall
window's gradients and the `Run` built from them)."""

BYTES_PER_SWEEP_TASK = 4096
"""Memory one (world, gain set) task of a sweep holds before the first run (MAX_RUNS_PER_SWEEP)."""


def physical_memory() -> int:
    """Bytes of memory of this machine (0 when the system does not say)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return 0


def memory_refusal(count: float, each: int, what: str) -> str | None:
    """Why `count` items of `each` bytes cannot be held (more than this machine's memory),
    else None; checked before anything is allocated, after the user raised a limit."""
    need = count * each
    have = physical_memory()
    if have <= 0 or need <= have:
        return None
    gib = need / 2**30
    shown = f"{gib:,.0f}" if gib >= 100 else f"{gib:.3g}"
    return (f"{count:,.0f} {what} would hold about {shown} GiB, more than this machine's "
            f"{have / 2**30:.3g} GiB of memory")


MAX_MAP_IMAGE_BYTES = 64 << 20
"""Bytes of one map image (PGM or PNG) read from disk. Nav2's largest shipped map (depot) is
185 kB; a 4,000 x 4,000 cell map, a large building at 0.05 m, is 16 MB as PGM."""

MAX_MAP_CELLS = 25_000_000
"""Cells of one occupancy map (width x height), from a file or an OccupancyGrid: a 250 m
square at 0.05 m. The cover, the flood fill and the collision check hold a few arrays of it."""
