"""What the search gains over its AHRS prior, shown as the paper shows it: the roll and pitch
error distributions before and after the search (its Figures 17 and 18, with its averages), the
errors per segment of the flight plan (straight, turn, s-turn, climb), and how often the
fixed-point datapath picks the floating-point search's candidate."""

from __future__ import annotations

import math

import horizon_bench.benchmark.plots  # noqa: F401  (Agg backend)
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from horizon_bench.benchmark.figures import png_bytes
from horizon_bench.benchmark.fxp_compare import Agreement, compare_sequence
from horizon_bench.scenes.flight import segment_at
from horizon_bench.scenes.sequence import Sequence
from horizon_bench.scenes.spec import parse_spec

PRIOR, SEARCH, FIXED = "ahrs-only", "gradient-sampling", "gradient-sampling-fxp"
# The paper's averages on its real flight (Figures 17 and 18): AHRS-only, then after the search.
PAPER_MEAN_DEG = {"roll": (4.01, 1.73), "pitch": (6.75, 1.08)}
SPAN_DEG = 15.0  # the histograms' range either side of zero; errors beyond it are piled at its ends


def _shown(s: pd.DataFrame) -> pd.Series:
    """Rows that count in the errors: the true horizon visible, a line given, the picture showing it."""
    return s.visible.astype(bool) & s.valid.astype(bool) & (s.seen.astype(bool) if "seen" in s else True)


