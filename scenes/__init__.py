"""What is flown, and the geometry every other part shares. It imports only ``core`` of the
project (files, tables, errors; docs/design.md, "Layers"). Third-party dependencies: numpy, scipy,
pandas, pydantic (specs), PyYAML and tomli-w (calibration files), ahrs (the filter-in-the-loop
AHRS model) and OpenCV (the ground texture of the analytic images, ``scenes.synthetic``).

Public API: import from here; the submodules hold the implementation.
"""

from horizon_bench.scenes.attitude import Attitude, Mount, camera_down, world_down_in_camera, world_from_body
from horizon_bench.scenes.calibration import Calibration, load_calibration, save_calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import Earth, HorizonTruth, dip_angle, flat_horizon_line, sky_mask, true_horizon
from horizon_bench.scenes.horizon_curve import DistortedLine
from horizon_bench.scenes.lines import HorizonLine, wrap_deg
from horizon_bench.scenes.rig import Rig, side_by_side_rig

__all__ = [
    "Attitude",
    "Calibration",
    "Camera",
    "DistortedLine",
    "Earth",
    "HorizonLine",
    "HorizonTruth",
    "Mount",
    "Rig",
    "camera_down",
    "dip_angle",
    "flat_horizon_line",
    "load_calibration",
    "save_calibration",
    "side_by_side_rig",
    "sky_mask",
    "true_horizon",
    "world_down_in_camera",
    "world_from_body",
    "wrap_deg",
]
