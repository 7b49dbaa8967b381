"""What scenes imports: only core of the project, and only the third-party packages that
its docstring (and the README's tour) name."""

import ast
import sys
from pathlib import Path

from horizon_bench import scenes

SCENES = Path(scenes.__file__).resolve().parent
PROJECT = {"core", "scenes", "render", "detector", "benchmark"}
THIRD_PARTY = {"numpy", "scipy", "pandas", "pydantic", "yaml", "tomli_w", "ahrs", "cv2"}


def _package(module: str) -> str:
    """The top-level package of an import, or the project's package for horizon_bench.X."""
    parts = module.split(".")
    return parts[1] if parts[0] == "horizon_bench" and len(parts) > 1 else parts[0]


def _top_level_imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {_package(a.name) for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(_package(node.module))
    return names


def test_scenes_imports_no_other_project_package_and_only_the_named_third_party_ones():
    imported = set().union(*(_top_level_imports(p) for p in SCENES.rglob("*.py")))
    outside = imported - set(sys.stdlib_module_names) - {"__future__"}
    assert outside & PROJECT == {"core", "scenes"}
    assert outside - PROJECT == THIRD_PARTY
    doc = scenes.__doc__
    for name in ("numpy", "scipy", "pandas", "pydantic", "PyYAML", "tomli-w", "ahrs", "OpenCV"):
        assert name in doc
