"""The project's packages import in one direction: the package import graph has no cycle, and modules import the
project's own modules at their top, where the graph can see them (a function-level import hides an edge)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.name for p in ROOT.iterdir()
                  if (p / "__init__.py").is_file() and p.name not in ("tests", "bench", "h2r"))
MODULES = ["typed_config"]
PROJECT = set(PACKAGES) | set(MODULES)


def library_files() -> dict[Path, str]:
    """Every library module and its package. Command lines (`__main__.py`, train.py, convert.py, evaluate.py) are
    entry points: they may import any package and none imports them, so they are outside the graph's cycles."""
    files = {f: pkg for pkg in PACKAGES for f in (ROOT / pkg).rglob("*.py") if f.name != "__main__.py"}
    files.update({ROOT / f"{m}.py": m for m in MODULES})
    return files


def _ours(dotted: str) -> str:
    """The top-level name an import reaches: our packages are `h2r.<package>` (h2r/__init__.py)."""
    parts = dotted.split(".")
    return parts[1] if parts[0] == "h2r" and len(parts) > 1 else parts[0]


def imported(node: ast.AST, package: str) -> list[str]:
    if isinstance(node, ast.Import):
        return [_ours(a.name) for a in node.names]
    if isinstance(node, ast.ImportFrom):
        if node.level:
            return [package]
        if node.module == "h2r":  # from h2r import compute, typed_config
            return [a.name for a in node.names]
        return [_ours(node.module)]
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


def test_the_project_installs_one_name_and_every_package_is_under_it(tmp_path):
    """Issue 47 item 9: the editable install puts `h2r` alone on the import path: from any folder, each of our
    packages is `h2r.<package>` and none of them, nor train/evaluate/convert, is importable by its bare name, so no
    other library's `datasets`, `robot` or `evaluate` is shadowed."""
    import subprocess
    import sys
    import tomllib

    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"] == ["h2r"]
    names = [*PACKAGES, *MODULES, "train", "evaluate", "convert", "plan"]
    code = ("import importlib, importlib.util, sys\n"
            f"names = {names!r}\n"
            "ours = lambda n: {sys.argv[1] + '/' + n + '/__init__.py', sys.argv[1] + '/' + n + '.py'}\n"
            "bare = [n for n in names if importlib.util.find_spec(n) is not None and "
            "importlib.util.find_spec(n).origin in ours(n)]\n"
            "missing = [n for n in names[:-4] if importlib.util.find_spec('h2r.' + n) is None]\n"
            "print(bare, missing)")
    r = subprocess.run([sys.executable, "-c", code, str(ROOT)], cwd=tmp_path, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[] []", r.stdout + r.stderr


def test_hugging_faces_datasets_imports_beside_ours(tmp_path):
    """Hugging Face's `datasets` (LeRobot's reader reads with it) is installed in the project's environment and
    imported by its own name, from any folder, in one process beside our `h2r.datasets`."""
    import subprocess
    import sys

    code = ("from datasets import Dataset\n"
            "import datasets, h2r.datasets.format as ours\n"
            "ds = Dataset.from_dict({'joint': [0.1, 0.2]})\n"
            "print(datasets.__file__.split('site-packages')[0][-12:] != '', len(ds), ours.FORMAT_VERSION)")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[:2] == ["True", "2"]
