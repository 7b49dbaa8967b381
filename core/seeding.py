"""Every random draw derives from the sequence seed through a named stream.

``rng(seed, "ahrs", "roll")`` always gives the same generator for the same seed and names, and
independent generators for different names; no global random state is touched.
"""

from __future__ import annotations

import zlib

import numpy as np


def _key(part: str | int) -> int:
    return part if isinstance(part, int) else zlib.crc32(str(part).encode("utf-8"))


def rng(seed: int, *stream: str | int) -> np.random.Generator:
    """A generator for the named stream of ``seed`` (names may be strings or non-negative ints)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=tuple(map(_key, stream)))))


def sub_seed(seed: int, *stream: str | int) -> int:
    """A 31-bit integer seed for the named stream (for tools that take an int, like a renderer)."""
    return int(np.random.SeedSequence(int(seed), spawn_key=tuple(map(_key, stream))).generate_state(1)[0] >> 1)
