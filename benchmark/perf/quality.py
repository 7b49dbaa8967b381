"""``bench quality``: what the sample count costs. One frame rendered at several sample counts;
seconds per frame and the noise against the last (reference) count; the crops side by side
around the horizon in a figure."""

from __future__ import annotations

import io
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.perf.common import timed_sky_bake
from horizon_bench.core.files import atomic_write_bytes
from horizon_bench.render.base import renderer_info
from horizon_bench.render.create import create_or_open
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.render.settings import render_settings
from horizon_bench.scenes.sequence import Sequence, read_sequence
from horizon_bench.scenes.spec import SequenceSpec, first_camera, load_spec, parse_resolution, with_overrides


def render_quality(preset: str, counts: list[int], resolution: str, renderers: list[str], out: str | Path) -> dict:
    """Render ``preset``'s first frame and camera at ``resolution`` (WxH) with each of
    ``counts`` samples per pixel and each renderer; write the figure to ``out`` (PNG).

    The noise is the rms difference of the final 16-bit images (sensor included, whose noise is
    the same draw at every count) to the renderer's own reference (the last count), in
    full-scale units, over the whole image and on the ground alone (the sky mask's
    complement), where path-tracing noise lives. Seconds include the renderer's start-up."""
    w, h = parse_resolution(resolution)
    spec = first_camera(with_overrides(load_spec(preset), frames=1, resolution=(w, h)))
    figures: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="hb-quality-") as tmp:
        for r in renderers:
            figures[r], seq = _one_renderer(Path(tmp), spec, r, counts)
    _write_figure(out, seq, preset, (w, h), counts, figures)
    result = {"machine": machine(), "preset": preset, "resolution": resolution, "figure": out, "samples": counts,
              "renderers": {r: {k: v for k, v in f.items() if k != "images"} for r, f in figures.items()}}  # fmt: skip
    if len(renderers) == 1:  # the single-renderer form earlier versions printed
        result.update({k: figures[renderers[0]][k] for k in ("seconds", "rms_vs_reference")})
    return result


def _one_renderer(tmp: Path, spec: SequenceSpec, r: str, counts: list[int]) -> tuple[dict[str, Any], Sequence]:
    """Renderer ``r``'s images (full scale 1), seconds and noise at each count, in sequences under ``tmp``."""
    info = renderer_info(r)
    images, ground, seconds, extra = [], None, [], {}
    baked = tmp / f"{r}-sky"
    if r == "mitsuba":  # its sky bake depends on the spec alone: once, and not in the times
        extra["sky_bake_s"] = timed_sky_bake(baked, spec)
    for n in counts:
        root = tmp / f"{r}-{n}"
        create_or_open(root, spec, info, render_settings(info, n, False, False))
        if (baked / "cache").is_dir():
            shutil.copytree(baked / "cache", root / "cache")
        t0 = time.perf_counter()
        render_pending(root, RenderJob(renderer=r, quality={"samples": n}, share=False))
        seconds.append(time.perf_counter() - t0)
        seq = read_sequence(root)
        images.append(cv2.imread(str(root / seq.frames.image[0]), cv2.IMREAD_UNCHANGED).astype(float) / 65535.0)
        ground = cv2.imread(str(root / seq.frames["mask"][0]), cv2.IMREAD_UNCHANGED) == 0
    diffs = [im - images[-1] for im in images]
    return {"images": images, "seconds": seconds,
            "rms_vs_reference": [float(np.sqrt(np.mean(d**2))) for d in diffs],
            "ground_rms_vs_reference": [float(np.sqrt(np.mean(d[ground] ** 2))) for d in diffs],
            "renderer": info, **extra}, seq  # fmt: skip


def _write_figure(out: str | Path, seq: Sequence, preset: str, size: tuple[int, int], counts: list[int],
                  figures: dict[str, dict]) -> None:  # fmt: skip
    """A row of centre crops at the horizon per renderer, one per count, titled with seconds and noise."""
    import horizon_bench.benchmark.plots  # noqa: F401  (the project's matplotlib settings)
    import matplotlib.pyplot as plt  # matplotlib: loaded only when a figure is drawn

    w, h = size
    _, v = seq.calibration(seq.camera_names[0]).camera.normalized_to_pixel(0.0, seq.frames.gt_d[0])
    row = int(np.clip(v, h / 4, 3 * h / 4))  # near the horizon at the centre column
    crop = (slice(max(0, row - h // 5), min(h, row + h // 5)), slice(w // 3, 2 * w // 3))
    fig, ax = plt.subplots(len(figures), len(counts), figsize=(4 * len(counts), 3.4 * len(figures)),
                           constrained_layout=True, squeeze=False)  # fmt: skip
    for axes, (r, f) in zip(ax, figures.items(), strict=True):
        top = min(1.0, float(f["images"][-1].max()) * 1.05)
        for a, im, n, s, e in zip(axes, f["images"], counts, f["seconds"], f["ground_rms_vs_reference"], strict=True):
            a.imshow(im[crop], cmap="gray", vmin=0, vmax=top)
            a.set_title(f"{r} {n} spp: {s:.1f} s, ground rms {e:.4f}")
            a.axis("off")
    fig.suptitle(f"{preset}, {w}x{h}, centre crop at the horizon (each renderer against its own {counts[-1]} spp)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    atomic_write_bytes(out, buf.getvalue())
