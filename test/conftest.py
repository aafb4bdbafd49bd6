"""Shared fixtures: every ROS test runs on loopback in a domain of its own."""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"

# A run's base domain comes from the environment (.ci/run picks one); each test that asks
# for `ros_env` gets the next id, so a straggler process of one test never hears the next.
_BASE = int(os.environ.get("ROS_DOMAIN_ID", str(1 + os.getpid() % 50)))
_IDS = itertools.count()


def _next_domain_id() -> int:
    return 1 + (_BASE + next(_IDS)) % 100


@pytest.fixture
def ros_env(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, str]]:
    """An environment for rclpy processes: loopback discovery and a fresh ROS_DOMAIN_ID.

    The same variables are set in this process (for in-process rclpy) and returned as a
    dict for subprocesses.
    """
    domain = str(_next_domain_id())
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    yield dict(os.environ)


class RosHarness:
    """An in-process rclpy node for a test, plus the node processes it started."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from lbcs_ros.nodes import processes

        self.env = env
        self.log_dir = log_dir
        self._processes = processes
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("lbcs_test", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.started: list[Any] = []

    def start(self, executable: str, params: dict[str, Any], name: str | None = None,
              remaps: dict[str, str] | None = None, params_file: Path | None = None) -> Any:
        proc = self._processes.start_node(executable, params, self.log_dir, self.env,
                                          remaps=remaps, name=name, params_file=params_file)
        self.started.append(proc)
        return proc

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.text()[-3000:]}" for p in self.started)

    def spin_until(self, predicate: Callable[[], bool], timeout: float = 30.0,
                   what: str = "condition", resend: Callable[[], None] | None = None,
                   every: float = 1.0) -> None:
        """Spin until predicate() holds; the timeout is a liveness bound, not a measurement.

        `resend` (called every `every` s while waiting) sends the question again: a node's
        publisher can match this node's subscription later than the subscription matches it,
        and an answer sent in between is lost.
        """
        start = time.monotonic()
        deadline, again = start + timeout, start + every
        while not predicate():
            now = time.monotonic()
            if now > deadline:
                raise AssertionError(f"timed out waiting for {what}\n{self.logs()}")
            if resend is not None and now > again:
                resend()
                again = now + every
            self.executor.spin_once(timeout_sec=0.02)

    def call(self, client: Any, request: Any, what: str, attempts: int = 6,
             wait: float = 5.0) -> Any:
        """A service call that is sent again when no answer comes.

        service_is_ready() can hold before the server's response writer has matched this
        client (seen on Kilted: "failed to send response (timeout)"), so a first request
        may go unanswered; a later one is answered once discovery has caught up.
        """
        self.spin_until(client.service_is_ready, what=f"the {what} service")
        for _ in range(attempts):
            future = client.call_async(request)
            deadline = time.monotonic() + wait
            while not future.done() and time.monotonic() < deadline:
                self.executor.spin_once(timeout_sec=0.02)
            if future.done():
                return future.result()
            client.remove_pending_request(future)
        raise AssertionError(f"no answer from the {what} service\n{self.logs()}")

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> dict[str, int]:
        codes = self._processes.stop(self.started)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        return codes


@pytest.fixture
def ros(ros_env: dict[str, str], tmp_path: Path) -> Iterator[RosHarness]:
    """rclpy in this process (its own context) and node processes, all in one fresh domain."""
    pytest.importorskip("rclpy")
    harness = RosHarness(ros_env, tmp_path)
    try:
        yield harness
    finally:
        harness.close()
