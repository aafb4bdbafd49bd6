# SPDX-License-Identifier: Apache-2.0
"""Bad input files get one line, never a traceback, a hang or gigabytes.

Alias bombs, size limits and regular files only; runs bounded up front; non-UTF-8; huge
numbers and deep nesting; a landmark in an obstacle, duplicate keys, start == target; and
the fuzz test over the shipped scenarios.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import yaml
from fuzzing import FuzzTarget, mutated_file, run_bounded, run_cli, run_fuzz

from lbcs_ros.core import ScenarioError
from lbcs_ros.io.limits import MAX_FILE_BYTES, MAX_STEPS_PER_RUN
from lbcs_ros.io.share import share_file
from lbcs_ros.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted(share_file("config", "scenarios").glob("*.yaml"))
EXAMPLE_6_1 = share_file("config", "scenarios", "example_6_1.yaml")
EXAMPLE_9_3 = share_file("config", "scenarios", "example_9_3.yaml")
FUZZ_CASES = 5000
BOMB = "expand to more than 100,000 values (an alias bomb?)"


def alias_bomb(key: str) -> str:
    """`key:` holding 9 levels of 9 aliases each: 9^9 = 387 million strings when expanded
    (by the validator's repr of a bad model, or str() of a description)."""
    lines = [f"{key}:", '  - &a0 "lol"']
    lines += [f"  - &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 10)]
    return "\n".join(lines) + "\n"


def scenario_with(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(EXAMPLE_9_3.read_text(encoding="utf-8") + text, encoding="utf-8")
    return path


def spec(tmp_path: Path, name: str, base: Path) -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump({"name": "s", "base": str(base), "worlds": {"count": 1}}))
    return path


def one_line(result_stderr: str) -> str:
    lines = [ln for ln in result_stderr.split("\n") if ln.strip()]
    assert len(lines) == 1, result_stderr
    return lines[0]


# --- bounded before any work ----------------------------------------------------------------


def test_alias_bombs_devices_fifos_and_big_files_are_refused_in_one_line(tmp_path: Path) -> None:
    """Before: 6.5 GB and no end (bomb in model:), 54 s and 5.9 GB (in description:),
    /dev/zero killed at 23.9 GB, a FIFO blocked forever. In a child bounded to 1 GiB and
    10 s per command, each is now exit 2 and one line."""
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    big = scenario_with(tmp_path, "big.yaml", "#" + "x" * MAX_FILE_BYTES + "\n")
    model_bomb = tmp_path / "model_bomb.yaml"
    model_bomb.write_text(alias_bomb("model"))
    description_bomb = tmp_path / "description_bomb.yaml"
    description_bomb.write_text(alias_bomb("description") + "".join(
        line for line in EXAMPLE_9_3.read_text().splitlines(keepends=True)
        if not line.startswith("description:")))
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(alias_bomb("rosbag2_bagfile_information"))
    (bag / "bag_0.mcap").write_bytes(b"")
    cases = [
        (["simulate", str(model_bomb)], BOMB),
        (["simulate", str(description_bomb)], BOMB),
        (["simulate", "/dev/zero"], "not a regular file (a character device)"),
        (["simulate", str(fifo)], "not a regular file (a FIFO)"),
        (["simulate", str(tmp_path)], "not a regular file (a folder)"),
        (["simulate", str(big)], f"larger than the limit of {MAX_FILE_BYTES} bytes"),
        (["sweep", str(fifo), "--out", str(tmp_path / "a.csv")], "not a regular file (a FIFO)"),
        (["sweep", str(spec(tmp_path, "s1.yaml", model_bomb)), "--out", str(tmp_path / "b.csv")],
         BOMB),
        (["sweep", str(spec(tmp_path, "s2.yaml", Path("/dev/zero"))), "--out",
          str(tmp_path / "c.csv")], "not a regular file"),
        (["sweep", str(spec(tmp_path, "s3.yaml", fifo)), "--out", str(tmp_path / "d.csv")],
         "not a regular file (a FIFO)"),
        (["bag", "info", str(bag)], BOMB),
    ]
    results = run_bounded([argv for argv, _ in cases])
    for (argv, message), result in zip(cases, results, strict=True):
        assert not result.problem and result.code == 2, (argv, result)
        assert message in one_line(result.stderr), (argv, result.stderr)


@pytest.mark.parametrize(("text", "message"), [
    ("description: &a [x, *a]\n", "description[1]: alias *a at line 1 is inside its own "
                                   "anchor's value (a cycle)"),
    ("description: &a " + "[" * 40 + "x" + "]" * 40 + "\nname: " + "[" * 40 + "*a" + "]" * 40,
     "nests deeper than 64 levels"),
    ("name: *nothing\n", "name: alias *nothing at line 1 has no anchor before it"),
])
def test_alias_cycles_and_deep_aliases_are_one_line(tmp_path: Path, text: str,
                                                    message: str) -> None:
    """Aliases are allowed (PyYAML's dumper writes them for shared values), bounded."""
    path = tmp_path / "alias.yaml"
    path.write_text(text)
    result = run_cli(["simulate", str(path)])
    assert not result.problem and result.code == 2, result
    assert message in one_line(result.stderr)


# --- unbounded runs -------------------------------------------------------------------------


@pytest.mark.parametrize(("overrides", "message"), [
    ({"integration.t_final": 1e7}, "1e+07 s at dt 0.1 s is 1e+08 steps per run, over the limit "
                                   f"of {MAX_STEPS_PER_RUN:,}"),
    ({"integration.dt": 1e-300}, "5000 s at dt 1e-300 s is 5e+303 steps per run"),
    ({"integration.t_final": 1e300}, "must be within +-1e+12, got 1e+300"),
])
def test_unbounded_runs_are_refused_up_front_with_the_numbers(overrides: dict[str, float],
                                                              message: str) -> None:
    """Before: gigabytes and no output. Now refused before any step, naming the numbers."""
    with pytest.raises(ScenarioError) as err:
        load_scenario(EXAMPLE_6_1, overrides)
    assert err.value.field == "integration.t_final"
    assert message in err.value.reason


def test_max_steps_raises_the_limit_when_the_user_means_it(
        capsys: pytest.CaptureFixture[str]) -> None:
    s = load_scenario(EXAMPLE_6_1, {"integration.t_final": 1e7, "integration.max_steps": 10**8})
    assert s.integration.max_steps == 10**8
    assert s.to_mapping()["integration"]["max_steps"] == 10**8  # recordings keep it
    assert "max_steps" not in load_scenario(EXAMPLE_6_1).to_mapping()["integration"]
    from lbcs_ros.cli.main import main

    assert main(["simulate", str(EXAMPLE_6_1), "--max-steps", "1000"]) == 2
    line = one_line(capsys.readouterr().err)
    assert "5000 s at dt 0.1 s is 5e+04 steps per run, over the limit of 1,000" in line


# --- non-UTF-8 ------------------------------------------------------------------------------

ENCODINGS = {
    "latin-1": ("name: caf\u00e9\n".encode("latin-1"), "byte 0xe9 at offset 9"),
    "utf-16": ("name: x\n".encode("utf-16"), "byte 0xff at offset 0 (it looks like UTF-16"),
    "binary": (b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR", "byte 0x89 at offset 0 (it looks binary)"),
}


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_non_utf8_scenarios_specs_bases_and_metadata_are_one_line(tmp_path: Path,
                                                                  encoding: str) -> None:
    """Before: UnicodeDecodeError tracebacks."""
    data, message = ENCODINGS[encoding]
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(data)
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_bytes(data)
    (bag / "bag_0.mcap").write_bytes(b"")
    for argv in (["simulate", str(bad)], ["sweep", str(bad), "--out", str(tmp_path / "a.csv")],
                 ["sweep", str(spec(tmp_path, "s.yaml", bad)), "--out", str(tmp_path / "b.csv")],
                 ["bag", "info", str(bag)]):
        result = run_cli(argv)
        assert not result.problem and result.code == 2, (argv, result)
        line = one_line(result.stderr)
        assert f"not UTF-8 text: {message}" in line, line
        assert ("metadata.yaml" if argv[0] == "bag" else "bad.yaml") in line, line


# --- huge numbers, deep nesting -------------------------------------------------------------


@pytest.mark.parametrize(("old", "new", "message"), [
    ("dt: 0.1", "dt: 1" + "0" * 400,
     "integration.dt: integer of 401 characters at line 28 is out of range (at most 64 bits)"),
    ("dt: 0.1", "dt: 1.0e+400", "integration.dt: 1.0e+400 at line 28 is out of range for a float"),
    ("landmarks:\n", "landmarks: " + "[" * 5000 + "]" * 5000 + "\nx:\n",
     "landmarks: not valid YAML at line 17, column 1011: exceeded maximum nesting depth"),
    ("landmarks:\n", "landmarks: " + "[" * 100 + "]" * 100 + "\nx:\n",
     "landmarks[0][0][0]...[0][0][0]: nested deeper than 64 levels at line 17"),
])
def test_huge_numbers_and_deep_nesting_name_the_file_and_field(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str,
        message: str) -> None:
    """Before: OverflowError and RecursionError tracebacks."""
    from lbcs_ros.cli.main import main

    path = tmp_path / "huge.yaml"
    path.write_text(EXAMPLE_6_1.read_text().replace(old, new, 1))
    assert main(["simulate", str(path)]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"lbcs simulate: {path}: ") and line.endswith(message), line


# --- accepted silently, or explained badly --------------------------------------------------


def test_a_landmark_inside_an_obstacle_is_refused_naming_both(tmp_path: Path) -> None:
    """Before: accepted, and the robot could never reach it."""
    with pytest.raises(ScenarioError, match=r"^landmarks\[1\]: inside obstacles\[2\] "):
        load_scenario(EXAMPLE_9_3, {"landmarks": [[8.0, 3.0, 0.4], [15.0, 18.5, 0.4],
                                                  [22.0, 18.0, 0.4]]})


def test_a_duplicate_key_is_refused_naming_it(tmp_path: Path) -> None:
    """Before: the second `model:` was taken silently, then "car: missing"."""
    path = tmp_path / "twice.yaml"
    path.write_text(EXAMPLE_9_3.read_text().replace("model: car\n",
                                                    "model: car\nmodel: point_mass\n"))
    with pytest.raises(ScenarioError, match=r"model: duplicate key 'model' at line 13 \(first "
                                            r"at line 12\)"):
        load_scenario(path)


def test_start_equal_to_target_says_so() -> None:
    """Before: "landmarks[0]: ... not nearer than the target (0)"."""
    with pytest.raises(ScenarioError, match=r"^start: is the target position \(30, 25\): the "
                                            "robot is already there"):
        load_scenario(EXAMPLE_9_3, {"start": [30.0, 25.0, 0.0]})


# --- the acceptance fuzz test ----------------------------------------------------------------


def short_seed(path: Path, steps: int = 20) -> bytes:
    """A shipped scenario cut to `steps` steps (its t_final), so that a mutation that stays
    valid runs the closed loop in milliseconds; its comments are kept."""
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    integ = data["integration"]
    integ["t_final"] = steps * integ["dt"]
    return yaml.safe_dump(data, sort_keys=False).encode("utf-8")


def scenario_target() -> FuzzTarget:
    """`lbcs simulate` on mutations of the shipped scenarios, as they are and cut to 20
    steps; runs of over 300 steps are refused up front (`--max-steps`), so each case takes
    milliseconds."""
    seeds = [p.read_bytes() for p in SCENARIOS] + [short_seed(p) for p in SCENARIOS]
    return FuzzTarget(mutated_file("scenario.yaml", seeds),
                      ["simulate", "{dir}/scenario.yaml", "--quiet", "--max-steps", "300"],
                      prepare=warm_up)


def warm_up() -> None:
    """One short run of each model and rule, before the fuzz child's bounds (a JIT compiles
    its kernels on the first run)."""
    for name in ("example_7_2", "example_8_2", "example_9_3", "example_9_4"):
        path = share_file("config", "scenarios", f"{name}.yaml")
        load_scenario(path, {"integration.t_final": 5 * yaml.safe_load(
            path.read_text(encoding="utf-8"))["integration"]["dt"]}).run()


def test_fuzz_scenario_files_exit_0_1_or_2_with_one_line() -> None:
    """5,000 mutations of the shipped scenarios (keys, types, values, YAML structure, bytes),
    in one child bounded to 1 GiB and 10 s per case (test/fuzzing.py)."""
    report = run_fuzz(f"{Path(__file__).relative_to(ROOT)}:scenario_target", FUZZ_CASES)
    assert not report.failure, report.failure
    assert report.cases >= FUZZ_CASES
