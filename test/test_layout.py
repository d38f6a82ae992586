"""The package's layers: imports go one way
(tools -> ros -> recording -> human -> protocol -> api -> planners -> core), with no cycles.

Read from the source with :mod:`ast`, function-level imports included, so a
lazy import cannot hide a cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "oeg_ros"
# Lower rank may never import higher rank. resources and errors sit at the bottom.
RANK = {
    "resources": 0, "core": 1, "planners": 2, "api": 3, "protocol": 4, "human": 5, "recording": 6,
    "ros": 7, "tools": 8, "__main__": 9,
}


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    me = module_name(path).split(".")
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = me[: len(me) - node.level + (1 if path.name == "__init__.py" else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("oeg_ros"):
                continue
            for alias in node.names:
                # `from oeg_ros.x import y` may name a submodule y
                sub = f"{mod}.{alias.name}"
                out.add(sub if (PKG.parent / Path(*sub.split("."))).with_suffix(".py").is_file() else mod)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("oeg_ros"))
    return out


def graph() -> dict[str, set[str]]:
    return {module_name(p): imports_of(p) for p in PKG.rglob("*.py")}


def layer(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_no_module_imports_a_higher_layer() -> None:
    wrong = []
    for mod, deps in graph().items():
        if layer(mod) not in RANK:
            continue
        for dep in deps:
            if layer(dep) in RANK and RANK[layer(dep)] > RANK[layer(mod)]:
                wrong.append(f"{mod} -> {dep}")
    assert wrong == []


def test_there_are_no_import_cycles() -> None:
    g = graph()
    cycles: list[list[str]] = []
    state: dict[str, int] = {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for d in sorted(g.get(m, ())):
            if d not in g:
                continue
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                visit(d, stack + [d])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [m])
    assert cycles == []


def test_only_the_planners_layer_imports_unified_planning_and_only_ros_imports_rclpy() -> None:
    offenders = []
    for path in PKG.rglob("*.py"):
        mod = module_name(path)
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            for n in names:
                top = n.split(".")[0]
                if top in ("unified_planning", "up_symk", "up_fast_downward") and layer(mod) != "planners":
                    offenders.append(f"{mod} imports {n}")
                if top in ("rclpy", "std_msgs", "diagnostic_msgs", "rcl_interfaces") and layer(mod) != "ros":
                    offenders.append(f"{mod} imports {n}")
    assert offenders == []


def test_every_package_of_oeg_ros_has_a_layer() -> None:
    """A new folder must be given its place in the order, or the rule above would not see it."""
    folders = {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert folders - set(RANK) == set()
