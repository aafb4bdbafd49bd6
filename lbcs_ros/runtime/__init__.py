# SPDX-License-Identifier: Apache-2.0
"""ROS-free logic the nodes run: command safety, lockstep, plans, stall watch, topics."""
