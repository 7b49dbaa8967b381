"""``bench score``'s measurement at a tiny size: every frame-camera pair scored, times apart."""

import math

from horizon_bench.benchmark.machine import machine
from horizon_bench.benchmark.perf.score import score_speed


def test_score_speed_scores_every_pair_of_both_cameras():
    r = score_speed(3)
    assert r["pairs"] == 6 and r["machine"] == machine()  # paper-plains has two cameras
    assert r["score_s"] > 0 and r["setup_s"] > 0
    # The detections are the AHRS prior: their errors are the prior's, finite and non-zero.
    assert all(math.isfinite(r[k]) and r[k] > 0 for k in ("roll_mae_deg", "pitch_mae_deg"))
