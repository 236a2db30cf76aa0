"""The project's modules import each other without a cycle, imports inside functions included
(only those under ``if TYPE_CHECKING:`` are left out: they never run)."""

from __future__ import annotations

import ast
from pathlib import Path

APP = Path(__file__).resolve().parents[1] / "app"


def _module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """The ids of the import statements that only a type checker runs."""
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped |= {id(inner) for stmt in node.body for inner in ast.walk(stmt)}
    return skipped


def import_graph(root: Path = APP) -> dict[str, set[str]]:
    """Each module of ``root`` -> the modules of ``root`` it imports, anywhere in its code."""
    modules = {_module_name(path, root): path for path in root.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skipped = _type_checking_nodes(tree)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets: set[str] = set()
        for node in ast.walk(tree):
            if id(node) in skipped:
                continue
            if isinstance(node, ast.Import):
                targets |= {alias.name for alias in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                    base = ".".join([*anchor, *([base] if base else [])])
                targets.add(base)
                # ``from package import module`` imports that module too.
                targets |= {f"{base}.{alias.name}" for alias in node.names}
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected group of two or more modules (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def _is_ancestor(package: str, module: str) -> bool:
    return module.startswith(f"{package}.")


def test_the_graph_sees_imports_inside_functions(tmp_path):
    pkg = tmp_path / "app"
    (pkg / "a").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a" / "__init__.py").write_text("")
    (pkg / "a" / "x.py").write_text("from app.a import y\n")
    (pkg / "a" / "y.py").write_text("def f():\n    from app.a.x import g\n")
    (pkg / "a" / "z.py").write_text("from typing import TYPE_CHECKING\n"
                                    "if TYPE_CHECKING:\n    from app.a.x import g\n")
    graph = import_graph(pkg)
    assert graph["app.a.x"] == {"app.a", "app.a.y"} and graph["app.a.y"] == {"app.a.x"}
    assert graph["app.a.z"] == set()
    assert cycles(graph) == [["app.a.x", "app.a.y"]]


def test_no_module_of_the_app_imports_itself_round_a_cycle():
    graph = import_graph()
    # A package's __init__ re-exporting its own modules is no cycle: Python imports a package
    # before its modules, so those edges are left out.
    graph = {m: {t for t in targets if not _is_ancestor(t, m) and not _is_ancestor(m, t)}
             for m, targets in graph.items()}
    assert len(graph) > 100  # the whole app was read
    assert cycles(graph) == []
