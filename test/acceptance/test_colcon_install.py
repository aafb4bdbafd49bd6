# SPDX-License-Identifier: Apache-2.0
"""The colcon-installed simulator starts from the install space, not the checkout."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = "lbcs_ros"


def test_colcon_installed_simulator_starts(colcon_ws: Path, ros_env: dict[str, str]) -> None:
    """`install/lbcs_ros/lib/lbcs_ros/simulator` runs the installed copy, not the checkout."""
    pytest.importorskip("rclpy")
    import signal
    import time

    install = colcon_ws / "install" / PACKAGE
    site = next((install / "lib").glob("python3*/site-packages"))
    env = dict(ros_env, PYTHONPATH=str(site), AMENT_PREFIX_PATH=f"{install}:{sys.prefix}")
    scenario = install / "share" / PACKAGE / "config" / "scenarios" / "example_9_4.yaml"
    probe = ("import lbcs_ros, sys; sys.stdout.write(lbcs_ros.__file__)")
    where = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                           text=True, check=True, cwd=colcon_ws).stdout
    assert where.startswith(str(site)), where
    proc = subprocess.Popen([str(install / "lib" / PACKAGE / "simulator"), "--ros-args", "-p",
                             f"scenario:={scenario}"], env=env, cwd=colcon_ws,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 30
    line = ""
    while "example_9_4: car from" not in line and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
    assert "example_9_4: car from" in line, line
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 0
