"""The auto-exposure's lag across frames, the same whatever the chunking, the workers or a resume.

With ``SensorSpec.exposure_lag_s`` > 0 a frame's EV depends on the EV of the camera's previous
frame (``render.exposure.lagged_ev``), but the chunks of a sequence render in separate processes,
in parallel, on any machine, and a run may be killed and resumed anywhere. So the workers do not
expose such a frame: they write its mask (and EXR) and stage its light in camera geometry
(``render.frame_output``: one file per item in ``SEQ/.work/linear/``, lossless), and the dataset
writer, which sees every item as it arrives (from local workers and from Dask's), exposes the
frames of each camera here strictly in frame order: noise, tone curve, Bayer, encoder, the PNG,
the picture check and the record are ``render.frame_output``'s, as for every other frame. The
previous EV is the one this run developed, or the one recorded in frames.parquet
(``exposure_ev``) for a frame that an earlier run finished; a staged file goes once its developed
item is journalled, and a run killed in between finds it and develops it without rendering it
again. Why not have each worker replay the meters of the frames before its chunk: that would
render every earlier frame again (a lag's memory reaches back to the first frame); the staged
light costs only disk, for the items that wait on a frame still being rendered.
The cost: the camera's work on those frames runs in one process, the writer's.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.chunk import STAGED_DIR
from horizon_bench.render.exposure import lagged_ev
from horizon_bench.render.frame_output import develop_staged, read_staged, staged_path
from horizon_bench.render.protocol import ItemRecord
from horizon_bench.scenes.sequence import Sequence
from horizon_bench.scenes.spec import SequenceSpec

Item = tuple[int, str]


class LaggedDevelopment:
    """Exposes the staged items of a sequence in each camera's frame order, as they arrive."""

    def __init__(self, seq: Sequence, spec: SequenceSpec, todo: list[Item]) -> None:
        self.seq, self.spec = seq, spec
        self.todo = set(todo)
        self.previous: dict[Item, tuple[Item, float]] = {}  # item -> (the camera's frame before it, dt in s)
        self.ev: dict[Item, float] = {}  # the EV of every item exposed so far, in this run or recorded
        frames = seq.frames.sort_values(["camera", "frame"])
        recorded = frames["exposure_ev"] if "exposure_ev" in frames else None
        last: dict[str, tuple[Item, float]] = {}
        for i, row in enumerate(frames.itertuples(index=False)):
            item = (int(row.frame), str(row.camera))
            if item[1] in last:
                before, t_before = last[item[1]]
                self.previous[item] = (before, float(row.t_s) - t_before)
            last[item[1]] = (item, float(row.t_s))
            if recorded is not None and item not in self.todo:
                value = float(recorded.iloc[i])
                if math.isfinite(value):
                    self.ev[item] = value
        self.waiting: dict[Item, ItemRecord] = {}
        self.developed: dict[Item, Path] = {}  # staged files whose items wait to be journalled

    def resume(self) -> list[Item]:
        """The items of ``todo`` a killed run staged already (they are developed, not rendered);
        staged files of items that need none (developed since, or not pending) are removed."""
        found = []
        for path in sorted((self.seq.root / STAGED_DIR).glob("*/*.npz")):
            try:
                record = read_staged(path)
            except (OSError, ValueError, KeyError, TypeError):  # not a staged file of this version
                path.unlink(missing_ok=True)
                continue
            item = (record.frame, record.camera)
            if item in self.todo and path == self.seq.root / staged_path(*item):
                self.waiting[item] = record
                found.append(item)
            else:
                path.unlink(missing_ok=True)
        return found

    def take(self, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Result rows as they arrive to the rows to journal: an exposed item's row as it is, and
        every staged item whose previous frame's EV is now known, developed (maybe none)."""
        out = []
        for r in rows:
            item = (int(r["frame"]), str(r["camera"]))
            if "linear" in r:
                self.waiting[item] = read_staged(self.seq.root / str(r["linear"]))
                continue
            if r.get("exposure_ev") is not None:
                self.ev[item] = float(r["exposure_ev"])
            out.append(r)
        return out + self._develop_ready()

    def _develop_ready(self) -> list[dict[str, Any]]:
        out, sensor = [], self.spec.rig.sensor
        for item in sorted(self.waiting):  # frame order: a chain of waiting frames goes in one pass
            before = self.previous.get(item)
            if before is not None and before[0] not in self.ev:
                continue
            staged = self.waiting.pop(item)
            ev0, dt = (None, 0.0) if before is None else (self.ev[before[0]], before[1])
            done = develop_staged(self.seq, self.spec, staged, lambda m, e=ev0, d=dt: lagged_ev(e, m, d, sensor))
            self.ev[item] = float(done.exposure_ev)
            self.developed[item] = self.seq.root / str(staged.linear)
            out.append(done.to_result())
        return out

    def journalled(self, rows: list[dict[str, Any]]) -> None:
        """Remove the staged files of ``rows``, now in the journal."""
        for r in rows:
            path = self.developed.pop((int(r["frame"]), str(r["camera"])), None)
            if path is not None:
                path.unlink(missing_ok=True)

    def check_done(self) -> None:
        """Raise if a staged item could not be exposed: its previous frame's EV is nowhere."""
        if self.waiting:
            frame, camera = min(self.waiting)
            before = self.previous[(frame, camera)][0]
            raise HorizonBenchError(
                f"{self.seq.root}: frame {frame} of camera {camera} waits for the exposure of frame {before[0]},"
                f" which is not recorded (exposure_ev); pass --restart to render the sequence afresh"
            )