def before_after_figure(scores: dict[str, pd.DataFrame], title: str) -> bytes | None:
    """Histograms of the signed roll and pitch errors (deg) of the AHRS prior and of the search,
    each with its mean absolute error and the paper's beside it (PNG bytes); None without both."""
    if PRIOR not in scores or SEARCH not in scores:
        return None
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.0), constrained_layout=True)
    bins = np.linspace(-SPAN_DEG, SPAN_DEG, 61)
    for a, axis in zip(ax, ("roll", "pitch"), strict=True):
        for name, paper, colour in ((PRIOR, PAPER_MEAN_DEG[axis][0], "tab:red"),
                                    (SEARCH, PAPER_MEAN_DEG[axis][1], "tab:blue")):  # fmt: skip
            s = scores[name]
            e = s[_shown(s)][f"{axis}_err_deg"].to_numpy(float)
            if e.size:
                label = f"{name}: {np.abs(e).mean():.2f} (paper {paper:.2f})"
                a.hist(np.clip(e, -SPAN_DEG, SPAN_DEG), bins=bins, color=colour, alpha=0.45, label=label)
        a.set(xlabel=f"{axis} error (deg), detected minus true", ylabel="frame-camera pairs")
        a.legend(fontsize=8, title="mean absolute error, deg", title_fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle(title)
    return png_bytes(fig)


def segment_errors(seq: Sequence, scores: dict[str, pd.DataFrame]) -> pd.DataFrame | None:
    """Roll and pitch mean absolute errors (deg) per kind of flight segment and detector, in the
    plan's order, with the frame-camera pairs of each; None for a sequence without a flight plan
    or one that flies a single kind of segment."""
    spec = seq.meta.get("spec")
    if not isinstance(spec, dict) or spec.get("imported") or not scores:  # an imported flight has no plan
        return None
    flight = parse_spec(spec).flight
    kinds = pd.Series(segment_at(flight, seq.frames.t_s.to_numpy(float)), index=seq.frames.index)
    kind_of = dict(zip(zip(seq.frames.frame, seq.frames.camera, strict=True), kinds, strict=True))
    flown = [k for k in dict.fromkeys(s.kind for s in flight.segments) if (kinds == k).any()]
    if len(flown) < 2:  # a sequence that flies one kind of segment has its errors in the table above
        return None
    rows = []
    for kind in flown:
        row: dict = {"segment": kind, "pairs": int((kinds == kind).sum())}
        for name, s in scores.items():
            mine = np.array([kind_of.get((f, c)) == kind for f, c in zip(s.frame, s.camera, strict=True)], bool)
            shown = s[_shown(s).to_numpy(bool) & mine]
            row[f"{name} roll"] = float(np.abs(shown.roll_err_deg).mean()) if len(shown) else math.nan
            row[f"{name} pitch"] = float(np.abs(shown.pitch_err_deg).mean()) if len(shown) else math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _deg(v: float) -> str:
    return "-" if math.isnan(v) else f"{v:.2f}"


def segment_markdown(table: pd.DataFrame, detectors: list[str]) -> str:
    """The per-segment table as Markdown: one row per detector, roll / pitch per segment."""
    segments = list(table.segment)
    head = "| detector | " + " | ".join(f"{k} ({n} pairs)" for k, n in zip(segments, table.pairs, strict=True)) + " |"
    lines = [head, "|---|" + "---|" * len(segments)]
    for name in detectors:
        cells = [" / ".join(_deg(r[f"{name} {a}"]) for a in ("roll", "pitch")) for _, r in table.iterrows()]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def agreement_sentence(a: Agreement) -> str:
    """The agreement in one Markdown sentence."""
    return (f"Fixed point against floating point (`{FIXED}` against `{SEARCH}`, the same images and priors): the"
            f" same candidate in {a.same} of {a.pairs} frame-camera pairs ({a.same_pct:.2f} %), a neighbouring one"
            f" (one step in rotation and shift at most) in {a.neighbour}, another in {a.other}, validity differing"
            f" in {a.validity}; pairs where the datapath counted an overflow: {a.overflow_frames}.")  # fmt: skip


def fixed_point_note(seq: Sequence, detectors: dict[str, tuple[str, dict]]) -> str | None:
    """The agreement sentence for a sequence whose suite runs both the floating-point search and
    its fixed-point datapath under their own labels (``detectors``: label -> (registered name,
    params)), else None. Each runs with its own parameters, over every image again."""
    if detectors.get(SEARCH, ("",))[0] != SEARCH or detectors.get(FIXED, ("",))[0] != FIXED:
        return None
    fixed = dict(detectors[FIXED][1])
    formats = fixed.pop("formats", "default")
    return agreement_sentence(compare_sequence(seq.root, formats, dict(detectors[SEARCH][1]), fixed))


Gain = tuple[list[str], bytes | None, str | None, str | None]


def gain_markdown(
    seq: Sequence, key: str, scores: dict[str, pd.DataFrame], detectors: dict[str, tuple[str, dict]]
) -> Gain:
    """The leaderboard's lines for one sequence (Markdown), the before-and-after figure (PNG, or
    None), the per-segment table (Markdown, or None) and the fixed-point sentence (or None)."""
    png = before_after_figure(scores, f"{key}: the AHRS prior and the search (as the paper's Figures 17 and 18)")
    table = segment_errors(seq, scores)
    segments = None if table is None else segment_markdown(table, list(scores))
    fixed = fixed_point_note(seq, detectors)
    md: list[str] = []
    if png is not None:
        md += [f"![before and after the search](figures/{key}-search-gain.png)", "", GAIN_CAPTION, ""]
    if segments is not None:
        md += [SEGMENTS_NOTE, "", segments, ""]
    if fixed is not None:
        md += [fixed, ""]
    return md, png, segments, fixed


GAIN_CAPTION = (f"The signed roll and pitch errors of `{PRIOR}` (the AHRS prior's horizon) and of `{SEARCH}` (the"
                " search started on it) over the frames where the true horizon is visible and the picture shows it;"
                f" the legend gives each mean absolute error beside the paper's on its real flight; errors beyond"
                f" +-{SPAN_DEG:.0f} deg are piled at the ends.")  # fmt: skip
SEGMENTS_NOTE = ("Mean absolute roll / pitch errors (deg) per kind of segment of the flight plan (the segment flown"
                 " at each frame's time, its first seconds blending in from the one before), over the segment's"
                 " frame-camera pairs where the true horizon is visible, the picture shows it and the detector"
                 " gave a line; the heading counts all of the segment's pairs.")  # fmt: skip
