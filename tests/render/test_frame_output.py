import math

import cv2
import numpy as np
from horizon_bench.core.images import read_image
from horizon_bench.core.tables import write_frames
from horizon_bench.render import visibility
from horizon_bench.render.analytic import AnalyticRenderer
from horizon_bench.render.base import Pose
from horizon_bench.render.frame_output import write_frame
from horizon_bench.scenes.attitude import world_down_in_camera, world_from_body
from horizon_bench.scenes.labels import make_labels, sequence_meta
from horizon_bench.scenes.sequence import read_sequence, write_json
from horizon_bench.scenes.spec import load_spec, parse_spec, with_overrides

CAMERA = {"response": "srgb", "exposure": "auto", "colour": "rgb", "bayer": "RGGB", "compression": "jpeg",
          "jpeg_quality": 85, "glare": 0.01, "bloom": 0.01}  # fmt: skip


def test_a_colour_camera_frame_is_stored_as_16_bit_rgb_and_checked_on_its_luminance(tmp_path):
    data = with_overrides(load_spec("paper-plains"), frames=1, resolution=(96, 72)).model_dump(mode="python")
    data["rig"]["cameras"] = data["rig"]["cameras"][:1]
    data["rig"]["sensor"].update(CAMERA)
    spec = parse_spec(data)
    labels = make_labels(spec)
    write_frames(tmp_path / "frames.parquet", labels.frames)
    write_json(tmp_path / "sequence.json", sequence_meta(labels, {"name": "analytic", "version": "0"}))
    seq = read_sequence(tmp_path)
    row = seq.frames.iloc[0]
    name = str(row["camera"])
    r_wb = world_from_body(*(math.radians(row[c]) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
    mount = seq.true_mount(name)
    renderer = AnalyticRenderer(spec)
    camera = seq.calibration(name).camera
    position = np.array([row["north_m"], row["east_m"], -row["altitude_m"]])
    out = renderer.render(Pose(0, name, position, r_wb, mount), renderer.view(camera))
    g_cam = world_down_in_camera(r_wb, mount.body_from_camera())
    record = write_frame(seq, spec, 0, name, None, out.rgb, out.sky, out.depth, g_cam, 0.0)
    stored = cv2.imread(str(tmp_path / record.image), cv2.IMREAD_UNCHANGED)
    assert stored.dtype == np.uint16 and stored.shape == (72, 96, 3)
    assert np.all(stored % 257 == 0)  # the decoded 8-bit JPEG, stored at 16 bits
    # The check made while rendering is the one `horizon-bench check` makes from the file.
    again = visibility.measure(read_image(tmp_path / record.image), camera, g_cam, 0.0).to_row()
    assert again == record.visibility and record.visibility["horizon_seen"]
