"""The sweeps' figures: a grid's error against time per frame, a fixed-point sweep's error against
the design's bits, a hardware sweep's error against latency with LUTs as colour; PNG bytes.

The Pareto front's points are labelled in a column right of the axes (:func:`label_front`), the
same way in every kind's figure.
"""

from __future__ import annotations

from collections.abc import Callable

import horizon_bench.benchmark.plots  # noqa: F401  (Agg backend)
import matplotlib.pyplot as plt
import matplotlib.transforms as mtransforms
import numpy as np
import pandas as pd
from horizon_bench.benchmark.figures import png_bytes
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter


def label_front(ax, front: pd.DataFrame, x: str, y: str, text: Callable[[pd.Series], str], shrink: float) -> None:
    """Label the ``front``'s points (columns ``x`` and ``y``) in a column right of the axes, joined
    to them by leader lines; ``text(row)`` is a point's label, ``shrink`` (points) keeps a line off
    its marker.

    Points crowd along a front, so labels next to them overlap; in a column outside the axes they
    cannot. Along a front, error (``y``) falls as cost (``x``) rises, so giving the highest label to
    the point of highest error keeps any two leader lines from crossing.
    """
    f = front.sort_values([y, x], ascending=[False, True])
    n = len(f)
    for i, (_, r) in enumerate(f.iterrows()):
        y_text = 0.97 - 0.94 * i / (n - 1) if n > 1 else 0.5
        ax.annotate(text(r), (r[x], r[y]), xytext=(1.04, y_text), textcoords="axes fraction", ha="left",
                    va="center", fontsize=8, arrowprops={"arrowstyle": "-", "color": "C3", "lw": 0.6, "alpha": 0.6,
                                                         "shrinkB": shrink, "relpos": (0, 0.5)})  # fmt: skip


def shown(v) -> str:
    """A grid parameter's value for display: a number in its shortest form, anything else as it is."""
    return f"{v:g}" if isinstance(v, int | float) and not isinstance(v, bool) else str(v)


def plot_front(table: pd.DataFrame, name: str, keys: list[str], detector: str | None = None) -> bytes:
    """A grid sweep's error against time per frame for each AHRS tier, Pareto front joined and
    labelled with its points' parameters ``keys`` (PNG bytes)."""
    tiers = list(dict.fromkeys(table.ahrs))

    def label(r: pd.Series) -> str:
        return ", ".join(f"{k}={shown(r[k])}" for k in keys) + f": {r.error_deg:.2f} deg, {r.ms_per_frame:.2f} ms"

    height = 4.6 * len(tiers)
    fig, ax = plt.subplots(len(tiers), 1, figsize=(12, height), squeeze=False)
    # Room on the right for the column of labels.
    fig.subplots_adjust(left=0.07, right=0.56, top=1 - 0.9 / height, bottom=0.5 / height, hspace=0.35)
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for a, tier in zip(ax[:, 0], tiers, strict=True):
        t = table[table.ahrs == tier]
        front = t[t.pareto.astype(bool)]
        a.scatter(t.ms_per_frame, t.error_deg, s=18, color="0.6", label="grid point", zorder=2)
        f = front.sort_values("ms_per_frame")
        a.plot(f.ms_per_frame, f.error_deg, "o-", color="C3", ms=5, label="Pareto front", zorder=3)
        label_front(a, front, "ms_per_frame", "error_deg", label, 3)
        # Log axes: the grid spans a decade in error, and the front sits at its bottom.
        title = f"{detector}, AHRS {tier}" if detector else f"AHRS {tier}"
        a.set(xscale="log", yscale="log", xlabel="median time per frame (ms)",
              ylabel="mean of roll and pitch MAE (deg)", title=title)  # fmt: skip
        for axis in (a.xaxis, a.yaxis):
            axis.set_major_formatter(plain)
            axis.set_minor_formatter(plain)
        a.tick_params(which="minor", labelsize=7)
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"sweep {name}: what each extra candidate buys (front labelled; whole grid in the leaderboard)")
    return png_bytes(fig)


def plot_bits(table: pd.DataFrame, name: str, groups: dict[str, tuple[str, ...]]) -> bytes:
    """A fixed-point sweep's PNG: per panel (roll, pitch) each group's one-at-a-time curve through
    the base design, the float detector's MAE and its tolerance band, and the smallest
    configuration keeping it, labelled."""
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


def plot_hardware(table: pd.DataFrame, name: str) -> bytes:
    """A hardware sweep's PNG: mean of roll and pitch MAE (deg) against latency (ms per frame, log
    axis), each configuration coloured by its LUT count (grey: not synthesized), one marker per
    design; the Pareto front over error, latency and LUTs ringed and labelled in a column right of
    the axes."""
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

    def label(r: pd.Series) -> str:
        lut = "-" if not np.isfinite(float(r.LUT)) else f"{int(r.LUT):,}"
        return f"{r.config}: {r.error_deg:.2f} deg, {r.latency_ms:.3f} ms, {lut} LUT"

    label_front(ax, front, "latency_ms", "error_deg", label, 6)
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
