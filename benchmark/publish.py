"""Writing results into folders that several commands share (``results/``, ``results/sweeps/``).

Each file is replaced atomically, and all of one command's files are written under the folder's
lock (``scenes.locking.output_lock``): two commands publishing at once take turns, and the
temporaries of a write that was killed half way are deleted by the next publisher of that file.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pandas as pd
from horizon_bench.scenes.files import atomic_write_bytes
from horizon_bench.scenes.locking import output_lock


def publish(out_dir: Path, files: Mapping[str, bytes], what: str = "horizon-bench") -> list[Path]:
    """Write ``files`` (path relative to ``out_dir`` -> bytes) into ``out_dir``; returns their paths."""
    out_dir = Path(out_dir)
    with output_lock(out_dir, files, what):
        return [atomic_write_bytes(out_dir / name, data) for name, data in files.items()]


def publish_table(out_dir: Path, name: str, table: pd.DataFrame, png: bytes) -> Path:
    """A sweep's ``NAME.csv`` (6 significant digits) and its plot ``NAME.png``; returns the CSV's path."""
    csv = table.to_csv(index=False, float_format="%.6g").encode("utf-8")
    return publish(out_dir, {f"{name}.csv": csv, f"{name}.png": png}, f"sweep {name}")[0]
