"""The package's plan, read from its own imports: each module imports only its own layer or the
ones below, no import cycle exists (imports inside functions count), shipped code never
reaches into tests/, and the old import paths plugin authors use still name the same objects.

`LAYERS` is the plan of docs/design.md in one table; a move that breaks it fails here first.
"""

from __future__ import annotations

import ast
import importlib
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "termphong"

# Layer of each top-level name under termphong; a module may import its own package and any
# package of a lower layer. The faces (cli, tui, bench) share the top layer and may use one
# another (the command starts the viewer and the bench), as long as no cycle appears.
LAYERS = {
    "util": 0,
    "terminal": 1,
    "mesh": 1,
    "scene": 2,
    "shading": 3,
    "occlusion": 4,
    "renderer": 5,
    "__init__": 6,  # the public API: render, load_scene, ... (built on the renderer)
    "cli": 7,
    "tui": 7,
    "bench": 7,
    "__main__": 8,
}
FACES = {"cli", "tui", "bench"}
# Old paths of moved modules, kept for plugin authors (the same module object): shipped code
# imports the new path.
COMPAT = {
    "plugins": "termphong.shading.registry",
    "pipeline": "termphong.renderer.pipeline",
    "limits": "termphong.util.limits",
    "ssao": "termphong.occlusion.ssao",
    "raytrace": "termphong.occlusion.raytrace",
}
MAX_LOOSE = 8  # modules directly in src/termphong (__init__, __main__, the old paths)
MAX_CLASS_LINES = 400


@dataclass(frozen=True)
class Import:
    source: str  # the importing module, dotted
    target: str  # the imported module, dotted
    line: int


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def read_modules(root: Path) -> dict[str, ast.Module]:
    return {module_name(p, root): ast.parse(p.read_text(encoding="utf-8"), str(p))
            for p in sorted(root.rglob("*.py"))}


def imports(modules: dict[str, ast.Module], root: Path) -> list[Import]:
    """Every import of a termphong module, at any depth of the code: `from termphong.x import y`
    counts as an import of termphong.x.y when that is a module, else of termphong.x; a constant
    `import_module("...")` counts too."""
    top = root.name
    found: list[Import] = []
    for name, tree in modules.items():
        is_package = (root.parent / Path(*name.split("."), "__init__.py")).exists()
        package = name.split(".") if is_package else name.split(".")[:-1]
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package[:len(package) - node.level + 1] + ([base] if base
                                                                                  else []))
                for a in node.names:
                    full = f"{base}.{a.name}"
                    targets.append(full if full in modules else base)
            elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(
                    node.func, "id", None)) == "import_module" and node.args
                  and isinstance(node.args[0], ast.Constant)
                  and isinstance(node.args[0].value, str)):
                targets = [node.args[0].value]
            for target in targets:
                if target == top or target.startswith(top + "."):
                    if target != name:
                        found.append(Import(name, target, node.lineno))
                elif target.split(".")[0] in _test_module_names():
                    found.append(Import(name, "tests." + target, node.lineno))
    return found


def _test_module_names() -> set[str]:
    return {p.stem for p in (ROOT / "tests").glob("*.py")}


