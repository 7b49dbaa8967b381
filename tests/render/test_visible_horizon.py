"""The picture shows its horizon where the label puts it (Blender, small images).

The edge finder here is written for this test alone: per image column, the row step of largest
sky-minus-ground difference near the true curve, with a parabola through the peak. It shares no
code with the detectors or with ``render.visibility``, which it also checks.
"""

import math

import numpy as np
import pytest
from horizon_bench.core.images import read_image, read_mask
from horizon_bench.core.tables import write_frames
from horizon_bench.render import visibility
from horizon_bench.render.camera_response import tone_curve
from horizon_bench.render.dataset import RenderJob, render_pending
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.horizon import true_horizon
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import read_sequence, write_json
from horizon_bench.scenes.spec import load_spec, with_overrides

pytestmark = pytest.mark.slow  # a Blender render each

SIZE = (160, 120)


def _render(tmp_path, preset: str, cloud_cover: float = 0.0):
    spec = with_overrides(load_spec(preset), frames=1, resolution=SIZE)
    if cloud_cover:
        spec = spec.model_copy(update={"sky": spec.sky.model_copy(update={"cloud_cover": cloud_cover})})
    labels = make_labels(spec)
    write_frames(tmp_path / "frames.parquet", labels.frames)
    write_json(tmp_path / "sequence.json", sequence_meta(labels, {"name": "blender", "version": "test"}))
    render_pending(tmp_path, RenderJob(quality={"samples": 4}))
    return read_sequence(tmp_path)


def _linear(image: np.ndarray, response: str) -> np.ndarray:
    """The stored 16-bit image in linear light: the camera's forward curve, sampled finely and read
    backwards (np.interp), an inverse independent of render.camera_response.linear_signal."""
    x = np.linspace(0.0, 1.0, 100001)
    return np.interp(image.astype(float) / 65535.0, tone_curve(x, response), x)


def _column_edges(img: np.ndarray, curve: np.ndarray, reach: int = 8):
    """Per column the true curve crosses: (edge row - true row, mean sky - mean ground 2-4 rows out)."""
    h, w = img.shape
    offsets, contrasts = [], []
    for u in range(4, w - 4):
        near = np.abs(curve[:, 0] - u) < 0.5
        if not near.any():
            continue
        v_true = float(np.interp(u, curve[near, 0], curve[near, 1])) if near.sum() > 1 else float(curve[near, 1][0])
        top, bottom = math.floor(v_true) - reach, math.floor(v_true) + reach
        if top < 0 or bottom + 1 >= h:
            continue
        col = img[top : bottom + 2, u]
        step = col[:-1] - col[1:]  # step[i]: row top+i above minus the row below it
        i = int(np.argmax(step))
        edge = top + i + 0.5
        if 0 < i < len(step) - 1:
            a, b, c = step[i - 1], step[i], step[i + 1]
            if a - 2 * b + c < 0:
                edge += 0.5 * (a - c) / (a - 2 * b + c)
        offsets.append(edge - v_true)
        r = round(v_true)
        contrasts.append(col[r - 4 - top : r - 1 - top].mean() - col[r + 2 - top : r + 5 - top].mean())
    return np.array(offsets), np.array(contrasts)


def _mask_skyline(mask: np.ndarray) -> np.ndarray:
    """Per column whose top pixel is sky, (column, row halfway between its last sky pixel from the top
    and the ground below it): the skyline as the mask draws it."""
    ground = ~mask
    first = np.argmax(ground, axis=0)
    cols = np.flatnonzero(ground.any(axis=0) & mask[0])
    return np.stack([cols, first[cols] - 0.5], -1).astype(float)


# A cumulus deck above the aircraft (defaults 1500-2500 m): a cloudy sky must leave the step at the label. The hills are
# one world for the whole flight, and distant ridges stand above the geometric horizon: there the
# step lies at the skyline the mask records, and the picture check judges the frame there.
@pytest.mark.parametrize(("preset", "cloud_cover"), [("paper-plains", 0.0), ("sea", 0.0), ("hills", 0.5)])
def test_clear_air_step_lies_at_the_label_with_the_sky_brighter(tmp_path, preset, cloud_cover):
    seq = _render(tmp_path, preset, cloud_cover)
    for row in seq.frames.itertuples():
        cam = seq.calibration(row.camera).camera
        g = camera_down(Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg), seq.true_mount(row.camera))
        dip = math.radians(row.dip_deg)
        ridge = row.skyline_above_px > visibility.SKYLINE_MARGIN_PX
        assert ridge == (preset == "hills"), (row.camera, row.skyline_above_px)
        assert row.skyline_below_px <= visibility.SKYLINE_MARGIN_PX
        if ridge:
            curve = _mask_skyline(read_mask(seq.root / row.mask))
        else:
            curve = np.concatenate(true_horizon(cam, g, dip, spacing_px=0.25).polyline_px)
        # In linear light, where the scene puts the edge (the film curve's shoulder moves the steepest
        # point of a soft edge in code values; the check records that shift apart).
        linear = _linear(read_image(seq.root / row.image), seq.meta["spec"]["rig"]["sensor"]["response"])
        offsets, contrasts = _column_edges(linear, curve)
        assert len(offsets) > 0.8 * SIZE[0]
        assert abs(np.median(offsets)) <= 0.5, (row.camera, np.median(offsets))
        assert np.median(contrasts) >= 0.02, (row.camera, np.median(contrasts))
        # The pipeline's own measurement, stored at render time, says the same.
        tilt = math.cos(math.radians(row.gt_roll_deg))
        if ridge:
            assert abs(row.skyline_offset_px) <= 0.5 and row.skyline_step >= 0.02, row.skyline_offset_px
            continue
        assert row.horizon_seen
        assert row.horizon_contrast >= 0.02
        # Along the normal vs down the column: the same step, within a quarter pixel at this size.
        assert row.edge_offset_px == pytest.approx(np.median(offsets) * tilt, abs=0.25)
    judged = visibility.summary(seq, seq.frames)
    assert judged["failures"] == [] and judged["skyline_above"] == (len(seq.frames) if preset == "hills" else 0)


def test_dense_haze_is_flagged_and_its_edge_never_sits_above_the_label(tmp_path):
    seq = _render(tmp_path, "haze")
    f = seq.frames
    assert not f.horizon_seen.any()
    assert (f.edge_offset_px >= -0.5).all()
    # Below the label the haze still darkens the ground gradually, but there is no edge at it.
    assert (f.horizon_step < 0.01).all()
    assert visibility.summary(seq, f)["failures"] == []
