"""Frames without a horizon rendered by Blender and by Mitsuba: the steep-view preset's first two
frames, where the down camera sees only ground and the up camera only sky (tiny images)."""

import numpy as np
import pytest
from horizon_bench.core.images import read_image, read_mask
from horizon_bench.render import visibility
from horizon_bench.scenes.spec import load_spec, with_overrides

SIZE = (64, 48)


@pytest.mark.slow
@pytest.mark.parametrize("renderer", ["blender", "mitsuba"])
def test_sky_only_and_ground_only_frames_render_and_pass_the_picture_check(render_once, renderer):
    spec = with_overrides(load_spec("steep-view"), frames=2, resolution=SIZE)
    seq = render_once(f"{renderer}-no-horizon", spec, renderer, 1)
    f = seq.frames
    assert len(f) == 4 and not f["visible"].any()
    for row in f.itertuples():
        # The up camera looks 40 deg above the nose, the down camera 50 deg below: all sky, all ground.
        sky = row.camera == "up"
        mask = read_mask(seq.root / row.mask, SIZE)
        assert mask.all() if sky else not mask.any(), (row.camera, mask.mean())
        assert row.sky_fraction == (1.0 if sky else 0.0) == row.sky_fraction_analytic
        image = read_image(seq.root / row.image, SIZE)
        assert image.shape == SIZE[::-1] and np.ptp(image) > 0  # a picture, not a blank
        # Nothing to measure: no step, no skyline, and not counted as seen.
        assert np.isnan(row.horizon_contrast) and np.isnan(row.edge_offset_px) and not row.horizon_seen
        assert np.isnan(row.skyline_median_px)
    check = visibility.summary(seq, f)
    assert (check["rows"], check["horizon_in_frame"], check["measured"], check["failures"]) == (4, 0, 0, [])
