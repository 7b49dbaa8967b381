"""The flight plot of ``scene show``: ground track, altitude, and true against AHRS roll and pitch."""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import horizon_bench.benchmark.plots  # noqa: F401  (selects the Agg backend)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from horizon_bench.core.files import atomic_write_bytes
from horizon_bench.scenes.labels import make_labels
from horizon_bench.scenes.spec import SequenceSpec, first_camera, with_overrides

# The attitude does not depend on pixels: labels of one tiny camera are enough for the flight.
TINY = (32, 24)


@dataclass(frozen=True)
class Flight:
    """A spec's flight as ``scene show`` reports it: one camera's label rows, the AHRS prior's mean
    absolute roll and pitch error (degrees), and the plot's path."""

    frames: pd.DataFrame
    roll_mae_deg: float
    pitch_mae_deg: float
    plot: Path


def show_flight(spec: SequenceSpec, out: str | Path) -> Flight:
    """The flight of ``spec`` (labels of its first camera at 32x24 pixels) and its plot written to ``out``."""
    f = make_labels(with_overrides(first_camera(spec), resolution=TINY)).frames
    roll = float(np.abs(f.ahrs_roll_deg - f.roll_deg).mean())
    pitch = float(np.abs(f.ahrs_pitch_deg - f.pitch_deg).mean())
    return Flight(f, roll, pitch, plot_flight(f, f"{spec.name}: flight and AHRS", out))


def plot_flight(frames: pd.DataFrame, title: str, out: str | Path) -> Path:
    """Four panels from a frame table (one camera's rows are enough); writes a PNG atomically."""
    f = frames.drop_duplicates("frame").sort_values("frame")
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    ax[0, 0].plot(f.east_m, f.north_m, lw=1.2)
    ax[0, 0].plot(f.east_m.iloc[0], f.north_m.iloc[0], "o", label="start")
    ax[0, 0].set(xlabel="east (m)", ylabel="north (m)", title="ground track", aspect="equal")
    ax[0, 0].legend(loc="best")
    ax[0, 1].plot(f.t_s, f.altitude_m, lw=1.2)
    ax[0, 1].set(xlabel="time (s)", ylabel="altitude (m)", title="altitude")
    for a, name in ((ax[1, 0], "roll"), (ax[1, 1], "pitch")):
        a.plot(f.t_s, f[f"{name}_deg"], lw=1.2, label="true")
        a.plot(f.t_s, f[f"ahrs_{name}_deg"], lw=1.0, label="AHRS")
        a.set(xlabel="time (s)", ylabel=f"{name} (deg)", title=f"{name}: true and AHRS")
        a.legend(loc="best")
    for a in ax.flat:
        a.grid(alpha=0.3)
    fig.suptitle(title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return atomic_write_bytes(out, buf.getvalue())
