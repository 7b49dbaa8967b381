"""The folders install under one collision-safe name: every import of the project's own code goes
through ``horizon_bench.``, so a user's own ``scenes`` or ``render`` package cannot shadow it."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("core", "scenes", "render", "detector", "benchmark")


def _sources():
    for top in (*FOLDERS, "tests"):
        yield from (ROOT / top).rglob("*.py")


def test_no_module_imports_a_folder_by_its_bare_name():
    bare = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            bare += [f"{path.relative_to(ROOT)}:{node.lineno} {n}" for n in names if n.split(".")[0] in FOLDERS]
    assert bare == []


def test_a_users_own_scenes_package_does_not_shadow_the_project(tmp_path):
    # A package called `scenes` (and one called `render`) first on the path, as in a user's project.
    for name in ("scenes", "render"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text("raise ImportError('the wrong package')\n")
    code = (
        "from horizon_bench.scenes.camera import Camera\n"
        "from horizon_bench.render.base import REGISTRY\n"
        "print(Camera.from_fov(64, 48, 60.0).fx, sorted(REGISTRY))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"})  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    fx, renderers = proc.stdout.split(" ", 1)
    assert abs(float(fx) - 32.0 / 0.5773502691896257) < 1e-9
    assert "blender" in renderers and "analytic" in renderers
