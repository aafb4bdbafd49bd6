# SPDX-License-Identifier: Apache-2.0
"""Lint as tests, so that `colcon test` runs them, as ament_python packages run ament_flake8
and ament_copyright: ruff with pyproject.toml's rules (flake8's pycodestyle and pyflakes
checks and more; pep257's docstring rules are not among them), and the SPDX licence line."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _ruff() -> str:
    here = Path(sys.prefix) / "bin" / "ruff"  # the venv's, even when it is not activated
    found = str(here) if here.exists() else shutil.which("ruff")
    if found is None:
        pytest.skip("ruff is not installed (pip install -r requirements/base.txt)")
    return found


def test_ruff_check() -> None:
    done = subprocess.run([_ruff(), "check", "--no-cache", "--extend-exclude", ".venv*", "."],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


SPDX = "# SPDX-License-Identifier: Apache-2.0"
NOT_OURS = {"build", "install", "log", "vendor", ".git"}


def python_files() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py")
                  if not any(part in NOT_OURS or part.startswith(".venv")
                             for part in p.relative_to(ROOT).parts))


def test_every_python_file_starts_with_the_spdx_licence_line() -> None:
    """The licence (package.xml, LICENSE) as the first comment line (after a #! line)."""
    files = python_files()
    assert len(files) > 50, files
    missing = []
    for path in files:
        lines = path.read_text(encoding="utf-8").splitlines()
        first = lines[1] if lines and lines[0].startswith("#!") else (lines or [""])[0]
        if first != SPDX:
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, f"no '{SPDX}' first: {missing}"
