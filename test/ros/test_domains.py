# SPDX-License-Identifier: Apache-2.0
"""The suite and scripts/ros_env.sh pick ROS domains that no participant
on this machine uses (another pipeline met on domain 61 hung a lockstep demo)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import conftest
import pytest
from conftest import ROOT

from lbcs_ros.ros import dds

pytest.importorskip("rclpy")


@pytest.fixture
def stranger(ros_env: dict[str, str]) -> Iterator[int]:
    """A bare participant (another developer's node, say) on a domain that was free."""
    import rclpy

    domain = dds.pick_domain(int(ros_env["ROS_DOMAIN_ID"]) + 1)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("stranger", context=context)
    try:
        deadline = time.monotonic() + 10.0
        while domain not in dds.domains_in_use():
            assert time.monotonic() < deadline, f"no port of domain {domain} is bound"
            time.sleep(0.05)
        yield domain
    finally:
        node.destroy_node()
        context.try_shutdown()


def test_the_pickers_skip_a_domain_in_use(stranger: int) -> None:
    assert dds.pick_domain(stranger) != stranger
    # The suite's per-test ids: the next one from a base on the stranger's domain.
    conftest._NEXT[0] = stranger
    domain, held = conftest._next_domain_id()
    held.close()
    assert domain != stranger and dds.FIRST_DOMAIN <= domain <= dds.LAST_DOMAIN
    # scripts/ros_env.sh without ROS_DOMAIN_ID: its start is random, the same search.
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    shell = subprocess.run([sys.executable, "-m", "lbcs_ros.ros.dds", "env", "--from",
                            str(stranger)], env=env, capture_output=True, text=True,
                           check=True).stdout
    picked = [line for line in shell.splitlines() if line.startswith("export ROS_DOMAIN_ID=")]
    assert picked and picked[0] != f"export ROS_DOMAIN_ID={stranger}", shell


def test_ros_env_sh_keeps_an_explicit_domain_and_warns_when_in_use(stranger: int) -> None:
    script = (f'source "{ROOT}/scripts/ros_env.sh" && echo "$ROS_DOMAIN_ID '
              '$ROS_AUTOMATIC_DISCOVERY_RANGE ${FASTRTPS_DEFAULT_PROFILES_FILE:-none} '
              '${FASTDDS_DEFAULT_PROFILES_FILE:-none}"')
    done = subprocess.run(["bash", "-c", script], capture_output=True, text=True, check=True,
                          env=dict(os.environ, ROS_DOMAIN_ID=str(stranger),
                                   PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}"))
    profiles = [str(dds.profile_path()) if name in dds.profile_variables() else "none"
                for name in dds.PROFILE_VARIABLES]  # the one this Fast DDS reads, only
    assert done.stdout.split() == [str(stranger), "SYSTEM_DEFAULT", *profiles], done
    assert f"ROS_DOMAIN_ID={stranger} (yours) is in use" in done.stderr, done.stderr


def test_a_claimed_domain_is_skipped_and_the_range_wraps() -> None:
    free = dds.pick_domain(dds.LAST_DOMAIN)
    held = dds.claim(free)
    assert held is not None
    try:
        assert free in dds.domains_in_use()
        assert dds.claim(free) is None  # a second picker cannot take it
        assert dds.pick_domain(free) != free
    finally:
        held.close()
    assert list(dds.candidates(dds.LAST_DOMAIN))[:2] == [dds.LAST_DOMAIN, dds.FIRST_DOMAIN]
    assert sorted(dds.candidates(37)) == list(range(dds.FIRST_DOMAIN, dds.LAST_DOMAIN + 1))
    assert dds.domain_of_port(7400 + 250 * 61 + 10) == 61 and dds.domain_of_port(7399) is None
