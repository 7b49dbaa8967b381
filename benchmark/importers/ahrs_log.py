"""An AHRS log (CSV: a time column and yaw, pitch, roll) read and interpolated to frame times.

Column names are guessed from common spellings (``t``, ``time``, ``time_s``, ``timestamp``;
``yaw``/``heading``/``psi``, ``pitch``/``theta``, ``roll``/``phi``/``bank``, with or without a
``_deg``/``_rad`` suffix) and can be named explicitly. Angle units come from the names' suffixes,
else from the values (an angle beyond 2 pi must be in degrees); when neither tells, the reader
stops and asks for ``--ahrs-units``. Times are seconds unless the column ends in ``_ms``/``_us`` or
a unit is given. The attitude is interpolated on the rotation group (spherical linear
interpolation of ``R_wb``), so yaw wrapping through 180 deg and large banks interpolate correctly.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
from horizon_bench.benchmark.importers.common import ImportInputError, read_csv_table
from horizon_bench.scenes.attitude import euler_from_matrix, world_from_body
from pydantic import ConfigDict
from scipy.spatial.transform import Rotation, Slerp

GUESSES = {
    "time": ("t_s", "time_s", "t", "time", "timestamp", "timestamp_s", "sec", "seconds", "t_ms", "time_ms",
             "timestamp_ms", "t_us", "time_us", "timestamp_us"),
    "yaw": ("yaw_deg", "yaw_rad", "yaw", "heading_deg", "heading", "psi"),
    "pitch": ("pitch_deg", "pitch_rad", "pitch", "theta"),
    "roll": ("roll_deg", "roll_rad", "roll", "bank_deg", "bank", "phi"),
    "altitude": ("altitude_m", "alt_m", "altitude", "alt", "height_m"),
}  # fmt: skip
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}


@dataclass(frozen=True)
class AhrsColumns:
    """Which columns hold what, and the units; ``None`` means guess.

    The one definition of these options: the command line builds it from ``--ahrs-*`` and a flight
    TOML's ``[ahrs_columns]`` table is validated into it (pydantic checks the fields and, through
    the config below, refuses unknown keys).
    """

    __pydantic_config__ = ConfigDict(extra="forbid")

    time: str | None = None
    yaw: str | None = None
    pitch: str | None = None
    roll: str | None = None
    units: Literal["deg", "rad"] | None = None
    time_unit: Literal["s", "ms", "us"] | None = None


@dataclass(frozen=True)
class AhrsLog:
    """The log: times in seconds, attitude in radians, altitude in metres (NaN when absent)."""

    path: Path
    t_s: np.ndarray
    yaw_rad: np.ndarray
    pitch_rad: np.ndarray
    roll_rad: np.ndarray
    altitude_m: np.ndarray

    @functools.cached_property
    def _slerp(self) -> Slerp:
        return Slerp(self.t_s, Rotation.from_matrix(world_from_body(self.yaw_rad, self.pitch_rad, self.roll_rad)))

    def at(
        self, t_s: np.ndarray, names: list[str] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(yaw, pitch, roll) in degrees and altitude in metres at times ``t_s`` (seconds).

        Raises naming (from ``names``) the first time the log does not cover.
        """
        t = np.atleast_1d(np.asarray(t_s, float))
        outside = (t < self.t_s[0]) | (t > self.t_s[-1]) | ~np.isfinite(t)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            what = names[i] if names else f"time {i}"
            raise ImportInputError(
                f"{self.path}: the AHRS log covers {self.t_s[0]:.3f} to {self.t_s[-1]:.3f} s, but {what} is at"
                f" t = {t[i]:.3f} s; every frame time must lie inside the log (check --time-offset)"
            )
        r = self._slerp(t).as_matrix()
        yaw, pitch, roll = euler_from_matrix(r)
        alt = np.interp(t, self.t_s, self.altitude_m)
        return np.degrees(yaw), np.degrees(pitch), np.degrees(roll), alt