def layer_of(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "__init__"
    return parts[1]


def upward(found: list[Import]) -> list[str]:
    """Imports of a higher layer (or a sibling of the same layer that is not a face)."""
    bad = []
    for imp in found:
        if imp.target.startswith("tests."):
            continue
        src, dst = layer_of(imp.source), layer_of(imp.target)
        if src == dst or dst not in LAYERS or src not in LAYERS:
            continue
        if LAYERS[dst] > LAYERS[src] or (LAYERS[dst] == LAYERS[src]
                                          and not {src, dst} <= FACES):
            bad.append(f"{imp.source}:{imp.line} imports {imp.target} "
                       f"({dst}, layer {LAYERS[dst]}, above {src}, layer {LAYERS[src]})")
    return bad


def cycles(found: list[Import]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    graph: dict[str, set[str]] = {}
    for imp in found:
        graph.setdefault(imp.source, set()).add(imp.target)
        graph.setdefault(imp.target, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


@pytest.fixture(scope="module")
def found() -> list[Import]:
    return imports(read_modules(PACKAGE), PACKAGE)


def test_every_package_is_in_the_plan():
    names = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir()
             if (p.suffix == ".py" or (p / "__init__.py").exists())}
    assert names - set(COMPAT) <= set(LAYERS), names - set(LAYERS) - set(COMPAT)


def test_no_module_imports_a_layer_above_its_own(found):
    assert upward(found) == []


def test_no_import_cycles(found):
    assert cycles(found) == []


def test_shipped_code_never_imports_the_tests(found):
    assert [f"{i.source}:{i.line} imports {i.target}" for i in found
            if i.target.startswith("tests.")] == []
    for path in PACKAGE.rglob("*.py"):
        assert '"tests"' not in path.read_text(encoding="utf-8"), path


def test_shipped_code_imports_the_new_paths_not_the_old(found):
    old = {f"termphong.{name}" for name in COMPAT}
    assert [f"{i.source}:{i.line} imports {i.target}" for i in found
            if i.target in old and i.source not in old] == []


def test_few_modules_are_loose_and_no_class_is_huge():
    loose = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(loose) <= MAX_LOOSE, loose
    big = []
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_CLASS_LINES:
                    big.append(f"{path.relative_to(PACKAGE)}:{node.name} {lines} lines")
    assert big == []


def test_every_package_says_what_it_owns_and_may_import():
    for init in PACKAGE.glob("*/__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8")))
        assert doc and "import" in doc, f"{init.relative_to(ROOT)} needs a docstring saying " \
                                        "what it owns and what it may import"


# --- the checker catches what it exists to catch: a planted upward import and a cycle ---


def _plant(tmp_path: Path, files: dict[str, str]) -> list[Import]:
    root = tmp_path / "termphong"
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return imports(read_modules(root), root)


def test_the_checker_finds_a_planted_upward_import(tmp_path):
    found = _plant(tmp_path, {
        "__init__.py": "",
        "util/__init__.py": "",
        "util/text.py": "def f():\n    from termphong.renderer import pipeline\n",
        "renderer/__init__.py": "",
        "renderer/pipeline.py": "from termphong.util import text\n",
    })
    bad = upward(found)
    assert len(bad) == 1 and bad[0].startswith("termphong.util.text:2 imports "
                                               "termphong.renderer.pipeline"), bad
    assert cycles(found) == [["termphong.renderer.pipeline", "termphong.util.text"]]


def test_the_checker_lets_faces_use_each_other_but_not_in_a_cycle(tmp_path):
    found = _plant(tmp_path, {
        "__init__.py": "",
        "cli/__init__.py": "",
        "cli/main.py": "from termphong.bench import sweep\n",
        "cli/args.py": "",
        "bench/__init__.py": "",
        "bench/sweep.py": "from termphong.cli.args import ArgumentParser\n"
                          "from termphong.mesh import lod\n",
        "mesh/__init__.py": "",
        "mesh/lod.py": "from termphong.tui import app\n",
        "tui/__init__.py": "",
        "tui/app.py": "import gl_oracle\n",
    })
    assert upward(found) == ["termphong.mesh.lod:1 imports termphong.tui.app (tui, layer 7, "
                             "above mesh, layer 1)"]
    assert cycles(found) == []
    assert Import("termphong.tui.app", "tests.gl_oracle", 1) in found


# --- the old paths ---


@pytest.mark.parametrize("old,new", sorted(COMPAT.items()))
def test_an_old_path_is_the_new_module(old, new):
    assert importlib.import_module(f"termphong.{old}") is importlib.import_module(new)


def _documented_names(text: str) -> set[str]:
    names = set(re.findall(r"\btermphong(?:\.[A-Za-z_][A-Za-z0-9_]*)+", text))
    for module, imported in re.findall(r"from (termphong[\w.]*) import ([\w, ]+)", text):
        names |= {f"{module}.{n.strip()}" for n in imported.split(",") if n.strip()}
    return {n for n in names if not n.endswith((".toml", ".md", ".py"))}


def _resolve(dotted: str) -> object:
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


ENTRY_POINT_GROUPS = {"termphong.shading", "termphong.occlusion"}


@pytest.mark.parametrize("doc", ["plugins/README.md", "docs/python-api.md"])
def test_every_name_the_plugin_and_api_documents_give_resolves(doc):
    names = _documented_names((ROOT / doc).read_text(encoding="utf-8")) - ENTRY_POINT_GROUPS
    assert names, doc
    missing = []
    for name in sorted(names):
        try:
            _resolve(name)
        except (ImportError, AttributeError) as exc:
            missing.append(f"{name}: {exc}")
    assert missing == []
