"""Writing results into folders that several commands share (``results/``, ``results/sweeps/``).

A command makes all its files first and then publishes them together, under the folder's lock
(``core.locking.output_lock``): two commands publishing into one folder take turns, and the
temporary of a write that was killed half way is deleted by the next publisher of that file.
The files are replaced one after another, each in one rename (a reader never sees half a file);
their folders are made before the first, so a folder that cannot be made leaves every file as
it was.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pandas as pd
from horizon_bench.core.files import FileWriteError, atomic_write_bytes, require_output_folder
from horizon_bench.core.locking import output_lock


def publish(out_dir: Path, files: Mapping[str, bytes], what: str = "horizon-bench") -> list[Path]:
    """Write ``files`` (path relative to ``out_dir`` -> bytes) into ``out_dir``; returns their paths.
    An ``out_dir`` that is a plain file is refused (:func:`core.files.require_output_folder`); a
    command should make that check before its work too."""
    out_dir = require_output_folder(out_dir, "--out")
    with output_lock(out_dir, files, what):
        for folder in sorted({(out_dir / name).parent for name in files}):
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise FileWriteError(f"{folder}: cannot be made ({exc.strerror or exc})") from None
        return [atomic_write_bytes(out_dir / name, data) for name, data in files.items()]


def publish_table(out_dir: Path, name: str, table: pd.DataFrame, png: bytes) -> Path:
    """A sweep's ``NAME.csv`` (6 significant digits) and its plot ``NAME.png``; returns the CSV's path."""
    csv = table.to_csv(index=False, float_format="%.6g").encode("utf-8")
    return publish(out_dir, {f"{name}.csv": csv, f"{name}.png": png}, f"sweep {name}")[0]
