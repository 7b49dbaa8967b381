"""``bench render``: seconds per rendered image for each preset at the default quality, each
renderer side by side in one run."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.perf.common import timed_sky_bake
from horizon_bench.render.base import renderer_class
from horizon_bench.render.create import create_or_open
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.render.settings import render_settings
from horizon_bench.scenes.presets import preset_names
from horizon_bench.scenes.spec import SequenceSpec, first_camera, load_spec, parse_resolution, with_overrides


def render_speed(
    presets: list[str], resolution: str, frames: int, samples: int, renderers: list[str], looks: list[str] | None = None
) -> dict[str, Any]:
    """Each preset (``[]``: all) renders ``frames + 1`` frames of its first camera at
    ``resolution`` (WxH) and ``samples`` per pixel, in one worker process per renderer: seconds
    for the first frame (scene build, first-render start-up) apart from seconds per later frame,
    and Mitsuba's one-off sky bake (cached per sequence) apart from both. With ``looks`` (keys of
    ``scenes.spec.LOOKS``), each preset is timed in each look, side by side in this one run
    (``renderers -> r -> looks -> look -> preset``); without, in the spec's own fields."""
    infos = {r: renderer_class(r).info() for r in renderers}
    w, h = parse_resolution(resolution)
    timed: list[str | None] = list(looks) if looks else [None]  # None: the spec's own fields
    rows: dict[str, dict] = {r: {look: {} for look in timed} for r in renderers}
    for name in presets or preset_names():
        spec = with_overrides(load_spec(name), frames=frames + 1, resolution=(w, h))
        for r in renderers:
            for look in timed:
                one = first_camera(with_overrides(spec, look=look))
                rows[r][look][name] = _time_one(one, r, infos[r], frames, samples)
    by_renderer = {r: {"renderer": infos[r], **({"looks": rows[r]} if looks else {"presets": rows[r][None]})}
                   for r in renderers}  # fmt: skip
    result = {"machine": machine(), "resolution": resolution, "samples": samples, "renderers": by_renderer}
    if len(renderers) == 1 and not looks:  # the single-renderer form earlier versions printed
        result.update({"renderer": " ".join(infos[renderers[0]].values()), "presets": rows[renderers[0]][None]})
    return result


def _time_one(spec: SequenceSpec, renderer: str, info: dict[str, str], frames: int, samples: int) -> dict[str, float]:
    """One preset with one renderer, in a sequence of its own that is removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="hb-bench-") as tmp:
        root = Path(tmp)
        create_or_open(root, spec, info, render_settings(info, samples, False, False))
        extra = {"sky_bake_s": timed_sky_bake(root, spec)} if renderer == "mitsuba" else {}
        stamps: list[float] = []
        job = RenderJob(renderer=renderer, chunk_frames=frames + 1, quality={"samples": samples}, share=False)
        t0 = time.perf_counter()
        render_pending(root, job, progress=lambda n: stamps.append(time.perf_counter()))
    return {"first_s": stamps[0] - t0, "s_per_frame": (stamps[-1] - stamps[0]) / max(1, len(stamps) - 1), **extra}
