# SPDX-License-Identifier: Apache-2.0
"""lbcs_ros: Lyapunov-based switched controllers for landmark-aided navigation."""

__version__ = "0.1.0"
