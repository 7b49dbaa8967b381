"""The structure as a contract: no import cycle between modules, no private name imported from
another module, command modules that only parse, call and print, and a design document whose
module map names every module. (The layers themselves are import-linter's contracts in
pyproject.toml, run by ``make test``; they are asserted here too so that pytest alone checks them.)"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "scenes", "render", "detector", "benchmark")
CLI_MAX_LINES = 150


def _graph() -> grimp.ImportGraph:
    return grimp.build_graph(*(f"horizon_bench.{p}" for p in PACKAGES), cache_dir=None)


def _modules() -> dict[str, Path]:
    """Every module of the project by dotted name (packages by their __init__)."""
    out = {}
    for top in PACKAGES:
        for path in (ROOT / top).rglob("*.py"):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
            out["horizon_bench." + ".".join(parts)] = path
    return out


def strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles of ``edges`` (module -> modules it imports): Tarjan's components of more than one."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle_and_only_cycles():
    assert strongly_connected({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert strongly_connected({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_modules_counting_imports_inside_functions():
    g = _graph()
    project = [m for m in g.modules if m.startswith("horizon_bench.")]
    # A package importing its own submodules (a facade's __init__) is not a cycle between modules.
    edges = {}
    for m in project:
        edges[m] = {i for i in g.find_modules_directly_imported_by(m)
                    if i.startswith("horizon_bench.") and not m.startswith(i + ".")}  # fmt: skip
    assert strongly_connected(edges) == []


def test_nothing_outside_the_command_line_imports_it():
    # import-linter's contract covers the layers below benchmark; inside it, this test.
    g = _graph()
    cli = "horizon_bench.benchmark.cli"
    outside = [m for m in g.modules if m.startswith("horizon_bench.") and not (m == cli or m.startswith(cli + "."))]
    bad = sorted(f"{m} -> {i}" for m in outside for i in g.find_modules_directly_imported_by(m)
                 if i == cli or i.startswith(cli + "."))  # fmt: skip
    assert bad == []


def test_the_layer_contracts_hold():
    run = subprocess.run([str(Path(sys.executable).parent / "lint-imports"), "--no-cache"], cwd=ROOT,
                         capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stdout[-3000:]


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_uses(source: str, own: str, modules: set[str]) -> list[str]:
    """``LINE NAME`` for each private name of another project module that ``source`` (the module
    ``own``) imports (``from horizon_bench.x import _y``) or reaches through a module it imported
    (``x._y``); ``modules`` are the project's module names."""
    tree = ast.parse(source)
    aliases = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("horizon_bench."):
            aliases |= {a.asname or a.name for a in node.names if f"{node.module}.{a.name}" in modules}
        elif isinstance(node, ast.Import):
            aliases |= {a.asname for a in node.names if a.asname and a.name in modules}
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("horizon_bench."):
            if node.module != own:
                bad += [f"{node.lineno} {node.module}.{a.name}" for a in node.names if _private(a.name)]
        elif isinstance(node, ast.Attribute) and _private(node.attr) and isinstance(node.value, ast.Name):
            if node.value.id in aliases:
                bad.append(f"{node.lineno} {node.value.id}.{node.attr}")
    return bad


def test_no_module_uses_a_private_name_of_another_module():
    mods = _modules()
    bad = [f"{path.relative_to(ROOT)}:{hit}" for name, path in sorted(mods.items())
           for hit in private_uses(path.read_text(encoding="utf-8"), name, set(mods))]  # fmt: skip
    assert bad == []


def test_a_private_name_of_another_module_is_found():
    src = "from horizon_bench.core.files import _x, y\nfrom horizon_bench.core import files\nfiles._y\nfiles.z\n"
    mods = {"horizon_bench.core.files", "horizon_bench.core.m"}
    assert private_uses(src, "horizon_bench.core.m", mods) == ["1 horizon_bench.core.files._x", "3 files._y"]
    assert private_uses("from horizon_bench.core.m import _x\n", "horizon_bench.core.m", mods) == []


def test_every_command_module_is_thin():
    long = {p.name: n for p in (ROOT / "benchmark" / "cli").glob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) >= CLI_MAX_LINES}  # fmt: skip
    assert long == {}


def test_the_design_documents_module_map_names_every_module():
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    section = text.split("## Module map", 1)[1].split("\n## ", 1)[0]
    listed = {m for m in re.findall(r"`([a-z_][a-z0-9_/]*\.py)`", section) if m.split("/")[0] in PACKAGES}
    files = {str(p.relative_to(ROOT)) for p in _modules().values()}
    assert sorted(files - listed) == [], "modules missing from docs/design.md, 'Module map'"
    assert sorted(listed - files) == [], "docs/design.md, 'Module map' names modules that do not exist"
