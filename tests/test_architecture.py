"""The package's shape: no two modules import each other (not even lazily inside a function or under
``TYPE_CHECKING``), and no module outgrows one concern's length."""

import ast
from pathlib import Path

from grasplib import paths

PACKAGE = paths.REPO / "grasplib"
MAX_LINES = 650
# modules over MAX_LINES that are being split: path (relative to the repository) → why they are allowed for now
KNOWN_LONG: dict[str, str] = {}


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PACKAGE.rglob("*.py")):
        parts = list(f.relative_to(paths.REPO).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The grasplib modules that ``name`` (file ``path``) imports anywhere in its file."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            stem = ".".join(base + ([node.module] if node.module else []))
            targets = [f"{stem}.{a.name}" if f"{stem}.{a.name}" in modules else stem for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in modules:  # `import grasplib.sim.trials as T` names a module; a name in it, its module
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def test_the_import_graph_is_read_from_every_kind_of_import_statement():
    graph = import_graph()
    assert "grasplib.rectangles" in graph["grasplib.camera"]  # from . import rectangles as rect
    assert "grasplib.sim.trial_config" in graph["grasplib.sim.trials"]  # from .trial_config import …
    assert "grasplib.candidates" in graph["grasplib.baselines"]  # a lazy import inside a method


def test_no_two_modules_import_each_other():
    graph = import_graph()
    cycles = sorted((a, b) for a, deps in graph.items() for b in deps if a < b and a in graph.get(b, ()))
    assert not cycles, f"modules that import each other: {cycles}"


def test_no_module_is_longer_than_one_concern():
    long = {f.relative_to(paths.REPO).as_posix(): n for f in _modules().values()
            if (n := len(f.read_text().splitlines())) > MAX_LINES}
    unexplained = {k: n for k, n in long.items() if k not in KNOWN_LONG}
    assert not unexplained, f"modules over {MAX_LINES} lines (split them by concern): {unexplained}"
    for k, why in KNOWN_LONG.items():
        assert why.strip(), f"{k} is allowed to be long without a reason"
        assert k in long, f"{k} is no longer over {MAX_LINES} lines: take it off KNOWN_LONG"
