"""The protocol between the dataset writer (parent) and a renderer's worker process.

The parent writes a job file (:class:`Job`, JSON) and names a results file; the worker appends
one JSON line per finished item (:class:`ItemRecord`), each flushed and fsynced before the next
item starts, so a killed worker leaves only whole records behind (a torn last line is ignored).
Both carry ``version``; a record of another version is refused. The worker's stdout and stderr
(the renderer's console chatter) go to a log file, never into this channel.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from horizon_bench.scenes.errors import HorizonBenchError

VERSION = 1


@dataclass(frozen=True)
class Job:
    """What one worker process renders: which renderer, which sequence, which items, how."""

    renderer: str
    seq: str
    items: list[tuple[int, str]]
    quality: dict[str, Any] = field(default_factory=dict)
    exr: bool = False
    threads: int = 0
    version: int = VERSION

    def write(self, path: Path) -> None:
        d = asdict(self)
        d["items"] = [{"frame": int(f), "camera": str(c)} for f, c in self.items]
        path.write_text(json.dumps(d), encoding="utf-8")

    @classmethod
    def read(cls, path: str | Path) -> Job:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
        if d.get("version") != VERSION:
            raise HorizonBenchError(f"{path}: job version {d.get('version')!r}, this worker reads {VERSION}")
        d["items"] = [(int(i["frame"]), str(i["camera"])) for i in d["items"]]
        return cls(**d)


@dataclass(frozen=True)
class ItemRecord:
    """One finished item: its files (relative to the sequence), their checksums and the truth
    measured on the picture (sky fraction of the renderer's mask, ``render.visibility``'s row)."""

    frame: int
    camera: str
    image: str
    mask: str
    image_sha256: str
    mask_sha256: str
    sky_fraction: float
    visibility: dict[str, Any]
    exr: str | None = None
    version: int = VERSION

    def to_result(self) -> dict[str, Any]:
        """The flat row the frame table records."""
        out = {k: getattr(self, k) for k in ("frame", "camera", "image", "mask", "image_sha256", "mask_sha256",
                                             "sky_fraction")}  # fmt: skip
        if self.exr is not None:
            out["exr"] = self.exr
        return {**out, **self.visibility}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ItemRecord:
        if d.get("version") != VERSION:
            raise HorizonBenchError(f"a worker record of version {d.get('version')!r}; this version reads {VERSION}")
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise HorizonBenchError(f"a worker record with unknown field(s) {', '.join(sorted(unknown))}")
        return cls(**d)


class RecordWriter:
    """Appends records to the results file, each one flushed and fsynced."""

    def __init__(self, path: str | Path) -> None:
        self._fh = open(path, "a", encoding="utf-8")  # held for the worker's life

    def write(self, record: ItemRecord) -> None:
        self._fh.write(json.dumps(asdict(record), allow_nan=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


class RecordReader:
    """Reads whole records from a results file as the worker appends them."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._pos = 0
        self._partial = ""

    def read_new(self) -> list[ItemRecord]:
        """Records completed since the last call (a line without its newline waits for the next)."""
        if not self.path.exists():
            return []
        with open(self.path, encoding="utf-8") as fh:
            fh.seek(self._pos)
            data = fh.read()
            self._pos = fh.tell()
        text = self._partial + data
        lines = text.split("\n")
        self._partial = lines.pop()
        return [ItemRecord.from_dict(json.loads(line)) for line in lines if line.strip()]
