# SPDX-License-Identifier: Apache-2.0
"""The executables: simulator, landmark_detector, controller, recorder, player (wiring only)."""
