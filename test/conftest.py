"""Shared fixtures: every ROS test runs on loopback in a domain of its own."""

from __future__ import annotations

import itertools
import os
from collections.abc import Iterator

import pytest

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