def _norm(name: str) -> str:
    return re.sub(r"[\s\[\]()]+", "_", str(name).strip().lower()).strip("_")


def _pick(columns: list[str], role: str, given: str | None, path: Path) -> str | None:
    if given is not None:
        if given not in columns:
            raise ImportInputError(
                f"{path}: --ahrs-{role} {given!r} is not a column of the log (columns: {', '.join(columns)})"
            )
        return given
    normalized = {_norm(c): c for c in columns}
    for guess in GUESSES[role]:
        if guess in normalized:
            return normalized[guess]
    if role == "altitude":
        return None
    raise ImportInputError(
        f"{path}: cannot tell which column holds {role} (columns: {', '.join(columns)});"
        f" name it with --ahrs-{role} COLUMN"
    )


def _units(names: list[str], values: np.ndarray, given: str | None, path: Path) -> str:
    if given is not None:
        if given not in ("deg", "rad"):
            raise ImportInputError(f"--ahrs-units {given!r} is not allowed: must be 'deg' or 'rad'")
        return given
    suffixes = {"deg" if "deg" in _norm(n) else "rad" if "rad" in _norm(n) else None for n in names}
    if len(suffixes) == 1 and None not in suffixes:
        return suffixes.pop()
    if np.nanmax(np.abs(values)) > 2.0 * math.pi * 1.01:
        return "deg"
    raise ImportInputError(
        f"{path}: cannot tell whether the angles ({', '.join(names)}) are degrees or radians (all lie within"
        " +-2 pi); give --ahrs-units deg or --ahrs-units rad"
    )


def read_ahrs_log(path: str | Path, columns: AhrsColumns = AhrsColumns()) -> AhrsLog:
    """Read and check an AHRS CSV log: times strictly increasing, angles finite, at least two rows."""
    p = Path(path)
    if not p.is_file():
        raise ImportInputError(f"{p}: no such AHRS log")
    table = read_csv_table(p, "AHRS log", sep=None)
    cols = [str(c) for c in table.columns]
    table.columns = cols
    names = {role: _pick(cols, role, getattr(columns, role, None), p) for role in ("time", "yaw", "pitch", "roll")}
    alt_col = _pick(cols, "altitude", None, p)
    data = {}
    for role, col in names.items():
        values = pd.to_numeric(table[col], errors="coerce").to_numpy(float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ImportInputError(
                f"{p}: column {col!r} ({role}) has a missing or non-numeric value on data row {int(bad[0]) + 1}"
            )
        data[role] = values
    if len(table) < 2:
        raise ImportInputError(f"{p}: the AHRS log needs at least two rows, has {len(table)}")
    unit = columns.time_unit
    if unit is None:
        n = _norm(names["time"])
        unit = "ms" if n.endswith("_ms") else "us" if n.endswith("_us") else "s"
    if unit not in TIME_UNITS:
        raise ImportInputError(f"--ahrs-time-unit {unit!r} is not allowed: must be one of s, ms, us")
    t = data["time"] * TIME_UNITS[unit]
    step = np.diff(t)
    if np.any(step <= 0):
        i = int(np.flatnonzero(step <= 0)[0])
        raise ImportInputError(
            f"{p}: the time column {names['time']!r} must increase strictly; data row {i + 2} ({t[i + 1]:g} s)"
            f" does not follow row {i + 1} ({t[i]:g} s)"
        )
    angles = np.stack([data["yaw"], data["pitch"], data["roll"]])
    deg = _units([names["yaw"], names["pitch"], names["roll"]], angles, columns.units, p) == "deg"
    rad = np.radians(angles) if deg else angles
    alt = pd.to_numeric(table[alt_col], errors="coerce").to_numpy(float) if alt_col else np.full(len(t), np.nan)
    return AhrsLog(p, t, rad[0], rad[1], rad[2], alt)
