# SPDX-License-Identifier: Apache-2.0
"""Fuzz of `lbcs bag info/export/recover`: the shipped bags, their
``.mcap`` bytes and their ``metadata.yaml`` truncated and mutated, through the one harness
(`fuzzing.run_fuzz`: one bounded child, < 1 GiB, < 10 s a case). Every case exits 0, 1 or 2
with at most one stderr line on 2, never a traceback.
"""

from __future__ import annotations

import pytest
from bag_fuzz_cases import bag_cases
from fuzzing import FuzzTarget, run_fuzz

HERE = "test/bag/test_bag_fuzz.py"


def info_target() -> FuzzTarget:
    return FuzzTarget(files=bag_cases(), argv=["bag", "info", "{dir}/b"])


def export_target() -> FuzzTarget:
    return FuzzTarget(files=bag_cases(),
                      argv=["bag", "export", "--tolerant", "{dir}/b", "-o", "{dir}/run.csv"])


def recover_target() -> FuzzTarget:
    return FuzzTarget(files=bag_cases(), argv=["bag", "recover", "{dir}/b", "-o", "{dir}/out"])


# About 0.1 s a case for info and recover, 0.2-0.3 s for export (it decodes every message).
@pytest.mark.parametrize("target, cases", [("info_target", 40), ("export_target", 30),
                                           ("recover_target", 40)])
def test_fuzz_bag_commands(target, cases):
    report = run_fuzz(f"{HERE}:{target}", cases)
    assert not report.failure, report.failure
    assert report.cases >= cases
