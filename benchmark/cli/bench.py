"""``horizon-bench bench``: performance measured side by side in one run, with the machine named."""

from __future__ import annotations

import statistics
import time

import numpy as np
import typer
from horizon_bench.benchmark.machine import machine
from horizon_bench.core.jsontext import json_text
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    help="Measure speed on this machine (figures are ratios measured side by side).", no_args_is_help=True
)


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm up (compilation, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def _paper_frames() -> tuple:
    """(camera, images, frames): eight analytic frames of the paper's FPGA camera (AR0231, 1928x1208,
    behind a 60 deg lens with mild barrel distortion), each with an AHRS prior 4 deg off in pitch and roll."""
    from horizon_bench.benchmark.synthetic import horizon_image
    from horizon_bench.detector.base import FrameInput
    from horizon_bench.detector.fpga.rtl.table1 import PAPER_CAMERA
    from horizon_bench.scenes.attitude import Attitude
    from horizon_bench.scenes.calibration import Calibration

    cal = Calibration(PAPER_CAMERA)
    attitudes = [(0.0, 2.0 + 0.5 * i, -10.0 + 2.5 * i) for i in range(8)]
    images = [horizon_image(PAPER_CAMERA, Attitude(*a), seed=i) for i, a in enumerate(attitudes)]
    frames = [FrameInput(cal, y, p + 4.0, r - 4.0) for y, p, r in attitudes]
    return PAPER_CAMERA, images, frames


@app.command("detect")
def bench_detect(
    repeats: int = typer.Option(300, "--repeats", min=5, help="Timed runs per measurement (the median is reported)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Gradient sampling at the paper's parameters on a 1928x1208 frame, on one core: with native
    distortion, without, and beside it the full-frame cv2.remap that undistortion would need."""
    import cv2
    from horizon_bench.detector.base import make_detector
    from horizon_bench.detector.undistort_search import undistort_image, undistort_maps

    cv2.setNumThreads(1)
    cam, images, frames = _paper_frames()
    native = make_detector("gradient-sampling", {"distortion": True})
    plain = make_detector("gradient-sampling", {"distortion": False})
    undistort_maps(cam)
    state = {"i": 0}

    def cycle(det):
        def call():
            i = state["i"] = (state["i"] + 1) % len(images)
            det.detect(images[i], frames[i])

        return call

    detect_ms = _median_ms(cycle(native), repeats)
    nodist_ms = _median_ms(cycle(plain), repeats)
    remap_ms = _median_ms(lambda: undistort_image(images[0], cam), max(5, repeats // 10))
    result = {
        "machine": machine(),
        "frame": f"{cam.width}x{cam.height}",
        "params": native.params.model_dump(mode="json"),
        "detect_ms": detect_ms,
        "detect_nodist_ms": nodist_ms,
        "remap_ms": remap_ms,
        "ratio_distortion": detect_ms / nodist_ms,
        "ratio_remap": detect_ms / remap_ms,
    }
    if as_json:
        typer.echo(json_text(result))
        return
    t = Table(title=f"detect on {result['machine']['cpu']} ({result['machine']['host']}), one core")
    t.add_column("measurement")
    t.add_column("median ms", justify="right")
    t.add_row("gradient sampling, native distortion", f"{detect_ms:.3f}")
    t.add_row("gradient sampling, distortion-free", f"{nodist_ms:.3f}")
    t.add_row(f"cv2.remap of the full {cam.width}x{cam.height} frame", f"{remap_ms:.3f}")
    Console().print(t)
    Console().print(
        f"distortion costs x{result['ratio_distortion']:.2f} of the distortion-free search;"
        f" the whole detector takes {result['ratio_remap']:.3f} of one full-frame remap"
    )


def _renderer_names(text: str) -> list[str]:
    """``--renderer``'s comma-separated names, each registered and named once."""
    from horizon_bench.core.errors import InvalidParameterError
    from horizon_bench.render.base import renderer_class

    names = [r.strip() for r in text.split(",") if r.strip()]
    if not names or len(set(names)) != len(names):
        raise InvalidParameterError("--renderer", text, "comma-separated renderer names, each once: blender,mitsuba")
    for r in names:
        renderer_class(r)
    return names


def _sample_counts(text: str) -> list[int]:
    """``--samples``'s comma-separated counts: distinct whole numbers from 1 to ``MAX_SAMPLES``."""
    from horizon_bench.core.errors import InvalidParameterError
    from horizon_bench.render.settings import MAX_SAMPLES

    parts = [x.strip() for x in text.split(",")]
    counts = [int(x) for x in parts if x.isascii() and x.isdigit()]
    if len(counts) != len(parts) or len(set(counts)) != len(counts) or not all(1 <= n <= MAX_SAMPLES for n in counts):
        raise InvalidParameterError(
            "--samples", text, f"distinct comma-separated whole numbers from 1 to {MAX_SAMPLES}, like 1,4,16,64"
        )
    return counts


def _timed_sky_bake(root, spec) -> float:
    """Bake Mitsuba's sky of ``spec`` into the sequence at ``root``; seconds taken (once per
    sequence, so benchmarks report it apart from the renders)."""
    from horizon_bench.render.mitsuba.sky import load_sky

    t = time.perf_counter()
    load_sky(root, spec)
    return time.perf_counter() - t


@app.command("render")
def bench_render(
    presets: list[str] = typer.Option([], "--preset", help="Presets to time (repeatable; default: all)."),
    resolution: str = typer.Option("1280x960", "--resolution", help="WxH of every camera."),
    frames: int = typer.Option(2, "--frames", min=1, help="Frames timed per preset (after a warm-up frame)."),
    samples: int = typer.Option(4, "--samples", min=1, help="Samples per pixel (the generate default is 4)."),
    renderers: str = typer.Option("blender", "--renderer", help="Comma-separated renderers timed side by side."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Seconds per rendered image for each preset at the default quality, on this machine.

    Each preset renders ``frames + 1`` frames of its first camera in one worker process per
    renderer; the first frame (scene build, first-render start-up) is reported separately from
    the rest, and Mitsuba's one-off sky bake (cached per sequence) apart from both.
    """
    import tempfile
    from pathlib import Path

    from horizon_bench.render.base import renderer_class
    from horizon_bench.render.create import create_or_open
    from horizon_bench.render.dataset import RenderJob, render_pending
    from horizon_bench.render.settings import render_settings
    from horizon_bench.scenes.presets import preset_names
    from horizon_bench.scenes.spec import load_spec, parse_resolution, with_overrides

    names = _renderer_names(renderers)
    infos = {r: renderer_class(r).info() for r in names}
    w, h = parse_resolution(resolution)
    rows: dict[str, dict] = {r: {} for r in names}
    for name in presets or preset_names():
        spec = with_overrides(load_spec(name), frames=frames + 1, resolution=(w, h))
        one = spec.model_copy(update={"rig": spec.rig.model_copy(update={"cameras": spec.rig.cameras[:1]})})
        for r in names:
            with tempfile.TemporaryDirectory(prefix="hb-bench-") as tmp:
                root = Path(tmp)
                create_or_open(root, one, infos[r], render_settings(infos[r], samples, False, False))
                extra = {}
                if r == "mitsuba":
                    extra["sky_bake_s"] = _timed_sky_bake(root, one)
                stamps: list[float] = []
                job = RenderJob(renderer=r, chunk_frames=frames + 1, quality={"samples": samples}, share=False)
                t0 = time.perf_counter()
                render_pending(root, job, progress=lambda n, stamps=stamps: stamps.append(time.perf_counter()))
                rows[r][name] = {
                    "first_s": stamps[0] - t0,
                    "s_per_frame": (stamps[-1] - stamps[0]) / max(1, len(stamps) - 1),
                    **extra,
                }
    result = {"machine": machine(), "resolution": resolution, "samples": samples,
              "renderers": {r: {"renderer": infos[r], "presets": rows[r]} for r in names}}  # fmt: skip
    if len(names) == 1:  # the single-renderer form earlier versions printed
        result.update({"renderer": " ".join(infos[names[0]].values()), "presets": rows[names[0]]})
    if as_json:
        typer.echo(json_text(result))
        return
    label = ", ".join(" ".join(infos[r].values()) for r in names)
    t = Table(title=f"render {resolution}, {samples} spp, {label} on {result['machine']['cpu']}")
    t.add_column("preset")
    for r in names:
        t.add_column(f"{r} first frame s", justify="right")
        t.add_column(f"{r} s per frame", justify="right")
    for name in rows[names[0]]:
        t.add_row(name, *(f"{rows[r][name][k]:{f}}" for r in names for k, f in (("first_s", ".1f"),
                                                                                 ("s_per_frame", ".2f"))))  # fmt: skip
    Console().print(t)
    if "mitsuba" in names:
        bakes = [v["sky_bake_s"] for v in rows["mitsuba"].values()]
        Console().print(f"mitsuba's sky bake (once per sequence, cached): {statistics.median(bakes):.1f} s median")


@app.command("quality")
def bench_quality(
    preset: str = typer.Option("paper-plains", "--preset", help="Preset to render."),
    samples: str = typer.Option("1,4,16,64", "--samples", help="Comma-separated counts; the last is the reference."),
    resolution: str = typer.Option("1280x960", "--resolution", help="WxH."),
    renderer: str = typer.Option(
        "blender", "--renderer", help="Comma-separated renderers (blender, mitsuba), each against its own reference."
    ),
    out: str = typer.Option("render-quality.png", "--out", help="Figure to write (PNG)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """What the sample count costs: one frame rendered at several sample counts, crops side by
    side around the horizon, seconds per frame and the noise against the last (reference) count.

    The noise is the rms difference of the final 16-bit images (sensor included, whose noise is
    the same draw at every count) to the reference, in full-scale units, over the whole image and
    on the ground alone (the sky mask's complement), where path-tracing noise lives."""
    import io
    import shutil
    import tempfile
    from pathlib import Path

    import cv2
    import horizon_bench.benchmark.plots  # noqa: F401
    import matplotlib.pyplot as plt
    from horizon_bench.core.files import atomic_write_bytes
    from horizon_bench.render.base import renderer_info
    from horizon_bench.render.create import create_or_open
    from horizon_bench.render.dataset import RenderJob, render_pending
    from horizon_bench.render.settings import render_settings
    from horizon_bench.scenes.sequence import read_sequence
    from horizon_bench.scenes.spec import load_spec, parse_resolution, with_overrides

    counts = _sample_counts(samples)
    renderers = _renderer_names(renderer)
    w, h = parse_resolution(resolution)
    spec = with_overrides(load_spec(preset), frames=1, resolution=(w, h))
    spec = spec.model_copy(update={"rig": spec.rig.model_copy(update={"cameras": spec.rig.cameras[:1]})})
    figures: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="hb-quality-") as tmp:
        for r in renderers:
            info = renderer_info(r)
            images, ground, seconds, extra = [], None, [], {}
            baked = Path(tmp) / f"{r}-sky"
            if r == "mitsuba":  # its sky bake depends on the spec alone: once, and not in the times
                extra["sky_bake_s"] = _timed_sky_bake(baked, spec)
            for n in counts:
                root = Path(tmp) / f"{r}-{n}"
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
            figures[r] = {"images": images, "seconds": seconds,
                          "rms_vs_reference": [float(np.sqrt(np.mean(d**2))) for d in diffs],
                          "ground_rms_vs_reference": [float(np.sqrt(np.mean(d[ground] ** 2))) for d in diffs],
                          "renderer": info, **extra}  # fmt: skip
    _, v = seq.calibration(seq.camera_names[0]).camera.normalized_to_pixel(0.0, seq.frames.gt_d[0])
    row = int(np.clip(v, h / 4, 3 * h / 4))  # near the horizon at the centre column
    crop = (slice(max(0, row - h // 5), min(h, row + h // 5)), slice(w // 3, 2 * w // 3))
    fig, ax = plt.subplots(len(renderers), len(counts), figsize=(4 * len(counts), 3.4 * len(renderers)),
                           constrained_layout=True, squeeze=False)  # fmt: skip
    for axes, r in zip(ax, renderers, strict=True):
        f = figures[r]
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
    result = {"machine": machine(), "preset": preset, "resolution": resolution, "figure": out, "samples": counts,
              "renderers": {r: {k: v for k, v in f.items() if k != "images"} for r, f in figures.items()}}  # fmt: skip
    if len(renderers) == 1:  # the single-renderer form earlier versions printed
        result.update({k: figures[renderers[0]][k] for k in ("seconds", "rms_vs_reference")})
    if as_json:
        typer.echo(json_text(result))
        return
    for r, f in figures.items():
        for n, s, e, g in zip(counts, f["seconds"], f["rms_vs_reference"], f["ground_rms_vs_reference"], strict=True):
            Console().print(f"{r:8s} {n:>4} spp {s:6.1f} s (with start-up)  rms {e:.4f}, ground {g:.4f}")
        if "sky_bake_s" in f:
            Console().print(f"{r:8s} sky bake (once per sequence, not in the times above) {f['sky_bake_s']:.1f} s")
    Console().print(f"figure written to {out}")


@app.command("score")
def bench_score(
    frames: int = typer.Option(3650, "--frames", min=1, help="Frames of two cameras (3,650 x 2 = the paper's 7,300)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Time scoring 7,300 frame-camera pairs (the paper's test size) from their detections, one core.

    The sequence is paper-plains' labels (1280x960, analytic truth); the detections are the AHRS
    prior. Building them is not timed; scoring and summarizing is.
    """
    import tempfile
    from pathlib import Path

    import pandas as pd
    from horizon_bench.benchmark.metrics import score_detections, summarize
    from horizon_bench.detector.base import FrameInput, make_detector
    from horizon_bench.detector.runner import detection_row
    from horizon_bench.render.create import create_or_open
    from horizon_bench.scenes.spec import load_spec, with_overrides

    spec = with_overrides(load_spec("paper-plains"), frames=frames)
    with tempfile.TemporaryDirectory(prefix="hb-bench-score-") as tmp:
        root = Path(tmp)
        t_setup = time.perf_counter()
        seq, _ = create_or_open(root, spec, None, None)
        det = make_detector("ahrs-only")
        rows = [
            detection_row(
                r,
                det.run(None, FrameInput(seq.calibration(r.camera), r.ahrs_yaw_deg, r.ahrs_pitch_deg, r.ahrs_roll_deg)),
            )
            for r in seq.frames.itertuples(index=False)
        ]
        detections = pd.DataFrame(rows)
        setup_s = time.perf_counter() - t_setup
        score_detections(seq, detections.head(10))  # compile the kernels
        t0 = time.perf_counter()
        summary = summarize(score_detections(seq, detections))
        score_s = time.perf_counter() - t0
    result = {"machine": machine(), "pairs": len(detections), "score_s": score_s, "setup_s": setup_s,
              "roll_mae_deg": summary["roll_mae_deg"], "pitch_mae_deg": summary["pitch_mae_deg"]}  # fmt: skip
    if as_json:
        typer.echo(json_text(result))
        return
    Console().print(
        f"scored {len(detections)} frame-camera pairs in {score_s:.2f} s on {result['machine']['cpu']}"
        f" (setup, not timed: {setup_s:.1f} s)"
    )


@app.command("fxp")
def bench_fxp(
    formats: str = typer.Option("default", "--formats", help="Design timed (in detector/fpga/formats/, or a file)."),
    repeats: int = typer.Option(200, "--repeats", min=5, help="Timed frames (the median is reported)."),
    compare: list[str] = typer.Option(
        [],
        "--compare",
        help="Sequence directories for the agreement with the float detector (repeatable; "
        "default: every data/sequences/*; labels-only ones get analytic images).",
    ),
    compare_formats: str = typer.Option(
        "generous", "--compare-formats", help="Design compared with the float detector."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """The fixed-point detector: frames per minute of the numba fast path at the paper's parameters
    on a 1928x1208 frame on one core, and how often generous formats pick the float detector's
    candidate on sequences (same candidate, a neighbouring one, or another)."""
    from pathlib import Path

    from horizon_bench.benchmark.fxp_compare import compare_sequence
    from horizon_bench.detector.base import make_detector

    cam, images, frames = _paper_frames()
    fxp = make_detector("gradient-sampling-fxp", {"formats": formats})
    state = {"i": 0}

    def call():
        i = state["i"] = (state["i"] + 1) % len(images)
        fxp.detect(images[i], frames[i])

    ms = _median_ms(call, repeats)
    roots = [Path(p) for p in compare] or sorted(p.parent for p in Path("data/sequences").glob("*/frames.parquet"))
    agreement = {str(r): compare_sequence(r, compare_formats).to_dict() for r in roots}
    total = {k: sum(a[k] for a in agreement.values()) for k in ("pairs", "same", "neighbour", "other", "validity")}
    result = {"machine": machine(), "frame": f"{cam.width}x{cam.height}", "formats": formats,
              "params": fxp.params.model_dump(mode="json"), "fxp_ms": ms, "frames_per_minute": 60000.0 / ms,
              "compare_formats": compare_formats, "agreement": agreement, "agreement_total": total,
              "same_pct": 100.0 * total["same"] / total["pairs"] if total["pairs"] else None}  # fmt: skip
    if as_json:
        typer.echo(json_text(result))
        return
    Console().print(
        f"gradient-sampling-fxp ({formats}) on {result['machine']['cpu']}, one core: {ms:.2f} ms per frame,"
        f" {result['frames_per_minute']:,.0f} frames per minute"
    )
    t = Table(title=f"{compare_formats} formats against the float detector")
    for col in ("sequence", "pairs", "same", "neighbour", "other", "validity", "same %"):
        t.add_column(col, justify="left" if col == "sequence" else "right")
    for name, a in {**agreement, "all": {**total, "same_pct": result["same_pct"]}}.items():
        pct = "-" if a["same_pct"] is None else f"{a['same_pct']:.2f}"
        t.add_row(Path(name).name, *(str(a[k]) for k in ("pairs", "same", "neighbour", "other", "validity")), pct)
    Console().print(t)


@app.command("fpga")
def bench_fpga(
    synth_missing: bool = typer.Option(
        False, "--synth", help="Synthesize configurations missing from the cache (minutes each; Yosys, nextpnr)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """The search core in RTL beside the paper's Table 1: cycles per frame (simulated at a small search,
    scaled by the core's exact cycle formula, which the simulation checks), the ECP5 85k clock from
    nextpnr, time per frame, and LUT/FF/DSP/BRAM from Yosys synth_xilinx for UltraScale+ (cached
    under results/hardware/)."""
    from horizon_bench.detector.fpga.rtl import synth
    from horizon_bench.detector.fpga.rtl.core import SPLITS, CoreParams, cycles_per_frame
    from horizon_bench.detector.fpga.rtl.reference import candidate_sums
    from horizon_bench.detector.fpga.rtl.sim import simulate
    from horizon_bench.detector.fpga.rtl.table1 import CONFIGS, PAPER, frame_ms, paper_roms, small_frames

    cols, notes = [], []
    for k, c in enumerate(CONFIGS):
        roms_s, img, prior, _ = small_frames(c.distort, n=1)[0]
        sim = simulate(roms_s, c.params, img, prior)
        ref = candidate_sums(roms_s, img, prior)
        exact = bool((sim.acc == ref.acc).all() and (sim.count == ref.count).all() and sim.best == ref.best
                     and sim.overflows == {k: ref.overflows[k] for k in sim.overflows})  # fmt: skip
        roms = paper_roms(c.distort)
        col = {"config": c.label, "strategy": c.params.strategy, "lanes": c.params.lanes, "distortion": c.distort,
               "sim_cycles_small": sim.cycles, "formula_small": cycles_per_frame(roms_s, c.params),
               "bit_identical_small": exact, "cycles": cycles_per_frame(roms, c.params)}  # fmt: skip
        if c.params.strategy == "speed":  # the same datapath with 4 lanes over rotations or sample points
            col["cycles_4_lanes"] = {sp: cycles_per_frame(roms, CoreParams("speed", 4, split=sp)) for sp in SPLITS}
        for what in ("xcup", "ecp5"):
            res = synth.cached(roms, c.params, what)
            if res is None and synth_missing:
                try:
                    res = synth.synthesize(roms, c.params, what, cache_dir=synth.TABLE1_DIR)
                except synth.ToolMissing as exc:
                    notes.append(str(exc))
                except RuntimeError as exc:
                    notes.append(f"{c.label} {what}: {str(exc)[:200]}")
            if res is None:
                notes.append(f"{c.label}: no cached {what} result (run with --synth)")
            col[what] = res
        fmax = (col["ecp5"] or {}).get("fmax_mhz")
        if col["ecp5"] is not None and fmax is None:
            notes.append(f"{c.label}: did not place and route on ECP5-85k ({col['ecp5'].get('pnr_error', '')[:120]})")
        col["clock_mhz"] = fmax
        col["time_ms"] = frame_ms(col["cycles"], fmax) if fmax else None
        col["time_ms_at_paper_clock"] = frame_ms(col["cycles"], PAPER["clock_mhz"][k])
        col["paper"] = {key: vals[k] for key, vals in PAPER.items()}
        cols.append(col)
    result = {"machine": machine(), "camera": "1928x1208", "search": "20 samples, +-15 deg / 1 deg, +-120 px / 5 px",
              "configs": cols, "notes": notes}  # fmt: skip
    if as_json:
        typer.echo(json_text(result, default=str))
        return

    def fmt(v, digits=0):
        return "-" if v is None else (f"{v:,.{digits}f}" if isinstance(v, float) else f"{v:,}")

    def ratio(a, b):
        return "" if a is None or not b else f" ({a / b:.2f}x)"

    t = Table(title="Search core in RTL (ours) beside Table 1 of Hiba et al. 2020 (paper), ours/paper in brackets")
    t.add_column("")
    for c in cols:
        t.add_column(c["config"], justify="right")
    t.add_row("cycles per frame (sim-checked formula)", *(fmt(c["cycles"]) for c in cols))
    t.add_row(
        "4 lanes: over rotations / over samples",
        *("/".join(fmt(v) for v in c["cycles_4_lanes"].values()) if "cycles_4_lanes" in c else "-" for c in cols),
    )
    t.add_row(
        "small search: sim = emulation, sim = formula",
        *(f"{c['bit_identical_small']}, {c['sim_cycles_small'] == c['formula_small']}" for c in cols),
    )
    t.add_row(
        "clock MHz: ours ECP5-85k / paper UltraScale+",
        *(f"{fmt(c['clock_mhz'], 1)} / {c['paper']['clock_mhz']:.0f}" for c in cols),
    )
    t.add_row(
        "ms per frame: ours at ECP5 clock / paper", *(f"{fmt(c['time_ms'], 3)} / {c['paper']['time_ms']}" for c in cols)
    )
    t.add_row("ms per frame: ours at the paper's clock",
              *(f"{fmt(c['time_ms_at_paper_clock'], 3)}{ratio(c['time_ms_at_paper_clock'], c['paper']['time_ms'])}"
                for c in cols))  # fmt: skip
    for key in ("LUT", "FF", "DSP", "BRAM_18K"):
        vals = [((c["xcup"] or {}).get("counts") or {}).get(key) for c in cols]
        cells = [f"{fmt(v)} / {c['paper'][key]:,}{ratio(v, c['paper'][key])}" for v, c in zip(vals, cols, strict=True)]
        t.add_row(f"{key}: ours xcup / paper", *cells)
    Console().print(t)
    Console().print(
        "Differences: ours is fixed point (formats/default.toml), theirs floating point from Vitis HLS; our\n"
        "pipeline evaluates one grid point per cycle (each pixel serves two candidates) while the HLS loop\n"
        "nest is slower; the frame memory is outside our core (theirs: 2 BRAM_18K); pre- and post-calculation\n"
        "(AHRS prior, winner's line) stay in the emulation, not in our counts; Yosys counts are pre-P&R\n"
        "estimates, Vivado's are post-implementation; our clock is from nextpnr on a Lattice ECP5, not UltraScale+."
    )
    for n in notes:
        Console().print(f"note: {n}")
