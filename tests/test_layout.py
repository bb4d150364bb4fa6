"""The layout's import rules (README "Layout"), checked on every import statement of the tree.

Imports are read with ``ast`` (lazy imports inside functions count too) and followed through
the project's own modules, so a forbidden package reached through a helper is caught as well.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path
from typing import Dict, Iterable, List, Set

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("nodes", "dataset", "model", "pipeline")
HEAVY = ("rospy", "rosbags", "pandas", "torch")
ROS_MESSAGES = ("rosgraph_msgs", "sensor_msgs", "std_msgs", "std_srvs", "nav_msgs")
ROBOT_NODES = ("nodes.docking_node", "nodes.wheel_controller_node")
STDLIB = set(sys.stdlib_module_names) | {"__future__"}


def module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, known: Set[str]) -> Set[str]:
    """Every module a file imports (``from a import b`` counts ``a.b`` when that is ours)."""
    found: Set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(
                f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in known
            )
    # rosrun scripts import their sibling ``node_entry`` by its bare name
    return {f"nodes.{m}" if f"nodes.{m}" in known else m for m in found}


def import_graph(root: Path, packages: Iterable[str] = PACKAGES) -> Dict[str, Set[str]]:
    files = {module_name(root, p): p for pkg in packages for p in (root / pkg).rglob("*.py")}
    return {name: imports_of(path, set(files)) for name, path in files.items()}


def with_parents(module: str) -> List[str]:
    parts = module.split(".")
    return [".".join(parts[: i + 1]) for i in range(len(parts))]


def reached(graph: Dict[str, Set[str]], start: str) -> Set[str]:
    """Every module ``start`` imports, directly or through the project's own modules."""
    seen: Set[str] = set()
    todo = [start]
    while todo:
        for target in graph.get(todo.pop(), set()):
            for name in with_parents(target):
                if name not in seen:
                    seen.add(name)
                    todo.append(name)
    return seen


def top(module: str) -> str:
    return module.split(".")[0]


def under(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def violations(graph: Dict[str, Set[str]]) -> List[str]:
    """Each broken rule as ``module: what it imports (rule)``."""
    out: List[str] = []
    for module, direct in sorted(graph.items()):
        everything = reached(graph, module)
        if under(module, "nodes.control") or under(module, "nodes.sim"):
            own = ("nodes.common", "nodes.control") + (
                ("nodes.sim",) if under(module, "nodes.sim") else ()
            )
            for target in sorted(direct):
                ok = top(target) in STDLIB or top(target) == "numpy" or top(target) == "yaml"
                ok = ok or any(under(target, p) for p in own)
                if not ok:
                    out.append(f"{module}: {target} (a pure core imports numpy and {own})")
            out += [
                f"{module}: {t} (no {', '.join(HEAVY)} in the pure core)"
                for t in sorted(everything)
                if top(t) in HEAVY or top(t) in ROS_MESSAGES
            ]
        if under(module, "nodes.common"):
            out += [
                f"{module}: {t} (shared helpers import no other part)"
                for t in sorted(direct)
                if top(t) in PACKAGES and not under(t, "nodes.common") and t != "nodes"
            ]
        if module in ROBOT_NODES:
            out += [
                f"{module}: {t} (what runs on the robot imports nothing of the simulator)"
                for t in sorted(everything)
                if under(t, "nodes.sim") or under(t, "nodes.simrun")
            ]
        if top(module) in ("dataset", "model"):
            out += [
                f"{module}: {t} (dataset/ and model/ import no rospy and no node)"
                for t in sorted(everything)
                if top(t) == "rospy" or t.endswith("_node") or top(t) in ROS_MESSAGES
            ]
    return out


def test_the_tree_keeps_every_import_rule() -> None:
    assert violations(import_graph(ROOT)) == []


def test_the_robot_nodes_need_no_simulator_at_all() -> None:
    graph = import_graph(ROOT)
    for node in ROBOT_NODES:
        assert not [m for m in reached(graph, node) if m.startswith("nodes.sim")], node


def _tree(tmp_path: Path, files: Dict[str, str]) -> Dict[str, Set[str]]:
    base = {
        "nodes/__init__.py": "",
        "nodes/common/__init__.py": "",
        "nodes/common/config.py": "import yaml\n",
        "nodes/control/__init__.py": "",
        "nodes/control/pid.py": "import numpy\nfrom nodes.common import config\n",
        "nodes/sim/__init__.py": "",
        "nodes/sim/world.py": "from nodes.control.pid import x\n",
        "nodes/helper.py": "",
        "nodes/docking_node.py": "from nodes.control import pid\n",
        "dataset/__init__.py": "",
        "dataset/read.py": "import pandas\n",
    }
    for name, text in {**base, **files}.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return import_graph(tmp_path, ("nodes", "dataset"))


def test_a_clean_tree_passes(tmp_path: Path) -> None:
    assert violations(_tree(tmp_path, {})) == []


@pytest.mark.parametrize(
    ("files", "culprit"),
    [
        ({"nodes/control/pid.py": "import rospy\n"}, "nodes.control.pid: rospy"),
        ({"nodes/control/pid.py": "import pandas\n"}, "nodes.control.pid: pandas"),
        ({"nodes/control/pid.py": "from nodes.sim import world\n"}, "nodes.control.pid: nodes.sim"),
        (
            {"nodes/sim/world.py": "def f():\n    import torch\n"},  # lazy imports count
            "nodes.sim.world: torch",
        ),
        ({"nodes/sim/world.py": "from nodes import helper\n"}, "nodes.sim.world: nodes.helper"),
        (
            {"nodes/common/config.py": "from nodes.control import pid\n"},
            "nodes.common.config: nodes.control",
        ),
        (  # the simulator reached through a helper
            {
                "nodes/helper.py": "from nodes.sim.world import w\n",
                "nodes/docking_node.py": "from nodes import helper\n",
            },
            "nodes.docking_node: nodes.sim",
        ),
        ({"dataset/read.py": "import rospy\n"}, "dataset.read: rospy"),
        (
            {"dataset/read.py": "from nodes import docking_node\n"},
            "dataset.read: nodes.docking_node",
        ),
    ],
)
def test_a_forbidden_import_is_named(tmp_path: Path, files: Dict[str, str], culprit: str) -> None:
    found = violations(_tree(tmp_path, files))
    assert any(v.startswith(culprit) for v in found), found
