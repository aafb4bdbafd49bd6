# SPDX-License-Identifier: Apache-2.0
"""`lbcs demo` tells the user why a node refused to start (issue 21, item 16)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE_9_2 = ROOT / "config" / "scenarios" / "example_9_2.yaml"


def test_demo_says_the_simulators_fatal_reason_in_one_line(ros_env: dict[str, str],
                                                           tmp_path: Path) -> None:
    """Before: "did not finish in 110 s" after 3.3 s, the reason left in the simulator's log."""
    logs = tmp_path / "logs"
    done = subprocess.run([sys.executable, "-m", "lbcs_ros.cli.main", "demo", str(EXAMPLE_9_2),
                           "--realtime", "--time-scale", "1e9", "--logs", str(logs)],
                          env=ros_env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0] == ("lbcs demo: simulator: parameter time_scale: must be > 0 and <= 1000, "
                        f"got 1e+09 (see {logs})")
