# SPDX-License-Identifier: Apache-2.0
"""Scenario files and runs that were refused, or took the machine down (issue 21, items 8,
13, 14, 15): numbers by YAML 1.2 rules, a run larger than memory refused in one line, a
detection world's landmark in an obstacle warned about, the compiled run in chunks."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from lbcs_ros.core import ScenarioError
from lbcs_ros.core import integration as integration_module
from lbcs_ros.io.files import InputError, parse_yaml
from lbcs_ros.io.limits import MAX_FILE_BYTES, physical_memory
from lbcs_ros.scenario import load_scenario, parse_scenario

pytestmark = pytest.mark.ros_free

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "config" / "scenarios"
EXAMPLE_8_2 = SCENARIOS / "example_8_2.yaml"
EXAMPLE_9_3 = SCENARIOS / "example_9_3.yaml"


# --- item 13: numbers by YAML 1.2 rules -----------------------------------------------------

YAML_1_2_NUMBERS = [
    ("1e-08", 1e-08), ("6e-2", 0.06), ("1.0e12", 1e12), ("1e5", 1e5), (".5", 0.5),
    ("+1.5", 1.5), ("-.inf", -math.inf), ("+.inf", math.inf), ("1.0e+12", 1e12),
    ("-3.25E-1", -0.325), ("7.", 7.0), ("010", 10), ("0o17", 15), ("0x1F", 31), ("-12", -12),
]


@pytest.mark.parametrize(("text", "value"), YAML_1_2_NUMBERS)
def test_numbers_are_read_by_the_yaml_1_2_core_schema(text: str, value: float) -> None:
    """Before: `1e-08`, `6e-2`, `1.0e12`, `1e5` and `+.inf`... were strings (YAML 1.1);
    `010` was octal 8 and `0o17` a string."""
    got = parse_yaml(f"a: {text}\n")["a"]
    assert got == value and type(got) is type(value), (text, got)


def test_nan_is_read_as_a_float_and_yaml_1_1_forms_are_strings() -> None:
    assert math.isnan(parse_yaml("a: .nan")["a"])
    # YAML 1.2 core has no sexagesimal, underscores or 0b: plain strings, as json/yaml-cpp.
    assert parse_yaml("a: [1:30, 1_000, 0b11, 1e, e5, .]")["a"] == ["1:30", "1_000", "0b11",
                                                                    "1e", "e5", "."]
    assert parse_yaml("a: '1e5'")["a"] == "1e5"  # quoted stays a string


def test_the_bounds_on_numbers_hold_under_yaml_1_2() -> None:
    with pytest.raises(InputError, match=r"^<yaml>: a: 1e999 at line 1 is out of range"):
        parse_yaml("a: 1e999")
    with pytest.raises(InputError, match=r"integer 99999999999999999999 at line 1 is out of"):
        parse_yaml("a: 99999999999999999999")
    with pytest.raises(InputError, match=r"not an integer at line 1: '1_0'"):
        parse_yaml("a: !!int 1_0")
    with pytest.raises(InputError, match=r"expand to more than"):
        parse_yaml("a: &a [" + ", ".join(["1e5"] * 1000) + "]\n"
                   + "b: [" + ", ".join(["*a"] * 200) + "]\n")


def test_a_scenario_written_by_json_dumps_runs(tmp_path: Path) -> None:
    """Before: "integration.dt: must be a number, got str '1e-08'"-like refusals."""
    data = parse_yaml(EXAMPLE_9_3.read_text())
    data["gains"]["beta"] = 1e-08
    text = json.dumps(data)
    assert '"beta": 1e-08' in text  # json writes it without a dot (YAML 1.1: a string)
    path = tmp_path / "written_by_json.yaml"
    path.write_text(text)
    scenario = load_scenario(path, {"integration.t_final": 2.0})
    assert scenario.gains.beta[0] == data["gains"]["beta"]
    assert len(path.read_bytes()) < MAX_FILE_BYTES


def test_a_set_override_in_exponent_form_is_a_number() -> None:
    scenario = load_scenario(EXAMPLE_8_2, {"gains.lambda": parse_yaml("6e-2")})
    assert scenario.gains.lam == 0.06


# --- item 8: a run larger than memory, refused before any allocation ------------------------

def test_a_run_larger_than_memory_is_one_line_before_any_allocation() -> None:
    """Before: numpy's "Unable to allocate 82.0 GiB" traceback."""
    memory = physical_memory()
    assert memory > 0
    scenario = load_scenario(SCENARIOS / "example_6_1.yaml", {
        "integration.t_final": 1e8, "integration.max_steps": 10_000_000_000})
    with pytest.raises(ScenarioError) as caught:
        scenario.run()
    message = str(caught.value)
    assert message.startswith("integration.t_final: 1,000,000,001 recorded steps")
    assert "GiB of memory" in message and "\n" not in message


