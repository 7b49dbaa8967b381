"""``bench score``: scoring the paper's test size (7,300 frame-camera pairs) from detections, one core."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.metrics import score_detections, summarize
from horizon_bench.detector.base import make_detector
from horizon_bench.detector.frames import detection_rows
from horizon_bench.render.create import create_or_open
from horizon_bench.scenes.spec import load_spec, with_overrides


def score_speed(frames: int) -> dict[str, Any]:
    """Seconds to score and summarize ``frames`` frames of paper-plains' two cameras (labels at
    1280x960, analytic truth) whose detections are the AHRS prior. Building them (``setup_s``)
    is not in ``score_s``; neither is compiling the kernels on the first ten rows."""
    spec = with_overrides(load_spec("paper-plains"), frames=frames)
    with tempfile.TemporaryDirectory(prefix="hb-bench-score-") as tmp:
        t_setup = time.perf_counter()
        seq, _ = create_or_open(Path(tmp), spec, None, None)
        det = make_detector("ahrs-only")
        cals = {c: seq.calibration(c) for c in seq.camera_names}
        no_pixels = np.empty((0, 0), np.uint16)  # the prior alone: the detector reads no image
        detections = pd.DataFrame(detection_rows(det, seq.frames.itertuples(index=False), lambda r: no_pixels, cals))
        setup_s = time.perf_counter() - t_setup
        score_detections(seq, detections.head(10))  # compile the kernels
        t0 = time.perf_counter()
        summary = summarize(score_detections(seq, detections))
        score_s = time.perf_counter() - t0
    return {"machine": machine(), "pairs": len(detections), "score_s": score_s, "setup_s": setup_s,
            "roll_mae_deg": summary["roll_mae_deg"], "pitch_mae_deg": summary["pitch_mae_deg"]}  # fmt: skip
