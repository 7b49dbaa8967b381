import math

import cv2
import numpy as np
from horizon_bench.core.images import LUMA, read_image, read_mask
from horizon_bench.core.tables import write_frames
from horizon_bench.render import visibility
from horizon_bench.render.analytic import AnalyticRenderer
from horizon_bench.render.base import Pose
from horizon_bench.render.exposure import auto_ev
from horizon_bench.render.frame_output import develop_staged, read_staged, write_frame
from horizon_bench.render.sensor import expose, vignetting
from horizon_bench.scenes.attitude import world_down_in_camera, world_from_body
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import read_sequence, write_json
from horizon_bench.scenes.spec import CLEAN_LOOK, load_spec, parse_spec, with_overrides

CAMERA = {"response": "srgb", "exposure": "auto", "colour": "rgb", "bayer": "RGGB", "compression": "jpeg",
          "jpeg_quality": 85, "glare": 0.01, "bloom": 0.01}  # fmt: skip


def test_a_colour_camera_frame_is_stored_as_16_bit_rgb_and_checked_on_its_luminance(tmp_path):
    seq, spec, name, camera, out, g_cam = _one_item(tmp_path, CAMERA, (96, 72))
    dip = seq.earth().dip_rad(float(seq.frames.iloc[0]["altitude_m"]))
    record = write_frame(seq, spec, 0, name, None, out.rgb, out.sky, out.depth, g_cam, dip)
    stored = cv2.imread(str(tmp_path / record.image), cv2.IMREAD_UNCHANGED)
    assert stored.dtype == np.uint16 and stored.shape == (72, 96, 3)
    assert np.all(stored % 257 == 0)  # the decoded 8-bit JPEG, stored at 16 bits
    # The check made while rendering is the one `horizon-bench check` makes from the file (the
    # stored spec's tone curve undone), and it differs from one made on the code values.
    row = seq.frames.iloc[0].copy()
    row["image"], row["mask"] = record.image, record.mask
    assert visibility.measure_frame(seq, row).to_row() == record.visibility and record.visibility["horizon_seen"]
    image, mask = read_image(tmp_path / record.image), read_mask(tmp_path / record.mask)
    coded = visibility.measure(image, camera, g_cam, dip, mask)
    assert coded.edge_offset_px == record.visibility["coded_offset_px"] != record.visibility["edge_offset_px"]


def _one_item(tmp_path, sensor: dict, size: tuple[int, int] = (64, 48)):
    """A one-camera sequence of ``size`` (W, H) with ``sensor``'s fields, and its frame 0 rendered
    by the analytic renderer."""
    data = with_overrides(load_spec("paper-plains"), frames=1, resolution=size).model_dump(mode="python")
    data["rig"]["cameras"] = data["rig"]["cameras"][:1]
    data["rig"]["sensor"].update(sensor)
    spec = parse_spec(data)
    labels = make_labels(spec)
    tmp_path.mkdir(parents=True, exist_ok=True)
    write_frames(tmp_path / "frames.parquet", labels.frames)
    write_json(tmp_path / "sequence.json", sequence_meta(labels, {"name": "analytic", "version": "0"}))
    seq = read_sequence(tmp_path)
    row = seq.frames.iloc[0]
    name = str(row["camera"])
    r_wb = world_from_body(*(math.radians(row[c]) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
    mount = seq.true_mount(name)
    renderer = AnalyticRenderer(spec)
    camera = seq.calibration(name).camera
    out = renderer.render(Pose(0, name, np.array([row["north_m"], row["east_m"], -row["altitude_m"]]), r_wb, mount),
                          renderer.view(camera))  # fmt: skip
    return seq, spec, name, camera, out, world_down_in_camera(r_wb, mount.body_from_camera())


def test_an_unlagged_frame_is_exposed_by_expose_and_records_its_ev(tmp_path):
    raw = CLEAN_LOOK["sensor"]
    for sensor in (raw, {**raw, "exposure": "auto", "response": "srgb"}):
        seq, spec, name, camera, out, g_cam = _one_item(tmp_path / str(len(sensor)), sensor)
        record = write_frame(seq, spec, 0, name, None, out.rgb, out.sky, out.depth, g_cam, 0.0)
        s = spec.rig.sensor
        want = expose(out.rgb, camera, s, spec.seed, 0, name, None, out.sky)
        assert np.array_equal(cv2.imread(str(seq.root / record.image), cv2.IMREAD_UNCHANGED), want)
        lum = out.rgb @ LUMA
        ev = auto_ev(lum * vignetting(camera, s.vignetting), s) if s.exposure == "auto" else s.exposure_ev
        assert record.exposure_ev == ev and record.linear is None


def test_a_staged_frame_developed_at_its_meter_is_the_unlagged_frame(tmp_path):
    """Staging is lossless: developed at its own metered EV, a staged item is the unlagged one, byte for byte."""
    auto = {"exposure": "auto", "response": "srgb", "glare": 0.01}
    seq, spec, name, _, out, g_cam = _one_item(tmp_path / "auto", auto)
    plain = write_frame(seq, spec, 0, name, None, out.rgb, out.sky, out.depth, g_cam, 0.0)
    lag, lspec, *_ = _one_item(tmp_path / "lag", {**auto, "exposure_lag_s": 0.5})
    staged = write_frame(lag, lspec, 0, name, None, out.rgb, out.sky, out.depth, g_cam, 0.0)
    assert staged.image is None and staged.exposure_ev is None and not (lag.root / "images").exists()
    assert read_staged(lag.root / staged.linear) == staged
    metered = []
    done = develop_staged(lag, lspec, staged, lambda m: metered.append(m) or m)
    assert metered == [plain.exposure_ev] and done.exposure_ev == plain.exposure_ev
    assert done.image_sha256 == plain.image_sha256 and done.visibility == plain.visibility
    assert done.mask_sha256 == plain.mask_sha256 and done.linear is None
