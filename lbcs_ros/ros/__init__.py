# SPDX-License-Identifier: Apache-2.0
"""The ROS 2 layer: node runner, parameters, QoS, message builders; nodes/ the executables."""
