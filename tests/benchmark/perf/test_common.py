"""The benchmarks' shared pieces: the median timer, the frame cycle, a spec cut to one camera."""

import time

import numpy as np
import pytest
from horizon_bench.benchmark.perf.common import cycling, median_ms
from horizon_bench.detector.base import FrameInput
from horizon_bench.scenes.spec import first_camera, load_spec


def test_median_ms_warms_up_once_then_reports_the_median_of_the_timed_calls():
    pauses = iter([0.5, 0.001, 0.05, 0.001])  # the warm-up is slow and not counted
    calls = []

    def fn():
        calls.append(1)
        time.sleep(next(pauses))

    ms = median_ms(fn, 3)
    assert len(calls) == 4
    assert 1.0 <= ms < 40.0  # the middle of 1, 50 and 1 ms: one of the short pauses, not the warm-up


def test_cycling_detects_on_each_frame_in_turn():
    seen = []

    class Recorder:
        def detect(self, image, frame):
            seen.append((int(image[0, 0]), frame.ahrs_roll_deg))

    images = [np.full((2, 2), i) for i in range(3)]
    frames = [FrameInput(None, 0.0, 0.0, float(i)) for i in range(3)]
    call = cycling(Recorder(), images, frames)
    for _ in range(4):
        call()
    assert seen == [(1, 1.0), (2, 2.0), (0, 0.0), (1, 1.0)]


@pytest.mark.parametrize("preset", ["sea", "paper-plains"])
def test_first_camera_keeps_only_the_rigs_first_camera(preset):
    spec = load_spec(preset)
    one = first_camera(spec)
    assert [c.name for c in one.rig.cameras] == [spec.rig.cameras[0].name]
    assert one.model_copy(update={"rig": spec.rig}) == spec  # nothing else changes