# --- item 14: a detection world's landmark inside an obstacle's reach ------------------------

def test_a_detection_landmark_in_an_obstacles_reach_warns_and_runs() -> None:
    """Before: refused ("landmarks[1]: inside obstacles[0]"), though the paper allows it."""
    base = load_scenario(EXAMPLE_8_2)
    ox, oy, r = (float(v) for v in base.obstacles[0])
    landmarks = [[float(v) for v in lm] for lm in base.landmarks]
    landmarks[1] = [ox + 0.5 * r, oy, 0.3]
    scenario = load_scenario(EXAMPLE_8_2, {"landmarks": landmarks,
                                           "integration.t_final": 1.0})
    (warning,) = scenario.warnings
    assert warning.startswith("landmarks[1]: inside obstacles[0] (W_1 = ")
    assert "\n" not in warning
    assert scenario.run().status in ("reached", "timeout")


def test_other_rules_still_refuse_a_landmark_in_an_obstacle() -> None:
    with pytest.raises(ScenarioError, match=r"^landmarks\[1\]: inside obstacles\[2\] "):
        load_scenario(EXAMPLE_9_3, {"landmarks": [[8.0, 3.0, 0.4], [15.0, 18.5, 0.4],
                                                  [22.0, 18.0, 0.4]]})


# --- item 15: the compiled run in chunks, bit-identical -------------------------------------

@pytest.mark.parametrize("name", ["example_8_2", "example_9_4", "local_minimum"])
@pytest.mark.parametrize("mode", ["safe", "sampled", "paper"])
def test_a_run_in_chunks_is_bit_identical_to_one_call(name: str, mode: str,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """The loop pauses every CHUNK_STEPS steps (a pending Ctrl-C is raised between chunks);
    the state it carries makes the run the same to the bit, stalls and escapes included."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    steps = round(scenario.integration.t_final / scenario.integration.dt)
    monkeypatch.setattr(integration_module, "CHUNK_STEPS", steps + 10)
    whole = scenario.run(mode)
    monkeypatch.setattr(integration_module, "CHUNK_STEPS", 7)
    chunked = scenario.run(mode)
    assert chunked.status == whole.status and len(chunked) == len(whole) > 7
    for column, values in whole.columns.items():
        assert np.array_equal(chunked.columns[column], values, equal_nan=True), column
    assert chunked.notes == whole.notes and chunked.stall == whole.stall
    assert chunked.collision == whole.collision



def test_a_whole_number_in_exponent_form_is_whole() -> None:
    """`integration.max_steps: 2e6` is a float by YAML 1.2, and means 2,000,000."""
    data = parse_yaml(EXAMPLE_9_3.read_text())
    data["integration"]["max_steps"] = parse_yaml("2e6")
    assert parse_scenario(data).integration.max_steps == 2_000_000
    data["integration"]["max_steps"] = parse_yaml("2.5e0")
    with pytest.raises(ScenarioError, match=r"^integration.max_steps: must be a whole number"):
        parse_scenario(data)
