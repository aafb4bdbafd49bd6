# SPDX-License-Identifier: Apache-2.0
"""Start the nodes as separate processes on loopback (the demo and the tests use this).

There is no `ros2 launch` without the launch packages (not on PyPI); this starts the same
executables with `--ros-args`, each in a process of its own.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from lbcs_ros.ros import dds

NODES = ("simulator", "landmark_detector", "controller")


def loopback_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment with DDS kept on this machine, and a free domain of its own if unset."""
    env = dds.localhost_env(base)
    if not env.get("ROS_DOMAIN_ID"):
        env["ROS_DOMAIN_ID"] = str(dds.pick_domain((os.getpid() + int(time.time())) % 100))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def ros_args(params: Mapping[str, Any], remaps: Mapping[str, str] | None = None,
             params_file: Path | None = None) -> list[str]:
    """`--ros-args [--params-file F] -p name:=value ... -r from:=to` for a command line."""
    out = ["--ros-args"]
    if params_file is not None:
        out += ["--params-file", str(params_file)]
    for name, value in params.items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, list | tuple) and all(isinstance(v, str) for v in value):
            text = "[" + ",".join(f"'{v}'" for v in value) + "]"
        elif isinstance(value, list | tuple):
            text = "[" + ",".join(repr(float(v)) for v in value) + "]"
        else:
            text = str(value)
        out += ["-p", f"{name}:={text}"]
    for old, new in (remaps or {}).items():
        out += ["-r", f"{old}:={new}"]
    return out


@dataclass
class NodeProcess:
    """A node started by `start_node`, its stdout and stderr in `log`."""

    name: str
    popen: subprocess.Popen[bytes]
    log: Path
    _file: IO[bytes] | None = field(default=None, repr=False)

    def text(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def wait(self, timeout: float = 30.0) -> int:
        """Its exit code, killing it after `timeout` s."""
        try:
            code = self.popen.wait(timeout=max(0.1, timeout))
        except subprocess.TimeoutExpired:
            self.popen.kill()
            code = self.popen.wait()
        if self._file is not None:
            self._file.close()
        return code

    def stop(self, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
        """Send `sig` if it still runs; its exit code (`wait`)."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        return self.wait(timeout)


def start_node(executable: str, params: Mapping[str, Any], log_dir: Path,
               env: Mapping[str, str], remaps: Mapping[str, str] | None = None,
               name: str | None = None, params_file: Path | None = None) -> NodeProcess:
    """Start `lbcs_ros.ros.nodes.<executable>` with its stdout and stderr in log_dir/NAME.log."""
    name = name or executable
    log = log_dir / f"{name}.log"
    handle = log.open("wb")
    cmd = [sys.executable, "-m", f"lbcs_ros.ros.nodes.{executable}",
           *ros_args(params, remaps, params_file)]
    popen = subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT, env=dict(env),
                             stdin=subprocess.DEVNULL)
    return NodeProcess(name, popen, log, handle)


def stop(processes: Sequence[NodeProcess], grace: float = 10.0) -> dict[str, int]:
    """SIGINT every process still running, wait, then kill what is left. Exit codes by name."""
    for p in processes:
        if p.popen.poll() is None:
            p.popen.send_signal(signal.SIGINT)
    deadline = time.monotonic() + grace
    return {p.name: p.wait(deadline - time.monotonic()) for p in processes}


def pipeline_params(scenario: Path, lockstep: bool, extra: Mapping[str, Mapping[str, Any]]
                    | None = None) -> dict[str, dict[str, Any]]:
    """Parameters of the three nodes for one scenario, lockstep or real time."""
    params: dict[str, dict[str, Any]] = {
        "simulator": {"scenario": str(scenario), "lockstep": lockstep, "exit_on_finish": True},
        "landmark_detector": {"scenario": str(scenario)},
        "controller": {"scenario": str(scenario), "lockstep": lockstep},
    }
    for node, values in (extra or {}).items():
        params.setdefault(node, {}).update(values)
    return params
