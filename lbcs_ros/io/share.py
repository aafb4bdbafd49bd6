# SPDX-License-Identifier: Apache-2.0
"""Files shipped with the package, in a checkout and in a colcon install alike."""

from __future__ import annotations

from pathlib import Path

PACKAGE = "lbcs_ros"


def share_file(*parts: str) -> Path:
    """`parts` under the checkout (config/, launch/, ...), else under the installed share/.

    A colcon install puts the package's Python in lib/ and its data files in
    share/lbcs_ros/ (setup.py's data_files); the ament index finds the latter.
    """
    here = Path(__file__).resolve().parents[2].joinpath(*parts)
    if here.exists():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE)).joinpath(*parts)
    except (ImportError, LookupError):
        return here
