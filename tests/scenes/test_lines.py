"""Lines in undistorted normalized coordinates, and where they cross a column of the ideal image."""

import numpy as np
import pytest
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.lines import ideal_row


def test_a_line_shifted_by_k_pixels_crosses_every_column_k_rows_lower():
    cam = Camera.from_fov(640, 480, 60.0, -0.2, 0.05)  # distortion plays no part in the ideal image
    d = 12.0 / cam.fy
    for u in (-0.5, cam.cx, 639.5):
        assert ideal_row(cam, 0.0, 1.0, d, u) - ideal_row(cam, 0.0, 1.0, 0.0, u) == pytest.approx(12.0)
    assert ideal_row(cam, 0.0, 1.0, 0.0, 10.0) == pytest.approx(cam.cy)


def test_a_tilted_line_rises_by_its_slope_and_a_vertical_one_has_no_row():
    cam = Camera.from_fov(640, 480, 60.0)
    nx, ny = np.sin(0.1), np.cos(0.1)  # rolled 0.1 rad: the row changes by -tan(0.1) per column
    rows = ideal_row(cam, nx, ny, 0.0, np.array([cam.cx, cam.cx + 100.0]))
    assert rows[1] - rows[0] == pytest.approx(-100.0 * np.tan(0.1) * cam.fy / cam.fx)
    assert not np.isfinite(ideal_row(cam, 1.0, 0.0, 0.0, 5.0))
