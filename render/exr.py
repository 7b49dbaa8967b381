"""OpenEXR files: reading a renderer's multilayer output, writing the optional per-frame EXR."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from horizon_bench.core.files import replacing


def read_layers(path: str | Path) -> dict[str, np.ndarray]:
    """Every channel of every part of a (multi-part, multilayer) EXR file by its full name."""
    import OpenEXR

    out: dict[str, np.ndarray] = {}
    with OpenEXR.File(str(path), separate_channels=True) as f:
        for part in f.parts:
            for name, channel in part.channels.items():
                out[name] = np.array(channel.pixels)
    return out


def find_channel(layers: dict[str, np.ndarray], *suffixes: str) -> np.ndarray:
    """The first channel whose name ends with one of ``suffixes`` (renderers prefix layer names)."""
    for suffix in suffixes:
        for name, data in layers.items():
            if name.endswith(suffix):
                return data
    raise KeyError(f"no channel ending in {suffixes} among {sorted(layers)}")


def write_exr(path: str | Path, channels: dict[str, np.ndarray]) -> Path:
    """A single-part float32 EXR with the given channels, written atomically."""
    import OpenEXR

    target = Path(path)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    data = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in channels.items()}
    with replacing(target) as tmp, OpenEXR.File(header, data) as f:
        f.write(tmp)
    return target
