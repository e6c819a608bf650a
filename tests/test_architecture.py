"""The house plan (ARCHITECTURE.md) holds: every import points down the layers, no module
imports another in a circle, and no private name crosses a module boundary."""
from __future__ import annotations

import ast
from functools import lru_cache
from pathlib import Path

import pytest

PKG_DIR = Path(__file__).resolve().parent.parent / "stationkeep_cli"
PKG = "stationkeep_cli"

# bottom first; a package may import only from packages of lower layers (and from itself)
LAYERS = [
    {"", "errors", "resources", "obligation"},
    {"maths"},
    {"spec"},
    {"kyx"},
    {"backends"},
    {"obligations"},
    {"prove"},
    {"sim"},
    {"render"},
    {"kyximport"},
    {"report"},
    {"commands"},
    {"cli"},
    {"__main__"},
]
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}


def _modules() -> dict:
    out = {}
    for path in sorted(PKG_DIR.rglob("*.py")):
        parts = list(path.relative_to(PKG_DIR).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        out[".".join([PKG] + parts)] = (path, is_pkg)
    return out


MODULES = _modules()


@lru_cache(maxsize=None)
def _tree(path: Path) -> ast.Module:
    """A module's syntax tree, parsed once for all the tests of this file."""
    return ast.parse(path.read_text(encoding="utf-8"))


@lru_cache(maxsize=None)
def _imports(name: str, path: Path, is_pkg: bool) -> tuple:
    """(imported module, imported names, line) for every import of a package module, at any
    depth (function-level imports count)."""
    return tuple(_walk_imports(name, path, is_pkg))


def _walk_imports(name: str, path: Path, is_pkg: bool):
    package = name if is_pkg else name.rsplit(".", 1)[0]
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target != PKG and not target.startswith(PKG + "."):
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                yield (sub if sub in MODULES else target), alias.name, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith(PKG):
                    yield alias.name, None, node.lineno


def _top(module: str) -> str:
    rest = module[len(PKG) + 1:] if module != PKG else ""
    return rest.split(".")[0]


def test_every_package_has_a_layer():
    tops = {_top(m) for m in MODULES}
    assert tops <= set(LAYER), f"packages without a layer in LAYERS: {tops - set(LAYER)}"


def test_every_import_points_down():
    wrong = []
    for name, (path, is_pkg) in MODULES.items():
        here = _top(name)
        for target, _, line in _imports(name, path, is_pkg):
            there = _top(target)
            if there != here and LAYER[there] >= LAYER[here]:
                wrong.append(f"{path.relative_to(PKG_DIR.parent)}:{line}: {here} imports {there}")
    assert not wrong, "imports that do not point down:\n" + "\n".join(wrong)


def test_no_import_circles():
    graph = {name: {t for t, _, _ in _imports(name, *MODULES[name]) if t != name}
             for name in MODULES}
    # a package's __init__ may import its own modules; a module importing its package's
    # __init__ would close a circle through it
    state: dict = {}
    stack: list = []
    circles = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if t not in MODULES:
                continue
            if state.get(t) == 1:
                circles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif state.get(t) is None:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(MODULES):
        if state.get(m) is None:
            visit(m)
    assert not circles, "import circles:\n" + "\n".join(circles)


def test_no_private_name_crosses_a_module():
    wrong = []
    for name, (path, is_pkg) in MODULES.items():
        for target, imported, line in _imports(name, path, is_pkg):
            if imported and imported.startswith("_") and not imported.startswith("__"):
                wrong.append(f"{path.relative_to(PKG_DIR.parent)}:{line}: {imported} from {target}")
    assert not wrong, "private names imported across modules:\n" + "\n".join(wrong)


@pytest.mark.parametrize("doc", ["ARCHITECTURE.md"])
def test_the_house_plan_names_every_package(doc):
    text = (PKG_DIR.parent / doc).read_text(encoding="utf-8")
    for top in sorted({_top(m) for m in MODULES if "." in m[len(PKG) + 1:]} - {""}):
        assert f"{top}/" in text, f"{doc} does not describe {top}/"


def test_pyproject_ships_every_package():
    text = (PKG_DIR.parent / "pyproject.toml").read_text(encoding="utf-8")
    for name, (_, is_pkg) in MODULES.items():
        if is_pkg:
            assert f'"{name}"' in text, f"pyproject.toml does not list the package {name}"


def test_a_long_module_says_why_it_is_one_piece():
    long = []
    for name, (path, _) in MODULES.items():
        text = path.read_text(encoding="utf-8")
        if text.count("\n") > 600:
            doc = ast.get_docstring(_tree(path)) or ""
            if "One piece" not in doc:
                long.append(str(path.relative_to(PKG_DIR.parent)))
    assert not long, "modules over 600 lines without a reason at their top: " + ", ".join(long)


def test_no_function_is_over_80_lines():
    """A long function is split where it has parts (ARCHITECTURE.md asks for about 60 lines;
    80 is where this test draws the line)."""
    long = []
    for name, (path, _) in MODULES.items():
        for node in ast.walk(_tree(path)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 80:
                    long.append(f"{path.relative_to(PKG_DIR.parent)}:{node.lineno} {node.name} ({n})")
    assert not long, "functions over 80 lines:\n" + "\n".join(long)
