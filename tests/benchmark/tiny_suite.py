"""A tiny suite for the leaderboard's tests: one small paper-plains sequence under the paper-like
AHRS, written to a fresh folder and loaded, and its sequence made of analytic images (no renderer)."""

from __future__ import annotations

from pathlib import Path

import pytest
from horizon_bench.benchmark.suite import SequenceEntry, Suite, load_suite, sequence_dir
from horizon_bench.scenes.spec import parse_resolution

from tests.conftest import write_analytic_sequence


def suite_toml(name: str, description: str, frames: int, resolution: str, detectors: list[dict[str, str]]) -> str:
    """The suite file's text: one ``paper-plains`` sequence of ``frames`` frames at ``resolution``
    (``"WxH"``) under the ``paper-like`` AHRS, and ``detectors`` (each a ``[[detectors]]`` table)."""
    lines = [f'name = "{name}"', f'description = "{description}"', "[[sequences]]", 'preset = "paper-plains"',
             f"frames = {frames}", f'resolution = "{resolution}"', 'ahrs = "paper-like"']  # fmt: skip
    for d in detectors:
        lines += ["[[detectors]]", *(f'{k} = "{v}"' for k, v in d.items())]
    return "\n".join(lines) + "\n"


def tiny_suite(tmp_path_factory: pytest.TempPathFactory, name: str, text: str) -> tuple[Path, Path, Suite, str]:
    """A fresh folder named after ``name`` with the suite file ``name.toml`` (``text``) in it: the
    folder, the file, the loaded suite and the file's SHA-256."""
    tmp = tmp_path_factory.mktemp(name)
    suite_file = tmp / f"{name}.toml"
    suite_file.write_text(text)
    suite, sha = load_suite(suite_file)
    return tmp, suite_file, suite, sha


def analytic_suite_sequence(data: Path, entry: SequenceEntry) -> Path:
    """The sequence of the suite's ``entry`` under ``data``, made of analytic images and exact
    labels of its preset, frames and resolution."""
    return write_analytic_sequence(sequence_dir(data, entry), entry.preset, entry.frames,
                                   parse_resolution(entry.resolution))  # fmt: skip
