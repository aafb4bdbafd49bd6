# SPDX-License-Identifier: Apache-2.0
"""The core against its recorded results (test/data/core_reference.json).

The file was written by scripts/record_core_reference.py on the core before its rewrite
(the commit is in the file). Every case must give the same status, the same switching
sequence and the same states within 1e-9 of max(1, |value|) (absolute up to 1, relative
above): see test/core_reference.py.
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from core_reference import DATA, FORMAT, cases, differences, summarise

CASES = list(cases())


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    data = json.loads(DATA.read_text(encoding="utf-8"))
    assert data["format"] == FORMAT
    return data["cases"]


def test_the_reference_holds_every_case_and_no_other(recorded: dict[str, Any]) -> None:
    assert sorted(recorded) == sorted(c.key for c in CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.key for c in CASES])
def test_same_status_switches_and_states(case: Any, recorded: dict[str, Any]) -> None:
    problems = differences(recorded[case.key], summarise(case))
    assert not problems, f"{case.key}: " + "; ".join(problems)
