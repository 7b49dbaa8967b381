"""``horizon-bench bench``: performance measured side by side in one run, with the machine named."""

from __future__ import annotations

import json
import os
import platform
import statistics
import time

import cv2
import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    help="Measure speed on this machine (figures are ratios measured side by side).", no_args_is_help=True
)


def machine() -> dict:
    """What the figures ran on."""
    model = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"host": platform.node(), "cpu": model, "cores": os.cpu_count(), "python": platform.python_version()}


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm up (compilation, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


@app.command("detect")
def bench_detect(
    repeats: int = typer.Option(300, "--repeats", min=5, help="Timed runs per measurement (the median is reported)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
) -> None:
    """Gradient sampling at the paper's parameters on a 1928x1208 frame, on one core: with native
    distortion, without, and beside it the full-frame cv2.remap that undistortion would need."""
    from benchmark.synthetic import horizon_image
    from detector.base import FrameInput, make_detector
    from detector.undistort_search import undistort_image, undistort_maps
    from scenes.attitude import Attitude
    from scenes.calibration import Calibration
    from scenes.camera import Camera

    cv2.setNumThreads(1)
    # The paper's FPGA camera (AR0231, 1928x1208) behind a 60 deg lens with mild barrel distortion.
    cam = Camera.from_fov(1928, 1208, 60.0, -0.08, 0.02)
    cal = Calibration(cam)
    attitudes = [(0.0, 2.0 + 0.5 * i, -10.0 + 2.5 * i) for i in range(8)]
    images = [horizon_image(cam, Attitude(*a), seed=i) for i, a in enumerate(attitudes)]
    frames = [FrameInput(cal, y, p + 4.0, r - 4.0) for y, p, r in attitudes]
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
        typer.echo(json.dumps(result))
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
