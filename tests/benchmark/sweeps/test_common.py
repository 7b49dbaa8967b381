"""What the sweeps share: the grid expansion, the Pareto front over any number of objectives, the
progress adapter and the pydantic base of a sweep file."""

from __future__ import annotations

import math

import numpy as np
import pytest
from horizon_bench.benchmark.sweeps.common import SweepFile, grid_points, pareto_front
from horizon_bench.core.progress import Ticks
from pydantic import ValidationError


def test_grid_points_keep_the_keys_order_the_last_varying_fastest():
    assert grid_points({"b": [1, 2], "a": ["x", "y"]}) == [
        {"b": 1, "a": "x"}, {"b": 1, "a": "y"}, {"b": 2, "a": "x"}, {"b": 2, "a": "y"}]  # fmt: skip
    assert grid_points({"only": [3]}) == [{"only": 3}]


def test_pareto_front_in_two_and_three_objectives():
    assert pareto_front(np.array([1.0, 2.0, 3.0, 2.0]), np.array([5.0, 3.0, 4.0, 3.5])).tolist() == [
        True, True, False, False]  # fmt: skip
    # A point no worse in two objectives but better in the third stays on; a NaN keeps a point off.
    err, time, lut = [1.0, 1.0, 0.5, 0.2], [1.0, 1.0, 2.0, 0.1], [10.0, 5.0, 1.0, math.nan]
    assert pareto_front(err, time, lut).tolist() == [False, True, True, False]


def test_ticks_count_what_is_done_and_finish_at_the_total():
    seen = []
    ticks = Ticks(lambda *a: seen.append(a), "sweep x", 4)
    ticks()
    ticks(2)
    ticks.finish()
    assert seen == [("sweep x", 1, 4), ("sweep x", 3, 4), ("sweep x", 4, 4)]
    Ticks(None, "quiet", 1)()  # no progress: nothing to tell


def test_a_sweep_files_base_checks_the_name_and_refuses_unknown_keys():
    assert SweepFile(name="a-b.1").description == ""
    with pytest.raises(ValidationError, match="name"):
        SweepFile(name="../x")
    with pytest.raises(ValidationError, match="Extra inputs"):
        SweepFile(name="a", colour=1)
