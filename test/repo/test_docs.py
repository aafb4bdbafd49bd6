# SPDX-License-Identifier: Apache-2.0
"""README.md and docs/: short README, every page linked, links that resolve, a complete
Layout, and nothing that belongs to one checkout (commit hashes) or one machine (its paths)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT

README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
TEXTS = [README, *PAGES]
# A markdown link or image target: [text](target) / ![alt](target).
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
# A word of 7 to 40 hex digits with a letter and a digit in it: an abbreviated or full commit
# hash (a number such as 1000000 has no letter, a word such as "defaced" no digit).
HASH = re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b")
MACHINE_PATH = re.compile(r"(?<![\w.~-])/(tmp|root|home|work)(/|\b)")


def relative_links(path: Path) -> list[str]:
    return [t for t in LINK.findall(path.read_text(encoding="utf-8"))
            if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


def test_readme_is_at_most_200_lines() -> None:
    lines = README.read_text(encoding="utf-8").count("\n")
    assert lines <= 200, f"README.md: {lines} lines, at most 200 (the reference is in docs/)"


def test_readme_links_every_doc_page() -> None:
    assert PAGES, "docs/ has no pages"
    linked = {(ROOT / t.split("#", 1)[0]).resolve() for t in relative_links(README)}
    unlinked = [str(p.relative_to(ROOT)) for p in PAGES if p.resolve() not in linked]
    assert not unlinked, f"README.md links no page {unlinked}"


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path: Path) -> None:
    broken = [t for t in relative_links(path)
              if not (path.parent / t.split("#", 1)[0]).resolve().exists()]
    assert not broken, f"{path.relative_to(ROOT)}: links to nothing: {broken}"


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_anchors_name_headings(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    broken = []
    for target in LINK.findall(text):
        if "#" not in target or re.match(r"[a-z]+:", target):
            continue
        page, anchor = target.split("#", 1)
        where = path if not page else (path.parent / page).resolve()
        if where.suffix != ".md":
            continue
        headings = re.findall(r"^#{1,6} (.+)$", where.read_text(encoding="utf-8"), re.M)
        if anchor not in {_anchor(h) for h in headings}:
            broken.append(target)
    assert not broken, f"{path.relative_to(ROOT)}: no such heading: {broken}"


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_commit_hash_or_machine_path(path: Path) -> None:
    """History (which commit, which run) goes to CHANGELOG.rst; docs say what is."""
    found = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        found += [f"line {number}: {m.group(0)}" for m in HASH.finditer(line)]
        found += [f"line {number}: {m.group(0)}" for m in MACHINE_PATH.finditer(line)]
    assert not found, f"{path.relative_to(ROOT)}: {found}"


def test_the_code_names_no_machine_path() -> None:
    """Code writes where it is told or to a temporary folder (`tempfile`), never to a fixed
    folder of one machine (bench/bench_sweep.py kept its logs under /tmp)."""
    found = [f"{path.relative_to(ROOT)}:{number}: {m.group(0)}"
             for folder in ("lbcs_ros", "bench", "scripts", "launch")
             for path in sorted((ROOT / folder).rglob("*")) if path.suffix in {".py", ".sh"}
             for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             for m in MACHINE_PATH.finditer(line)]
    assert not found, "\n".join(found)


def test_the_checks_catch_what_they_are_for() -> None:
    assert HASH.search("the core of f98b6b5") and HASH.search("ca2544e")
    assert not HASH.search("max_steps: 1000000") and not HASH.search("a defaced bag")
    assert MACHINE_PATH.search("in /tmp/x") and MACHINE_PATH.search("(/work/main)")
    assert not MACHINE_PATH.search("`lbcs_ros/workers`, ~/home, a/tmp")


def _layout_section() -> str:
    text = README.read_text(encoding="utf-8")
    assert "\n## Layout\n" in text, "README.md has no Layout section"
    return text.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]


def test_readme_layout_names_every_folder() -> None:
    """Every top-level folder of the checkout and every subpackage of lbcs_ros."""
    tracked = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True,
                             text=True).stdout.split()
    if not tracked:
        pytest.skip("not a git checkout")
    folders = {p.split("/", 1)[0] for p in tracked if "/" in p}
    packages = {p.split("/")[1] for p in tracked
                if p.startswith("lbcs_ros/") and p.count("/") >= 2}
    layout = _layout_section()
    missing = [f"{f}/" for f in sorted(folders) if f"{f}/" not in layout]
    missing += [f"lbcs_ros/{p}/" for p in sorted(packages) if f"  {p}/" not in layout]
    assert not missing, f"README.md's Layout leaves out {missing}"


# A file named in backticks: `lbcs_ros/io/files.py`, `test/core/test_jit.py`, or a module of
# the package as the equations table names it (`core/potentials.py: lyapunov`).
CODE_SPAN = re.compile(r"`([^`\n]+)`")
FILE_PATH = re.compile(r"(?<![\w./-])((?:[\w.-]+/)+[\w.-]+\.(?:py|md|yaml|xml|sh|json|rviz|txt))\b")


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_named_files_exist(path: Path) -> None:
    """A module or file that moved is renamed in the docs too."""
    missing = []
    for span in CODE_SPAN.findall(path.read_text(encoding="utf-8")):
        for name in FILE_PATH.findall(span):
            if name.startswith(("share/", "../")) or "NAME" in name:
                continue  # an installed path, beside the clone, or a placeholder
            if not any((base / name).exists() for base in (ROOT, ROOT / "lbcs_ros")):
                missing.append(name)
    assert not missing, f"{path.relative_to(ROOT)} names files that do not exist: {missing}"
