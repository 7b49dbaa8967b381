"""The leaderboard as one self-contained HTML page: contents, the paper's headline as a table with
its notes, a section per sequence (the pictures' appearance, table, error distributions, a frame),
the public benchmark's metrics (with horizon / no horizon and reliability) and the sweeps.

Everything is inline (stylesheet, a small sorting script, figures as data: URLs), so the page
works offline and from any folder. The data and their Markdown come from
``benchmark.leaderboard``; this module only lays them out.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import pandas as pd

# A cell is its text, or its text and the value it sorts by (a number where the text is formatted).
Cell = str | tuple[str, float | str]


@dataclass(frozen=True)
class SequenceSection:
    key: str  # the sequence's key: the section's title and, made safe, its id
    about: str  # Markdown: preset, seed and AHRS tier
    check: str | None  # Markdown: the picture check, if the sequence has one
    table: pd.DataFrame  # one row per detector, as collected for the leaderboard
    errors_png: bytes
    errors_caption: str  # Markdown
    frame_png: bytes
    frame_caption: str  # Markdown
    appearance: str | None = None  # Markdown table: the pictures' appearance medians, if it has pictures
    appearance_note: str = ""  # Markdown: what that table is
    gain_png: bytes | None = None  # the prior's and the search's errors (benchmark.search_gain)
    gain_caption: str = ""  # Markdown
    segments: str | None = None  # Markdown table: errors per flight segment
    segments_note: str = ""  # Markdown
    fixed_point: str | None = None  # Markdown: the fixed-point datapath's agreement with the float search


@dataclass(frozen=True)
class TablePart:
    note: str  # Markdown
    table: pd.DataFrame | None  # the rows, or None for a note alone
    text_columns: Sequence[tuple[str, str]] = ()  # (column, header) shown as they are
    columns: Sequence[tuple[str, str]] = ()  # (column, header) formatted by ``fmt``, sorting by value


@dataclass(frozen=True)
class PublicSection:
    title: str
    parts: Sequence[TablePart]  # the public benchmark's metrics, horizon / no horizon, reliability


@dataclass(frozen=True)
class SweepSection:
    name: str
    png: bytes
    grid: pd.DataFrame | None  # the whole grid as display strings, or None


STYLE = """
:root{--fg:#1d2330;--muted:#5b6475;--line:#d9dee7;--head:#eef1f6;--zebra:#f7f8fb;--accent:#1f5fbf}
body{font:16px/1.55 system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;color:var(--fg);
max-width:1240px;margin:0 auto;padding:24px 28px 64px}
h1{font-size:1.9em;margin:.2em 0 .3em}h2{font-size:1.4em;margin:2em 0 .5em;padding-bottom:.2em;
border-bottom:2px solid var(--line)}h3{font-size:1.1em;margin:1.4em 0 .4em}
p,li{max-width:72em}code{font:.9em/1 ui-monospace,"DejaVu Sans Mono",monospace;background:var(--head);
padding:.1em .3em;border-radius:3px}a{color:var(--accent)}
nav.toc{background:var(--zebra);border:1px solid var(--line);border-radius:6px;padding:.6em 1.2em;margin:1em 0}
nav.toc ol{margin:.3em 0;padding-left:1.4em}.provenance{color:var(--muted);font-size:.92em}
.scroll{overflow-x:auto;margin:.6em 0 1em}
table{border-collapse:collapse;font-size:.9em;font-variant-numeric:tabular-nums}
th,td{border:1px solid var(--line);padding:4px 8px;text-align:right}td{white-space:nowrap}
th{vertical-align:bottom;min-width:3.5em}
th:first-child,td:first-child{text-align:left}
thead th{background:var(--head);position:sticky;top:0;cursor:pointer;user-select:none}
thead th:hover{background:#e2e7f0}thead th::after{content:" \\2195";color:#a0a7b4;font-size:.85em}
thead th[aria-sort=ascending]::after{content:" \\25B2";color:var(--accent)}
thead th[aria-sort=descending]::after{content:" \\25BC";color:var(--accent)}
tbody tr:nth-child(even){background:var(--zebra)}tbody tr:hover{background:#eaf1fc}
figure{margin:1.2em 0;padding:10px;border:1px solid var(--line);border-radius:6px;background:#fff}
figure img{display:block;max-width:100%;height:auto;margin:0 auto}
figcaption{color:var(--muted);font-size:.92em;margin-top:.5em}
"""

# Sorts every table.sortable by the column whose header is clicked (again: the other way). Cells
# sort by data-sort when they have one, else by their text; numbers as numbers, blanks last.
# body[data-sort-ready] says it initialised; with ?selftest in the URL it clicks each table's
# second header once and records the outcome in body[data-selftest], for the tests.
SCRIPT = """
(function(){
  function key(td){var v=td.hasAttribute('data-sort')?td.getAttribute('data-sort'):td.textContent.trim();
    if(v===''||v==='-')return {blank:true};var n=Number(v);return isNaN(n)?{s:v}:{n:n};}
  function cmp(a,b){if('n' in a&&'n' in b)return a.n-b.n;if('n' in a)return -1;if('n' in b)return 1;
    return a.s.localeCompare(b.s);}
  function sortBy(table,col,dir){var body=table.tBodies[0],rows=Array.prototype.slice.call(body.rows);
    rows=rows.map(function(r,i){return {r:r,k:key(r.cells[col]),i:i};});
    rows.sort(function(a,b){var ba=a.k.blank?1:0,bb=b.k.blank?1:0;
      return (ba-bb)||(ba?0:dir*cmp(a.k,b.k))||a.i-b.i;});
    rows.forEach(function(x){body.appendChild(x.r);});
    Array.prototype.forEach.call(table.tHead.rows[0].cells,function(th,j){
      if(j===col)th.setAttribute('aria-sort',dir>0?'ascending':'descending');else th.removeAttribute('aria-sort');});}
  var tables=document.querySelectorAll('table.sortable');
  Array.prototype.forEach.call(tables,function(table){
    Array.prototype.forEach.call(table.tHead.rows[0].cells,function(th,j){
      th.title='sort by this column';
      th.addEventListener('click',function(){sortBy(table,j,th.getAttribute('aria-sort')==='ascending'?-1:1);});});});
  document.body.setAttribute('data-sort-ready',String(tables.length));
  if(/[?&]selftest\\b/.test(location.search)){
    var bad=[];
    Array.prototype.forEach.call(tables,function(table,t){
      var th=table.tHead.rows[0].cells[Math.min(1,table.tHead.rows[0].cells.length-1)];th.click();
      if(th.getAttribute('aria-sort')!=='ascending')bad.push(t);});
    document.body.setAttribute('data-selftest',bad.length?'failed: tables '+bad.join(','):'ok');}
})();
"""


def anchor(text: str) -> str:
    """An id for a section titled ``text``: lower case letters, digits and hyphens."""
    return "s-" + (re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "x")


def inline(md: str) -> str:
    """A line of the Markdown this project writes (``code`` and **bold**) as escaped HTML."""
    out = []
    for i, part in enumerate(md.split("`")):
        if i % 2:
            out.append(f"<code>{html.escape(part)}</code>")
        else:
            out.append(re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", html.escape(part)))
    return "".join(out)


def blocks(md: str) -> str:
    """Paragraphs and ``- `` lists (items may continue on indented lines) as HTML."""
    out, para, items = [], [], []

    def flush() -> None:
        if para:
            out.append(f"<p>{inline(' '.join(para))}</p>")
            para.clear()
        if items:
            out.append("<ul>" + "".join(f"<li>{inline(' '.join(i))}</li>" for i in items) + "</ul>")
            items.clear()

    for line in md.splitlines():
        s = line.strip()
        if not s:
            flush()
        elif s.startswith("- "):
            if para:
                out.append(f"<p>{inline(' '.join(para))}</p>")
                para.clear()
            items.append([s[2:]])
        elif items and line[:1] == " ":
            items[-1].append(s)
        else:
            if items:
                flush()
            para.append(s)
    flush()
    return "".join(out)


def table_html(headers: Sequence[str], rows: Sequence[Sequence[Cell]]) -> str:
    """A sortable table; a cell given as (text, value) sorts by value."""
    head = "".join(f"<th scope='col'>{html.escape(h)}</th>" for h in headers)
    body = []
    for row in rows:
        cells = []
        for c in row:
            text, value = (c, None) if isinstance(c, str) else c
            attr = "" if value is None else f" data-sort='{html.escape(_sort_value(value), quote=True)}'"
            cells.append(f"<td{attr}>{inline(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    table = f"<table class='sortable'><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
    return f"<div class='scroll'>{table}</div>"  # wide tables scroll on their own, not the page


def _sort_value(v: float | str) -> str:
    if isinstance(v, str):
        return v
    return "-" if pd.isna(v) else repr(float(v))


def markdown_table_html(md: str, first_header: str = "") -> str:
    """A Markdown pipe table (header, separator, rows) as a sortable HTML table; ``first_header``
    names a first column the Markdown leaves unnamed."""
    lines = [ln.strip().strip("|").split("|") for ln in md.strip().splitlines()]
    headers = [c.strip() for c in lines[0]]
    headers[0] = headers[0] or first_header
    return table_html(headers, [[c.strip() for c in r] for r in lines[2:]])


def detector_rows(table: pd.DataFrame, columns: Sequence[tuple[str, str]], fmt: Callable[[str, object], str]):
    """Header and rows of a sequence's detector table, each number sorting by its value."""
    headers = ["detector", *(label for _, label in columns)]
    rows = []
    for _, r in table.iterrows():
        row: list[Cell] = [str(r.detector)]
        for k, _ in columns:
            # "valid" reads "47/48": sort it by the share of valid frames (none to score: last).
            if k == "valid":
                value = r.valid_frames / r.frames if r.frames else float("nan")
            else:
                value = r[k]
            row.append((fmt(k, r[k]), value))
        rows.append(row)
    return headers, rows


def table_part_html(part: TablePart, fmt: Callable[[str, object], str]) -> str:
    """A :class:`TablePart`'s table: its text columns as they are, the others through ``fmt``, each
    number sorting by its value."""
    headers = [label for _, label in (*part.text_columns, *part.columns)]
    rows: list[list[Cell]] = []
    for _, r in part.table.iterrows():
        row: list[Cell] = [str(r[k]) for k, _ in part.text_columns]
        row += [(fmt(k, r[k]), r[k]) for k, _ in part.columns]
        rows.append(row)
    return table_html(headers, rows)


def _appearance(s: SequenceSection) -> str:
    return f"<p>{inline(s.appearance_note)}</p>" + markdown_table_html(s.appearance or "", "appearance")


def _figure(png: bytes, alt: str, caption_md: str) -> str:
    src = "data:image/png;base64," + base64.b64encode(png).decode()
    return (
        f"<figure><img alt='{html.escape(alt, quote=True)}' src='{src}'>"
        f"<figcaption>{inline(caption_md)}</figcaption></figure>"
    )


def render_page(
    title: str,
    description: str,
    provenance: str,
    headline_md: str | None,
    headline_notes: str,
    sections: Sequence[SequenceSection],
    sweeps: Sequence[SweepSection],
    columns: Sequence[tuple[str, str]],
    fmt: Callable[[str, object], str],
    reproduce: str = "",
    public: PublicSection | None = None,
) -> str:
    """The whole page as one HTML string. Markdown arguments use only `code` and **bold**. ``public``:
    the public benchmark's metrics, horizon / no horizon and reliability tables, after the sequences."""
    toc, body = [], []
    if headline_md:
        toc.append(("s-headline", "The paper's headline"))
        body.append(
            "<section id='s-headline'><h2>The paper's headline</h2>"
            + markdown_table_html(headline_md, "detector")
            + blocks(headline_notes)
            + "</section>"
        )
    for s in sections:
        sid = anchor(s.key)
        toc.append((sid, s.key))
        headers, rows = detector_rows(s.table, columns, fmt)
        body.append(
            f"<section id='{sid}'><h2>{html.escape(s.key)}</h2><p>{inline(s.about)}</p>"
            + (f"<p>{inline(s.check)}</p>" if s.check else "")
            + (_appearance(s) if s.appearance else "")
            + table_html(headers, rows)
            + _figure(s.errors_png, f"{s.key}: error distributions", s.errors_caption)
            + _figure(s.frame_png, f"{s.key}: a frame with its horizons", s.frame_caption)
            + (_figure(s.gain_png, f"{s.key}: before and after the search", s.gain_caption) if s.gain_png else "")
            + (f"<p>{inline(s.segments_note)}</p>" + markdown_table_html(s.segments, "detector") if s.segments else "")
            + (f"<p>{inline(s.fixed_point)}</p>" if s.fixed_point else "")
            + "</section>"
        )
    if public is not None:
        toc.append(("s-public", public.title))
        parts = [f"<section id='s-public'><h2>{html.escape(public.title)}</h2>"]
        for part in public.parts:
            parts.append(f"<p>{inline(part.note)}</p>" + (table_part_html(part, fmt) if part.table is not None else ""))
        body.append("".join(parts) + "</section>")
    if sweeps:
        toc.append(("s-sweeps", "Sweeps"))
        parts = ["<section id='s-sweeps'><h2>Sweeps</h2>"]
        for w in sweeps:
            wid = anchor("sweep-" + w.name)
            parts.append(f"<h3 id='{wid}'>{html.escape(w.name)}</h3>")
            parts.append(_figure(w.png, f"sweep {w.name}", f"Sweep `{w.name}`: error against time per frame"
                                 " for every grid point, the Pareto front joined and labelled."))  # fmt: skip
            if w.grid is not None:
                parts.append(f"<p>The whole grid of {html.escape(w.name)}, cheapest first within each AHRS tier:</p>")
                parts.append(table_html(list(w.grid.columns), w.grid.astype(str).to_numpy().tolist()))
        body.append("".join(parts) + "</section>")
    nav = "<nav class='toc'><strong>Contents</strong><ol>" + "".join(
        f"<li><a href='#{i}'>{html.escape(t)}</a></li>" for i, t in toc
    ) + "</ol></nav>"  # fmt: skip
    head = (
        f"<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        f"<meta name='viewport' content='width=device-width,initial-scale=1'>"
        f"<title>Leaderboard: {html.escape(title)}</title><style>{STYLE}</style></head><body>"
    )
    intro = f"<h1>Leaderboard: {html.escape(title)}</h1><p>{inline(description)}</p>"
    intro += f"<p class='provenance'>{inline(provenance)}</p>"
    foot = f"<p class='provenance'>{inline(reproduce)}</p>" if reproduce else ""
    return head + intro + nav + "".join(body) + foot + f"<script>{SCRIPT}</script></body></html>"
