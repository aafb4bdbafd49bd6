# SPDX-License-Identifier: Apache-2.0
"""The package's layers: every import of every module, read with ast (nothing is imported).

A module imports only from its own layer or the layers below it (the order is `LAYERS`, and
docs/development.md "Layers" says what each holds); no module imports itself back through
others (no cycle); the core and the scenarios import no ROS module.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "lbcs_ros"
# Low to high. maps/ and perception/ are reserved for the map and sensor work to come.
LAYERS = ("io", "core", "maps", "perception", "planning", "scenario", "runtime", "bag", "viz",
          "sweep", "ros", "cli")
ROS_FREE_LAYERS = ("core", "planning", "scenario", "runtime")
ROS_ROOTS = ("rclpy", "rosidl_runtime_py", "rosbag2_py", "builtin_interfaces", "launch",
             "ament_index_python")


def is_ros_module(name: str) -> bool:
    root = name.split(".")[0]
    return (root in ROS_ROOTS or root.endswith("_msgs") or root.endswith("_srvs")
            or root.startswith(("ament_", "launch")))


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _typing_only(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imports(path: Path) -> Iterator[tuple[int, str]]:
    """(line, module) of every import that runs, at module level or in a function; those
    under ``if TYPE_CHECKING:`` are typing only and skipped. ``from a import b`` gives a.b
    when a.b is a module of the package, else a."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = module_name(path) if path.name == "__init__.py" else module_name(path.parent)
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and _typing_only(node):
            skipped.update(id(n) for child in node.body for n in ast.walk(child))
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, *([base] if base else [])])
            for alias in node.names:
                full = f"{base}.{alias.name}"
                yield node.lineno, full if _is_package_module(full) else base


def _is_package_module(name: str) -> bool:
    if not name.startswith("lbcs_ros."):
        return False
    rel = PACKAGE.joinpath(*name.split(".")[1:])
    return rel.with_suffix(".py").exists() or (rel / "__init__.py").exists()


def layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "lbcs_ros" else None


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
GRAPH = {name: sorted({m for _, m in imports(p) if m.startswith("lbcs_ros")})
         for name, p in MODULES.items()}


def test_every_package_is_in_a_layer() -> None:
    packages = sorted({layer(m) for m in MODULES if layer(m) is not None})
    unplaced = [p for p in packages if p not in LAYERS]
    assert not unplaced, f"packages in no layer (add them to LAYERS and the docs): {unplaced}"


def test_no_import_from_a_higher_layer() -> None:
    wrong = []
    for name, path in MODULES.items():
        own = layer(name)
        if own is None:  # lbcs_ros/__init__.py
            continue
        for line, imported in imports(path):
            other = layer(imported)
            if other is not None and LAYERS.index(other) > LAYERS.index(own):
                wrong.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {own} imports "
                             f"{imported} ({other} is above {own})")
    assert not wrong, "\n".join(wrong)


def test_no_cycle() -> None:
    """Depth-first search over the module graph; a back edge is a cycle."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []
    cycles: list[str] = []

    def visit(name: str) -> None:
        state[name] = 1
        stack.append(name)
        for nxt in GRAPH.get(name, ()):
            if nxt not in MODULES or nxt == name:
                continue
            if state.get(nxt) == 1:
                cycles.append(" -> ".join([*stack[stack.index(nxt):], nxt]))
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[name] = 2

    for name in MODULES:
        if name not in state:
            visit(name)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


@pytest.mark.parametrize("own", ROS_FREE_LAYERS)
def test_ros_free_layers_import_no_ros(own: str) -> None:
    wrong = [f"{path.relative_to(PACKAGE.parent)}:{line}: {imported}"
             for name, path in MODULES.items() if layer(name) == own
             for line, imported in imports(path) if is_ros_module(imported)]
    assert not wrong, f"{own} must not import ROS:\n" + "\n".join(wrong)


def test_the_walk_sees_what_it_checks() -> None:
    """The checks above can fail: the walk finds a known upward and a known ROS import."""
    runner = MODULES["lbcs_ros.ros.runner"]
    found = {m for _, m in imports(runner)}
    assert "lbcs_ros.core.jit" in found and "rclpy" in found
    assert is_ros_module("nav_msgs.msg") and is_ros_module("ament_index_python.packages")
    assert not is_ros_module("numpy")
    assert LAYERS.index("cli") > LAYERS.index("ros") > LAYERS.index("bag")


def test_the_docs_list_the_layers() -> None:
    text = (PACKAGE.parent / "docs" / "development.md").read_text(encoding="utf-8")
    section = text.split("## Layers", 1)[1].split("\n## ", 1)[0]
    listed = [line.split("`")[1] for line in section.splitlines()
              if line.startswith(("- `", "1. `")) or (line[:1].isdigit() and "`" in line)]
    assert [name.rstrip("/") for name in listed] == list(LAYERS)


def private_imports(path: Path) -> list[str]:
    """`from lbcs_ros.x import _name` in `path`: a name its module keeps to itself."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("lbcs_ros"):
            found += [f"{path.relative_to(PACKAGE.parent)}:{node.lineno}: {node.module}."
                      f"{alias.name}" for alias in node.names
                      if alias.name.startswith("_") and not alias.name.startswith("__")]
    return found


def test_no_module_imports_another_modules_private_name() -> None:
    """What a module shares is public; a leading underscore is its own (planning.blocked
    imported three of planning.paths)."""
    wrong = [line for path in MODULES.values() for line in private_imports(path)]
    assert not wrong, "private names imported:\n" + "\n".join(wrong)
