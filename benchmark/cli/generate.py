"""``horizon-bench generate``: a sequence directory from a spec."""

from __future__ import annotations

import json
from enum import StrEnum
from importlib.metadata import version
from pathlib import Path

import typer
from rich.console import Console

from benchmark.cli.progress import progress_bar
from scenes.errors import HorizonBenchError
from scenes.labels import make_labels, sequence_meta
from scenes.presets import preset_names
from scenes.sequence import write_json, write_table
from scenes.spec import load_spec, parse_resolution, with_overrides


class Tier(StrEnum):
    good = "good"
    typical = "typical"
    poor = "poor"
    paper_like = "paper-like"


def generate(
    spec: str = typer.Argument(..., help=f"A spec TOML file, or a preset: {', '.join(preset_names())}."),
    out: Path = typer.Option(..., "--out", help="The sequence directory to write."),
    frames: int | None = typer.Option(None, "--frames", min=1, help="Use only the first N frames."),
    resolution: str | None = typer.Option(None, "--resolution", help="Resample every camera to WxH pixels, same lens."),
    ahrs: Tier | None = typer.Option(None, "--ahrs", help="Override the spec's AHRS tier."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Override the spec's seed."),
    labels_only: bool = typer.Option(False, "--labels-only", help="Write sequence.json and frames.parquet, no images."),
) -> None:
    """Generate a labelled sequence: true attitude, AHRS prior and exact horizon for every frame and camera.

    The same spec and seed give identical files. An existing sequence made from the same spec is
    left as it is; one made from another spec is refused rather than overwritten.
    """
    s = load_spec(spec)
    s = with_overrides(
        s,
        frames=frames,
        resolution=parse_resolution(resolution) if resolution else None,
        ahrs_tier=ahrs.value if ahrs else None,
        seed=seed,
    )
    if not labels_only:
        raise HorizonBenchError(
            "rendering images is not available in this version yet; use --labels-only for labels without pixels"
        )
    con = Console(stderr=True)
    meta_path = out / "sequence.json"
    if meta_path.is_file():
        old = json.loads(meta_path.read_text(encoding="utf-8"))
        if old.get("spec") == s.resolved() and (out / "frames.parquet").is_file():
            con.print(f"{out}: already holds this sequence ({s.frames} frames); nothing to do")
            return
        raise HorizonBenchError(f"{out}: holds a different sequence; choose another --out or remove it first")
    rows = s.frames * len(s.rig.cameras)
    with progress_bar("rows") as bar:
        task = bar.add_task("labels", total=rows)
        labels = make_labels(s, progress=lambda n: bar.advance(task, n))
    write_table(out / "frames.parquet", labels.frames)
    renderer = {"name": "labels-only", "version": version("horizon-bench")}
    write_json(meta_path, sequence_meta(labels, renderer))
    visible = labels.frames.visible.mean()
    con.print(f"{out}: {s.frames} frames x {len(s.rig.cameras)} camera(s), horizon visible in {visible:.0%}")
