"""The package's folders are layers: a module imports only its own folder and the folders below.

Read from the source with ``ast`` (every ``import`` and ``from ... import``, at module
level or inside a function), so a lazy import counts as much as one at the top.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "wristdrake"

# The order, bottom up, in one place. Folders on one rank are peers: neither imports the
# other (analysis/ never reaches station/, sweeps/ and viz/ are apart).
LAYERS = (
    ("outputs",),  # the modules at the top of the package: outputs, kernel (jit, 3x3 primitives)
    ("arms",),
    ("control",),
    ("scenarios",),
    ("station", "analysis"),
    ("simulation",),
    ("sweeps", "viz"),
    ("apps",),
    ("__main__",),
)
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}
# The commands import libraries, never each other; the dispatcher (its UsageError, its main).
DISPATCHER = "wristdrake.apps.cli"


def _module_name(path):
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
FOLDERS = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}


def _imports(path):
    """The wristdrake modules ``path`` imports, as (line, dotted name)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            assert node.level == 0, f"{path}:{node.lineno}: a relative import"
            for a in node.names:  # "from wristdrake.x import y": y is a module or a name in x
                child = f"{node.module}.{a.name}"
                found.append((node.lineno, child if child in MODULES else node.module))
    return [(line, name) for line, name in found if name.split(".")[0] == "wristdrake"]


def _folder(name):
    """The layer of module ``name``: its folder, or ``outputs`` for a module at the top
    (``__main__`` its own)."""
    parts = name.split(".")
    if len(parts) == 1 or (len(parts) == 2 and parts[1] not in FOLDERS and parts[1] != "__main__"):
        return "outputs"
    return parts[1]


def test_every_module_is_in_a_known_layer():
    unknown = sorted(n for n in MODULES if _folder(n) not in RANK)
    assert not unknown, f"modules outside the layers of LAYERS: {unknown}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_import_reaches_a_folder_above_or_beside(name):
    here = _folder(name)
    bad = [
        f"{name}:{line} imports {target} ({_folder(target)}/ is not below {here}/)"
        for line, target in _imports(MODULES[name])
        if _folder(target) != here and RANK[_folder(target)] >= RANK[here]
    ]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("name", sorted(n for n in MODULES if _folder(n) == "apps"))
def test_a_command_imports_no_other_command(name):
    bad = [
        f"{name}:{line} imports {target}"
        for line, target in _imports(MODULES[name])
        if _folder(target) == "apps" and target not in (name, DISPATCHER, "wristdrake.apps")
    ]
    assert not bad, "\n".join(bad)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The two rules fail on a lazy upward import and on one command importing another."""
    source = "def f():\n    from wristdrake.simulation import runner\n"
    (tmp_path / "m.py").write_text(source + "from wristdrake.apps import compare\n")
    targets = sorted(t for _, t in _imports(tmp_path / "m.py"))
    assert targets == ["wristdrake.apps.compare", "wristdrake.simulation.runner"]
    assert RANK[_folder(targets[1])] > RANK["control"]
    assert _folder(targets[0]) == "apps" and targets[0] != DISPATCHER


def _graph(lazy):
    """Module -> modules it imports (module level only unless ``lazy``)."""
    graph = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        nodes = ast.walk(tree) if lazy else tree.body
        targets = set()
        for node in nodes:
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                for a in node.names:
                    child = f"{node.module}.{a.name}"
                    targets.add(child if child in MODULES else node.module)
        graph[name] = {t for t in targets if t in MODULES and t != name}
    return graph


def _cycles(graph):
    """Modules on a cycle of ``graph`` (a package's __init__ and its own modules excepted)."""
    on_cycle = set()
    for start in graph:
        stack, seen = [start], set()
        while stack:
            node = stack.pop()
            for nxt in graph[node]:
                if nxt == start:
                    on_cycle.add(start)
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
    return on_cycle


def test_the_cycle_finder_finds_one():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == {"a", "b", "c"}


def test_no_import_cycle_between_modules():
    # A folder's __init__ imports its modules, which import their siblings through the
    # folder: that is the package, not a cycle between modules.
    graph = {
        n: {t for t in ts if not MODULES[t].name == "__init__.py"}
        for n, ts in _graph(lazy=True).items()
        if MODULES[n].name != "__init__.py"
    }
    assert not _cycles(graph)
