"""Determinism guards: no global random state or wall-clock time in the project's code, and the
same spec and seed build byte-identical sequence files."""

from __future__ import annotations

import ast
import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "scenes", "render", "detector", "benchmark")

# numpy.random names that take their state from an explicit seed (a SeedSequence or an int).
SEEDED_NUMPY_RANDOM = {"default_rng", "Generator", "SeedSequence", "PCG64"}
# Called without an argument these draw fresh entropy from the operating system.
NEED_A_SEED = {"default_rng", "SeedSequence", "PCG64"}
WALL_CLOCK = {
    "time.time", "time.time_ns", "time.localtime", "time.gmtime", "time.ctime",
    "datetime.now", "datetime.utcnow", "datetime.today", "date.today",
    "datetime.datetime.now", "datetime.datetime.utcnow", "datetime.datetime.today", "datetime.date.today",
}  # fmt: skip
# Legitimate uses, as {(path relative to the repository, dotted call): reason}. None today: runtimes
# are measured with time.perf_counter (a duration, never written as a date), which is allowed.
EXCEPTIONS: dict[tuple[str, str], str] = {}


def _dotted(node: ast.AST) -> str | None:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return None


def violations(source: str, where: str = "<source>") -> list[tuple[str, int, str]]:
    """(where, line, what) for each use of global random state or of the wall clock."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "random" or alias.name.startswith("random."):
                    found.append((where, node.lineno, "import random"))
        elif isinstance(node, ast.ImportFrom):
            if node.module == "random":
                found.append((where, node.lineno, "from random import"))
            elif node.module == "numpy.random":
                found += [
                    (where, node.lineno, f"from numpy.random import {a.name}")
                    for a in node.names
                    if a.name not in SEEDED_NUMPY_RANDOM
                ]
        elif isinstance(node, ast.Call):
            name = _dotted(node.func)
            if name is None:
                continue
            for prefix in ("np.random.", "numpy.random."):
                if name.startswith(prefix):
                    fn = name.removeprefix(prefix)
                    if fn not in SEEDED_NUMPY_RANDOM:
                        found.append((where, node.lineno, f"{name}() uses numpy's global random state"))
                    elif fn in NEED_A_SEED and not node.args and not node.keywords:
                        found.append((where, node.lineno, f"{name}() without a seed draws OS entropy"))
            if name.startswith("random."):
                found.append((where, node.lineno, f"{name}() uses Python's global random state"))
            if name in WALL_CLOCK:
                found.append((where, node.lineno, f"{name}() reads the wall clock"))
    return found


def _project_sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def test_the_scan_finds_what_it_bans():
    bad = """
import random
from random import choice
from numpy.random import rand
import numpy as np
import time, datetime
from datetime import date
np.random.seed(1)
x = np.random.uniform(0, 1)
g = np.random.default_rng()
random.seed(3)
t = time.time()
now = datetime.datetime.now()
today = date.today()
"""
    found = [what for _, _, what in violations(bad)]
    assert len(found) == 10, found
    good = """
import time
import numpy as np
g = np.random.default_rng(7)
h = np.random.Generator(np.random.PCG64(np.random.SeedSequence(3, spawn_key=(1,))))
t0 = time.perf_counter()
"""
    assert violations(good) == []


def test_no_global_random_state_or_wall_clock_in_the_project():
    sources = _project_sources()
    assert {p.relative_to(ROOT).parts[0] for p in sources} == set(PACKAGES)
    found = []
    for path in sources:
        rel = path.relative_to(ROOT).as_posix()
        found += [v for v in violations(path.read_text(encoding="utf-8"), rel) if (rel, v[2]) not in EXCEPTIONS]
    assert found == [], "\n".join(f"{w}:{line}: {what}" for w, line, what in found)


# A spec that reaches the seeded parts: flight with turbulence, the filter-in-the-loop AHRS (IMU
# noise), a tier's misalignment, two cameras with distortion, a spherical earth. Its IMU runs at
# the lowest rate a spec allows (the EKF is a Python loop over the samples; the frame rate divides it).
SPEC = """
name = "determinism"
seed = 4242
frames = 6
frame_rate_hz = 10.0
[world]
earth = "spherical"
[[rig.cameras]]
name = "cam0"
width = 64
height = 48
hfov_deg = 60.0
k1 = -0.08
k2 = 0.02
mount = { yaw_deg = -27.5 }
[[rig.cameras]]
name = "cam1"
width = 64
height = 48
hfov_deg = 60.0
k1 = -0.08
k2 = 0.02
mount = { yaw_deg = 27.5 }
[flight]
imu_rate_hz = 100.0
segments = [{ kind = "s-turn", duration_s = 20.0, bank_deg = 20.0, period_s = 8.0 }]
[ahrs]
tier = "typical"
model = "filter"
"""


# Not data: the lock a running command holds (it names that process's pid).
NOT_DATA = {".lock"}


def _digests(root: Path) -> dict[str, str]:
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name not in NOT_DATA
    }


@pytest.mark.parametrize("spec", [pytest.param("file", marks=pytest.mark.slow), "paper-plains"])
def test_labels_only_sequence_builds_byte_identical_twice(tmp_path, spec):
    if spec == "file":
        source = tmp_path / "spec.toml"
        source.write_text(SPEC)
        spec = str(source)
    outs = []
    for k, hash_seed in enumerate(("1", "2")):  # separate processes, different str hashing
        out = tmp_path / f"build{k}"
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        args = [
            sys.executable,
            "-m",
            "horizon_bench.benchmark.cli",
            "generate",
            spec,
            "--labels-only",
            "--out",
            str(out),
        ]
        args += ["--frames", "6", "--resolution", "64x48"]
        proc = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        outs.append(_digests(out))
    assert set(outs[0]) == {"sequence.json", "frames.parquet"}
    assert outs[0] == outs[1]
