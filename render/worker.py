"""Render a chunk of a sequence with any registered renderer, in this process:

    python -m horizon_bench.render.worker JOB.json RESULTS.jsonl

``JOB.json`` is a :class:`render.protocol.Job` (renderer name, sequence, items, quality); for
every item the renderer (``render.base``) draws the true pose and ``render.frame_output`` writes
the image, the sky mask and optionally an EXR, each atomically, then one
:class:`render.protocol.ItemRecord` is appended to ``RESULTS.jsonl`` (flushed and fsynced). A
fresh process per chunk keeps a renderer's memory (bpy's grows) bounded over thousands of frames.
The worker dies with its parent, which holds the sequence's lock (``render.protocol``): it writes
no item once the parent is gone, and leaves when it dies, removing its job and results files and
its ``TMPDIR``.
"""

from __future__ import annotations

import math
import sys
import traceback
from pathlib import Path

import numpy as np
from horizon_bench.render.base import Pose, make_renderer
from horizon_bench.render.frame_output import write_frame
from horizon_bench.render.protocol import Job, RecordWriter, die_with_parent, leave, scratch_folder, while_parent_lives
from horizon_bench.scenes.attitude import world_down_in_camera, world_from_body
from horizon_bench.scenes.sequence import read_sequence
from horizon_bench.scenes.spec import parse_spec


def render_chunk(job: Job, results: str | Path) -> None:
    seq = read_sequence(job.seq, whole=False)  # a cluster task's copy holds only its chunk's rows (render.remote)
    spec = parse_spec(seq.meta["spec"])
    renderer = make_renderer(job.renderer, spec, job.quality, root=seq.root, threads=job.threads)
    frames = seq.frames.set_index(["frame", "camera"])
    earth = seq.earth()
    writer = RecordWriter(results)
    try:
        for k, name in job.items:
            row = frames.loc[(k, name)]
            camera = seq.calibration(name).camera
            mount = seq.true_mount(name)
            r_wb = world_from_body(*(math.radians(row[c]) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
            position = np.array([row["north_m"], row["east_m"], -row["altitude_m"]], float)
            view = renderer.view(camera)
            out = renderer.render(Pose(k, name, position, r_wb, mount), view)
            g_cam = world_down_in_camera(r_wb, mount.body_from_camera())
            dip = earth.dip_rad(float(row["altitude_m"]))
            with while_parent_lives():  # an orphan writes nothing: its parent's lock is gone
                record = write_frame(seq, spec, k, name, None if out.in_camera else view, out.rgb, out.sky,
                                     out.depth, g_cam, dip, job.exr)  # fmt: skip
                writer.write(record)
    finally:
        writer.close()


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m horizon_bench.render.worker JOB.json RESULTS.jsonl", file=sys.stderr)
        return 2
    die_with_parent(leave=(argv[0], argv[1], scratch_folder(argv[0])))  # what the parent named for it
    try:
        render_chunk(Job.read(argv[0]), argv[1])
    except Exception:
        traceback.print_exc()  # into the log, whose last lines the parent shows
        leave(1)
    leave(0)  # not through the interpreter's shutdown: see render.protocol.leave


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
