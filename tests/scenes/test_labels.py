import hashlib
import math

import numpy as np
import pandas as pd
import pytest

from scenes.attitude import Attitude, camera_down
from scenes.horizon import flat_horizon_line, sky_mask, true_horizon
from scenes.labels import make_labels
from scenes.lines import wrap_deg
from scenes.sequence import FRAME_COLUMNS
from scenes.spec import load_spec, with_overrides


def _small(name="paper-plains", **kw):
    return with_overrides(load_spec(name), frames=kw.pop("frames", 24), resolution=kw.pop("resolution", (80, 60)), **kw)


def _digest(frames: pd.DataFrame) -> str:
    return hashlib.sha256(pd.util.hash_pandas_object(frames, index=True).values.tobytes()).hexdigest()


def test_same_seed_same_table_other_seed_other_table():
    a = make_labels(_small()).frames
    b = make_labels(_small()).frames
    c = make_labels(_small(seed=7)).frames
    assert _digest(a) == _digest(b)
    assert _digest(a) != _digest(c)


def test_columns_and_paths():
    f = make_labels(_small()).frames
    assert set(FRAME_COLUMNS) <= set(f.columns)
    assert len(f) == 24 * 2 and list(f.camera.unique()) == ["cam0", "cam1"]
    assert f["image"].isna().all() and f["mask"].isna().all()
    np.testing.assert_allclose(f.t_s.unique(), np.arange(24) / 8.0)


def test_truth_uses_the_true_mount_and_sky_fraction_the_true_mask():
    spec = with_overrides(load_spec("hills"), frames=6, resolution=(64, 48))
    labels = make_labels(spec)
    for row in labels.frames.itertuples():
        cam = labels.rig[row.camera].camera
        g = camera_down(Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg), labels.true_mounts[row.camera])
        dip = math.radians(row.dip_deg)
        truth = true_horizon(cam, g, dip)
        assert row.gt_roll_deg == pytest.approx(truth.roll_deg, abs=1e-9)
        assert row.gt_pitch_deg == pytest.approx(truth.pitch_deg, abs=1e-9)
        assert row.sky_fraction == pytest.approx((sky_mask(cam, g, dip) == 255).mean())
        assert labels.true_mounts[row.camera] != labels.rig[row.camera].mount  # the tier's misalignment


def test_paper_like_tier_reproduces_the_papers_ahrs_horizon_error():
    # The AHRS-only horizon of paper-plains errs by about 4.01 deg in roll and 6.75 deg in pitch,
    # as the paper measured on real flights (tiny images: line errors do not depend on pixels).
    spec = with_overrides(load_spec("paper-plains"), resolution=(32, 24))
    labels = make_labels(spec)
    f = labels.frames
    prior = [
        flat_horizon_line(
            camera_down(Attitude(r.ahrs_yaw_deg, r.ahrs_pitch_deg, r.ahrs_roll_deg), labels.rig[r.camera].mount)
        )
        for r in f.itertuples()
    ]
    roll_err = np.abs(wrap_deg(np.array([p.roll_deg for p in prior]) - f.gt_roll_deg))[f.visible]
    pitch_err = np.abs(wrap_deg(np.array([p.pitch_deg for p in prior]) - f.gt_pitch_deg))[f.visible]
    assert roll_err.mean() == pytest.approx(4.01, abs=0.3)
    assert pitch_err.mean() == pytest.approx(6.75, abs=0.3)
