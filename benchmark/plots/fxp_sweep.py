"""The fixed-point sweep's figure: roll and pitch error against the design's total bits."""

from __future__ import annotations

import horizon_bench.benchmark.plots  # noqa: F401  (Agg backend)
import matplotlib.pyplot as plt
import matplotlib.transforms as mtransforms
import numpy as np
import pandas as pd
from horizon_bench.benchmark.figures import png_bytes
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter


def plot_sweep(table: pd.DataFrame, name: str, groups: dict[str, tuple[str, ...]]) -> bytes:
    """PNG: per panel (roll, pitch) each group's one-at-a-time curve through the base design, the
    float detector's MAE and its tolerance band, and the smallest configuration keeping it, labelled."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharex=True)
    base = table[table.varied == "base"].iloc[0]
    keep = table[table.keeps_float.astype(bool)].sort_values(["total_bits", "roll_mae_deg"])
    best = keep.iloc[0] if len(keep) else None
    tol = float(table.tolerance_deg.iloc[0])
    for ax, key, title in zip(axes, ("roll", "pitch"), ("roll", "pitch"), strict=True):
        col, ref = f"{key}_mae_deg", float(table[f"float_{key}_mae_deg"].iloc[0])
        for i, g in enumerate(groups):
            t = pd.concat([table[table.varied == g], table[table.varied == "base"]]).sort_values("total_bits")
            if len(t) > 1:
                ax.plot(t.total_bits, t[col], "o-", ms=4, color=f"C{i}", label=f"{g} ({', '.join(groups[g])})")
        other = table[table.varied.isin(["grid", "combined"])]
        if len(other):
            ax.scatter(other.total_bits, other[col], s=22, color="0.45", marker="s", zorder=3, label="combinations")
        ax.axhline(ref, color="k", lw=1, label="float detector")
        ax.axhspan(ref, ref + tol, color="0.85", zorder=0, label=f"float + {tol:g} deg")
        ax.scatter([base.total_bits], [base[col]], s=70, facecolors="none", edgecolors="k", zorder=4, label="base")
        finite = table[col].to_numpy(float)
        finite = finite[np.isfinite(finite) & (finite > 0)]
        if finite.size and finite.max() / max(finite.min(), 1e-9) > 20:
            ax.set_yscale("log")  # a starved accumulator is degrees off; the rest hug the float line
            ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(NullFormatter())
        missing = table[~np.isfinite(table[col].to_numpy(float))]
        if len(missing):  # no valid frame at all: no error to plot, so mark the design at the top edge
            top = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
            ax.scatter(missing.total_bits, np.full(len(missing), 0.97), marker="x", s=40, color="C3", transform=top,
                       clip_on=False, label="no valid frame")  # fmt: skip
        if best is not None:
            ax.scatter([best.total_bits], [best[col]], s=160, marker="*", color="C3", zorder=5,
                       label="smallest keeping float")  # fmt: skip
            # One label per panel, in a corner, with an arrow: it never sits on the points or the legend.
            words = "\n".join(f"{g} {int(best[g])}" for g in groups)
            ax.annotate(f"smallest keeping float:\n{int(best.total_bits)} bits\n{words}",
                        (best.total_bits, best[col]), xytext=(0.03, 0.97), textcoords="axes fraction", va="top",
                        fontsize=8, bbox={"boxstyle": "round", "fc": "white", "ec": "0.6"},
                        arrowprops={"arrowstyle": "->", "color": "C3"})  # fmt: skip
        ax.set(xlabel="total bits (sum of all signals' word lengths)", ylabel=f"{title} MAE (deg)",
               title=f"{title} error")  # fmt: skip
        ax.grid(alpha=0.3, which="both")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"sweep {name}: what each bit of the {base.formats} design costs (base {int(base.total_bits)} bits)")
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    return png_bytes(fig)
