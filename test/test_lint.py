"""Lint as tests, so that `colcon test` runs them (ament_python packages use ament_flake8 and
ament_pep257 here; ruff, with the rules of pyproject.toml, checks what flake8 does)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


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
