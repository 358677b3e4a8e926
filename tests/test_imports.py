"""The project's packages import in one direction: the package import graph has no cycle, and modules import the
project's own modules at their top, where the graph can see them (a function-level import hides an edge)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file() and p.name not in ("tests", "bench"))
MODULES = ["typed_config"]
PROJECT = set(PACKAGES) | set(MODULES)


def library_files() -> dict[Path, str]:
    """Every library module and its package. Command lines (`__main__.py`, train.py, convert.py, evaluate.py) are
    entry points: they may import any package and none imports them, so they are outside the graph's cycles."""
    files = {f: pkg for pkg in PACKAGES for f in (ROOT / pkg).rglob("*.py") if f.name != "__main__.py"}
    files.update({ROOT / f"{m}.py": m for m in MODULES})
    return files


def imported(node: ast.AST, package: str) -> list[str]:
    if isinstance(node, ast.Import):
        return [a.name.split(".")[0] for a in node.names]
    if isinstance(node, ast.ImportFrom):
        return [package] if node.level else [node.module.split(".")[0]]
    return []


def package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {p: set() for p in PROJECT}
    for f, pkg in library_files().items():
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            graph[pkg].update(t for t in imported(node, pkg) if t in PROJECT and t != pkg)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return path[path.index(m):] + [m]
            if m not in state and (c := visit(m)):
                return c
        state[n] = 2
        path.pop()
        return None

    for n in sorted(graph):
        if n not in state and (c := visit(n)):
            return c
    return None


def test_find_cycle_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_the_package_graph_has_no_cycle():
    graph = package_graph()
    assert find_cycle(graph) is None, f"import cycle between packages: {' -> '.join(find_cycle(graph))}"
    # The layers the design names: the arm's model and the simulator below everything that reads data or runs a route.
    assert graph["robot"] <= {"typed_config"}
    assert graph["sim"] <= {"robot", "typed_config"}
    assert "conversion" not in graph["translation"] | graph["pose"] | graph["datasets"]


def test_imports_inside_functions_are_for_heavy_or_optional_dependencies_and_say_so():
    """A function-level import never names the project's own modules (it would hide a cycle from the graph), and
    any other carries a comment, on its line or the line above, saying why it waits (an optional or slow package)."""
    hidden, silent = [], []
    for f in [*library_files(), *ROOT.glob("*.py"), *ROOT.glob("*/__main__.py"), *ROOT.glob("bench/*.py")]:
        text = f.read_text()
        lines, tree = text.splitlines(), ast.parse(text, str(f))
        top = {id(n) for n in tree.body}
        top |= {id(m) for n in tree.body if isinstance(n, ast.If | ast.Try)
                for m in [*n.body, *n.orelse, *getattr(n, "finalbody", [])]}
        for node in ast.walk(tree):
            names = imported(node, f.parent.name)
            if not names or id(node) in top:
                continue
            where = f"{f.relative_to(ROOT)}:{node.lineno}"
            if any(t in PROJECT | {"bench"} for t in names):
                hidden.append(where)
            elif "#" not in lines[node.lineno - 1] and not lines[node.lineno - 2].strip().startswith("#"):
                silent.append(where)
    assert not hidden, f"project modules imported inside functions: {hidden}"
    assert not silent, f"function-level imports without a comment saying why: {silent}"


def test_every_package_is_installed():
    """pyproject.toml's package list names every package (an editable install finds no other)."""
    import fnmatch
    import tomllib

    include = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]["include"]
    assert [p for p in PACKAGES if not any(fnmatch.fnmatch(p, pat) for pat in include)] == []
