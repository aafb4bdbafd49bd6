# SPDX-License-Identifier: Apache-2.0
"""`lbcs sweep`: random worlds x gain sets, in parallel, resumable, optionally on Dask.

- `spec`: the SPEC.yaml format (documented there and in config/sweeps/README.md);
- `worlds`: per-world seeds and scenario mappings;
- `chunk`: `Task`, the row columns and `run_chunk`, the swappable unit of work;
- `backends`: this process, a local process pool, or a Dask cluster;
- `store`: CSV (or Parquet) results appended per chunk;
- `signals`: Ctrl-C held over code it must not cut (the pool's locks, a row's write);
- `summary`: success rates with Wilson intervals, per gain set;
- `runner`: `run_sweep`, resuming from what is already in the results file.
"""

from lbcs_ros.sweep.chunk import Task, row_columns, run_chunk, run_task
from lbcs_ros.sweep.errors import SweepError
from lbcs_ros.sweep.runner import (
    SweepResult,
    plan_sweep,
    run_sweep,
    spec_record_path,
    summary_path,
)
from lbcs_ros.sweep.spec import SweepSpec, load_spec, parse_spec
from lbcs_ros.sweep.summary import GainSummary, format_table, summarise, wilson_interval

__all__ = [
    "GainSummary",
    "SweepError",
    "SweepResult",
    "SweepSpec",
    "Task",
    "format_table",
    "load_spec",
    "parse_spec",
    "plan_sweep",
    "row_columns",
    "run_chunk",
    "run_sweep",
    "run_task",
    "spec_record_path",
    "summarise",
    "summary_path",
    "wilson_interval",
]
