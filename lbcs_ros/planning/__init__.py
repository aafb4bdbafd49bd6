# SPDX-License-Identifier: Apache-2.0
"""Planning: the shortest path for the robot's disk (paths) and landmarks along it."""
