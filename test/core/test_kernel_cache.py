# SPDX-License-Identifier: Apache-2.0
"""The core's cached kernels go when any core source changes (`lbcs_ros.core.kernel_cache`).

numba checks a cached kernel against its own file only; an inlined callee of another file
changed would leave the kernel running the old code.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from lbcs_ros.core.kernel_cache import CORE, STAMP, discard_stale


def a_core(tmp_path: Path) -> Path:
    core = tmp_path / "core"
    core.mkdir()  # no __pycache__ yet: a fresh install (or PYTHONDONTWRITEBYTECODE)
    for name in ("integration.py", "potentials.py"):
        shutil.copy(CORE / name, core / name)
    return core


def kernels(core: Path) -> list[str]:
    cache = core / "__pycache__"
    for name in ("integration.integrate-1.py311.nbi", "integration.integrate-1.py311.1.nbc"):
        (cache / name).write_bytes(b"kernel")
    return sorted(p.name for p in cache.glob("*.nb[ic]"))


def test_kernels_stay_while_the_sources_do_and_go_when_another_file_changes(tmp_path,
                                                                             monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    core = a_core(tmp_path)
    assert not discard_stale(core)  # nothing cached: stamped now, before the first compile
    cached = kernels(core)
    assert not discard_stale(core)
    assert sorted(p.name for p in (core / "__pycache__").glob("*.nb[ic]")) == cached
    with (core / "potentials.py").open("a") as f:  # a callee, not the kernels' own file
        f.write("\n# edited\n")
    assert discard_stale(core)
    assert not list((core / "__pycache__").glob("*.nb[ic]"))
    assert (core / "__pycache__" / STAMP).read_text() != ""
    kernels(core)
    assert not discard_stale(core)  # compiled again from the new sources: kept


def test_a_cache_dir_of_the_users_own_is_left_alone(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "elsewhere"))
    core = a_core(tmp_path)
    (core / "__pycache__").mkdir()
    kernels(core)
    assert not discard_stale(core)
    assert len(list((core / "__pycache__").glob("*.nb[ic]"))) == 2
