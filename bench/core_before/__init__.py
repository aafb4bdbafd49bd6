# SPDX-License-Identifier: Apache-2.0
"""The core as it was before the speed-ups P1-P3, to time "before" and "after" in one run.

`potentials.py`, `switching.py`, `integration.py` and `record.py` are verbatim copies of
`lbcs_ros/core/` at commit c76d84c (unchanged up to the commit that brought P1-P3). The
only edit: their imports of each other are relative, so
`diff <(git show c76d84c:lbcs_ros/core/switching.py) bench/core_before/switching.py` shows
just those import lines (moved below the others by the import sorter). Do not change them:
they are the baseline that bench/bench_core.py and test/test_core_speedups.py compare with.
"""
