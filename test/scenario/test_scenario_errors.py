# SPDX-License-Identifier: Apache-2.0
"""Bad scenarios: one line naming the field, exit 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from lbcs_ros.cli.main import main
from lbcs_ros.core import ScenarioError
from lbcs_ros.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"


def base() -> dict:
    return yaml.safe_load((SCENARIOS / "example_9_3.yaml").read_text())


def mutate(data: dict, dotted: str, value: object) -> dict:
    node = data
    *parents, last = dotted.split(".")
    for part in parents:
        node = node[int(part)] if isinstance(node, list) else node[part]
    if value is DELETE:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return data


class _Delete:
    """The field is removed (its repr is a stable test id: pytest-xdist's workers compare them)."""

    def __repr__(self) -> str:
        return "deleted"


DELETE = _Delete()
NAN, INF = float("nan"), float("inf")

CASES = [
    # (change, value, field named in the message, reason fragment)
    ("gains.gamma", DELETE, "gains.gamma", "missing"),
    ("model", DELETE, "model", "missing"),
    ("integration", DELETE, "integration", "missing"),
    ("gains.gama", 0.5, "gains.gama", "did you mean 'gamma'"),
    ("obstacls", [], "obstacls", "did you mean 'obstacles'"),
    ("car.v_maximum", 1.0, "car.v_maximum", "did you mean 'v_max'"),
    ("model", "bicycle", "model", "must be one of point_mass, car"),
    ("obstacles.2", [15.0, 18.0, -1.0], "obstacles[2]", "radius must be > 0"),
    ("landmarks.0", [8.0, 3.0, -0.4], "landmarks[0]", "radius must be >= 0"),
    ("target.radius", -0.5, "target.radius", "must be > 0"),
    ("car.eta", -4.0, "car.eta", "must be > 0"),
    ("gains.beta", -1e-4, "gains.beta", "must be > 0"),
    ("start", [14.0, 4.0, 0.0], "start", "inside obstacles[1]"),
    ("start", [14.0, 7.0, 0.0], "start", "inside obstacles[1]"),  # 3 from its centre: r + r_v
    ("target.position", [29.0, 18.5], "target.position", "inside obstacles[5]"),
    ("gains.gamma", NAN, "gains.gamma", "must be finite"),
    ("start.1", INF, "start[1]", "must be finite"),
    ("obstacles.0", [4.0, NAN, 1.0], "obstacles[0][1]", "must be finite"),
    ("car.chi", -INF, "car.chi", "must be finite"),
    ("landmarks.2", [40.0, 40.0, 0.4], "landmarks[2]", "nearer than the target"),
    ("gains.alpha", [1.0, 1.0], "gains.alpha", "needs 4 values"),
    ("integration.mode", "fast", "integration.mode", "must be one of paper, safe, sampled"),
    ("integration.dt", 0, "integration.dt", "must be > 0"),
    ("integration.dt", "0.1", "integration.dt", "must be a number"),
    ("start", [0.0, 0.0], "start", "list of 3 numbers"),
    ("gains.epsilon", 0.0, "gains.epsilon", "must be > 0 with obstacles"),
]


@pytest.mark.parametrize(("change", "value", "field", "reason"), CASES,
                         ids=[f"{c[0]}={c[1]!r}" for c in CASES])
def test_bad_scenario_names_the_field(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      change: str, value: object, field: str, reason: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(mutate(base(), change, value)))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.field == field
    assert reason in err.value.reason
    assert main(["simulate", str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    lines = out.err.strip().splitlines()
    assert len(lines) == 1, out.err
    assert lines[0].startswith(f"lbcs simulate: {path}: {field}: ")


def test_random_world_that_cannot_be_placed(tmp_path: Path) -> None:
    data = yaml.safe_load((SCENARIOS / "example_9_4.yaml").read_text())
    data["obstacles"]["random"]["count"] = 400
    path = tmp_path / "crowded.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ScenarioError, match=r"^obstacles\.random: placed only \d+ of 400"):
        load_scenario(path)


@pytest.mark.parametrize("content", ["model: [unclosed", "- just\n- a list\n", ""])
def test_not_a_scenario_mapping(tmp_path: Path, content: str) -> None:
    path = tmp_path / "junk.yaml"
    path.write_text(content)
    with pytest.raises(ScenarioError):
        load_scenario(path)


def test_cli_process_bad_input_exit_2_no_traceback(tmp_path: Path) -> None:
    """Through the real entry point, in a fresh interpreter."""
    cases = {"missing.yaml": None, "nan.yaml": mutate(base(), "gains.gamma", NAN)}
    for name, data in cases.items():
        path = tmp_path / name
        if data is not None:
            path.write_text(yaml.safe_dump(data))
        proc = subprocess.run([sys.executable, "-m", "lbcs_ros.cli.main", "simulate", str(path)],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1
        assert str(path) in proc.stderr


def test_random_worlds_are_reproducible() -> None:
    a = load_scenario(SCENARIOS / "example_9_4.yaml")
    b = load_scenario(SCENARIOS / "example_9_4.yaml")
    assert a.landmarks.shape == (30, 3) and a.obstacles.shape == (15, 3)
    assert (a.landmarks == b.landmarks).all() and (a.obstacles == b.obstacles).all()


def test_overrides_are_validated_like_the_file() -> None:
    with pytest.raises(ScenarioError, match=r"^integration\.dt: must be > 0"):
        load_scenario(SCENARIOS / "example_9_4.yaml", {"integration.dt": -1.0})
    s = load_scenario(SCENARIOS / "example_9_4.yaml", {"gains.lambda": 0.2})
    assert s.gains.lam == 0.2


def test_car_protective_radius_from_clearances() -> None:
    s = load_scenario(SCENARIOS / "example_9_4.yaml")
    assert s.robot_radius == pytest.approx(2.506, abs=1e-3)  # "about 2.51", Section 9.4


def test_random_landmarks_are_reachable_and_spread_over_the_area() -> None:
    """Landmarks lie outside every obstacle's reach, but no farther out than that needs."""
    s = load_scenario(SCENARIOS / "example_9_4.yaml")
    o, lm = s.obstacles, s.landmarks
    gaps = np.hypot(lm[:, None, 0] - o[None, :, 0], lm[:, None, 1] - o[None, :, 1])
    assert np.all(gaps > o[None, :, 2] + s.robot_radius)
    # The car's protective diameter (5 m) as a gap would push them into the corners.
    assert np.ptp(lm[:, 0]) > 20 and np.ptp(lm[:, 1]) > 20
    assert np.sum((lm[:, 0] > 8) & (lm[:, 0] < 22) & (lm[:, 1] > 8) & (lm[:, 1] < 22)) >= 3
