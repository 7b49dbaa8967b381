"""The sky of a sequence for Mitsuba: Blender's corrected world baked once, cached per spec.

The bake runs in its own process (``python -m horizon_bench.render.blender.envmap``), so bpy and Mitsuba never
share one; the file lands in ``SEQ/cache/`` under a hash of what the sky depends on and the
bake's settings, so every chunk and every resumed run reuses it (``SEQ/cache/`` is not part of the
sequence's contract: deleting it costs one bake).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render.blender.sky import SAMPLES, width_for
from horizon_bench.render.protocol import worker_env
from horizon_bench.scenes.spec import SequenceSpec


def sky_path(root: Path, spec: SequenceSpec) -> Path:
    """Where the baked sky of ``spec`` lives in the sequence at ``root``."""
    # What Blender's world depends on (the sky, the altitude it is seen from), so sequences of one
    # sky share a bake; extend this when the world reads more. Clouds are geometry, not the world
    # (render.clouds): their fields and the seed stay out of the key.
    sky = spec.sky.model_dump(mode="json", exclude={"cloud_cover", "cloud_kind", "cloud_base_m", "cloud_top_m"})
    world = {"sky": sky, "altitude_m": spec.flight.altitude_m}
    key = json.dumps({**world, "width": width_for(spec), "samples": SAMPLES}, sort_keys=True)
    return Path(root) / "cache" / f"sky-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"


def load_sky(root: Path, spec: SequenceSpec) -> dict[str, np.ndarray]:
    """The baked sky (``radiance``, ``path_radiance``), baking it first when it is missing."""
    path = sky_path(root, spec)
    if not path.is_file():
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
            json.dump(spec.resolved(), fh)
        try:
            # A worker of the dataset writer's protocol: it dies with this process (render.protocol).
            proc = subprocess.run([sys.executable, "-m", "horizon_bench.render.blender.envmap", fh.name, str(path)],
                                  capture_output=True, text=True, env=worker_env())  # fmt: skip
        finally:
            Path(fh.name).unlink(missing_ok=True)
        if proc.returncode != 0:
            tail = "\n".join(proc.stderr.strip().splitlines()[-6:])
            raise HorizonBenchError(f"baking the sky for Mitsuba with Blender failed:\n{tail}")
    with np.load(path) as data:
        return {k: data[k] for k in data.files}
