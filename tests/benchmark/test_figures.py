"""The frame figure draws a detection from its table: the stored polyline, or, for a table made
elsewhere with the line only, the line's distorted image."""

import shutil

import numpy as np
from horizon_bench.benchmark.cli import run_cli
from horizon_bench.benchmark.figures import frame_figure
from horizon_bench.core import tables
from horizon_bench.scenes.sequence import read_sequence


def test_a_detection_table_without_polylines_is_drawn_from_its_lines(analytic_sequence, tmp_path):
    root = shutil.copytree(analytic_sequence, tmp_path / "seq")
    assert run_cli(["detect", str(root), "--detector", "gradient-sampling"]) == 0
    seq = read_sequence(root)
    frame, camera = int(seq.frames.frame.iloc[2]), str(seq.frames.camera.iloc[2])
    with_curve, found = frame_figure(seq, frame, camera, "gradient-sampling")
    assert found
    path = tables.detections_path(root, "gradient-sampling")
    table = tables.read_detections(path)
    tables.write_detections(path, table.drop(columns=["polyline_px"]))
    from_line, found = frame_figure(seq, frame, camera, "gradient-sampling")
    assert found
    tables.write_detections(path, table.assign(valid=False))
    without, found = frame_figure(seq, frame, camera, "gradient-sampling")
    assert not found

    def changed(x, y) -> int:
        return int(np.any(np.abs(x.astype(int) - y.astype(int)) > 8, axis=-1).sum())

    drawn = changed(with_curve, without)
    assert drawn > seq.calibration(camera).camera.width // 2  # a curve across the image
    assert changed(with_curve, from_line) <= 0.05 * drawn  # the same curve, drawn anew
