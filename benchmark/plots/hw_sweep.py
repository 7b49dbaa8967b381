"""The hardware sweep's figure: error against latency per frame, LUTs as colour, Pareto front labelled."""

from __future__ import annotations

import horizon_bench.benchmark.plots  # noqa: F401  (Agg backend)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from horizon_bench.benchmark.figures import png_bytes
from matplotlib.ticker import FuncFormatter


def plot_hardware(table: pd.DataFrame, name: str) -> bytes:
    """PNG: mean of roll and pitch MAE (deg) against latency (ms per frame, log axis), each configuration
    coloured by its LUT count (grey: not synthesized), one marker per design; the Pareto front over
    error, latency and LUTs ringed and labelled in a column right of the axes."""
    fig, ax = plt.subplots(figsize=(12, 5.2))
    fig.subplots_adjust(left=0.07, right=0.55, top=0.9, bottom=0.11)
    lut = table.LUT.to_numpy(float)
    finite = np.isfinite(lut)
    vmin, vmax = (np.nanmin(lut), np.nanmax(lut)) if finite.any() else (0.0, 1.0)
    markers = "osD^vP*X"
    sc = None
    for i, (design, t) in enumerate(table.groupby("design", sort=False)):
        m = markers[i % len(markers)]
        ok = np.isfinite(t.LUT.to_numpy(float))
        sc = ax.scatter(t.latency_ms[ok], t.error_deg[ok], c=t.LUT[ok], cmap="viridis", vmin=vmin, vmax=vmax, s=60,
                        marker=m, edgecolors="k", linewidths=0.4, zorder=3)  # fmt: skip
        ax.scatter([], [], marker=m, color="0.5", edgecolors="k", linewidths=0.4, label=f"design {design}")
        if (~ok).any():
            ax.scatter(t.latency_ms[~ok], t.error_deg[~ok], color="0.75", marker=m, s=60, zorder=2)
    front = table[table.pareto_front.astype(bool)]
    ax.scatter(front.latency_ms, front.error_deg, s=200, facecolors="none", edgecolors="C3", lw=1.4, zorder=4,
               label="Pareto front (error, latency, LUT)")  # fmt: skip
    f = front.sort_values(["error_deg", "latency_ms"], ascending=[False, True])
    n = len(f)
    for k, (_, r) in enumerate(f.iterrows()):
        y = 0.97 - 0.94 * k / (n - 1) if n > 1 else 0.5
        lut_txt = "-" if not np.isfinite(float(r.LUT)) else f"{int(r.LUT):,}"
        text = f"{r.config}: {r.error_deg:.2f} deg, {r.latency_ms:.3f} ms, {lut_txt} LUT"
        ax.annotate(text, (r.latency_ms, r.error_deg), xytext=(1.04, y), textcoords="axes fraction", ha="left",
                    va="center", fontsize=8, arrowprops={"arrowstyle": "-", "color": "C3", "lw": 0.6, "alpha": 0.6,
                                                         "shrinkB": 6, "relpos": (0, 0.5)})  # fmt: skip
    if sc is not None and finite.any():  # at the far right, beyond the labels
        fig.colorbar(sc, cax=fig.add_axes((0.93, 0.11, 0.012, 0.79))).set_label("LUT (Yosys xcup)")
    clocks = sorted(set(table.clock_mhz.round(1)))
    at = f"at {clocks[0]:g} MHz" if len(clocks) == 1 else f"at its clock, {clocks[0]:g}-{clocks[-1]:g} MHz"
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    ax.set(xscale="log", xlabel=f"latency per frame (ms; {table.strategy.iloc[0]} core {at})",
           ylabel="mean of roll and pitch MAE (deg)")  # fmt: skip
    ax.xaxis.set_major_formatter(plain)
    ax.xaxis.set_minor_formatter(plain)
    ax.tick_params(which="minor", labelsize=7)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"sweep {name}: accuracy, latency and LUTs of fixed-point formats x search sizes")
    return png_bytes(fig)
