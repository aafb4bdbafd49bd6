# SPDX-License-Identifier: Apache-2.0
"""The ROS distro of this install (ROS-free, and light: the nodes ask for it at start-up)."""

from __future__ import annotations

import os


def ros_distro() -> str:
    """$ROS_DISTRO, else the distro of the installed ``ros-<distro>-rclpy`` wheel, else ""."""
    env = os.environ.get("ROS_DISTRO", "")
    if env:
        return env
    import importlib.metadata as md

    for distro in ("jazzy", "kilted", "rolling", "humble", "lyrical"):
        try:
            md.version(f"ros-{distro}-rclpy")
        except md.PackageNotFoundError:
            continue
        return distro
    return ""
