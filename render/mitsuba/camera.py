"""The calibrated camera itself as a Mitsuba sensor: rays through the distorted image's own pixels.

Through a pinhole overscan a distorted camera costs the rays of a larger image (4.1 times the
pixels for wide-fov's 122 deg lens, 1.25 for the paper's rig), which the warp then resamples.
This sensor traces the camera's pixels instead: film position (x, y) in [0, 1]^2 is the OpenCV
pixel (x W - 0.5, y H - 0.5), whose undistorted normalized coordinates come from
``scenes.camera.Camera.pixel_to_undistorted`` tabulated every half pixel and interpolated
bilinearly in the kernel. The table's error grows towards the corners of a wide lens and falls
with the image's size: at most 0.02 px at 64x48 and 0.001 px at 1280x960 for a 122 deg lens
(tests/render/test_mitsuba_camera.py, against OpenCV).

It runs in the vectorized (llvm) variants, where Mitsuba traces the Python code into its kernel
once; in ``scalar_rgb`` it would call Python per ray, so that variant keeps the overscan.
"""

from __future__ import annotations

import numpy as np
from horizon_bench.render.mitsuba import require_mitsuba
from horizon_bench.scenes.camera import Camera

mi = require_mitsuba()
import drjit as dr  # noqa: E402  (after mitsuba, whose variant the caller has set)

PLUGIN = "horizon_bench_calibrated_camera"
TABLE_STEPS = 2  # entries per pixel: the bilinear table's error falls with its square


def undistortion_table(camera: Camera) -> np.ndarray:
    """Undistorted normalized (x, y) every 1/TABLE_STEPS pixel from corner to corner,
    (TABLE_STEPS H + 1, TABLE_STEPS W + 1, 2) float32: entry (i, j) is the OpenCV pixel
    (j / TABLE_STEPS - 0.5, i / TABLE_STEPS - 0.5)."""
    n = TABLE_STEPS
    v, u = np.mgrid[0 : n * camera.height + 1, 0 : n * camera.width + 1].astype(float) / n - 0.5
    x, y = camera.pixel_to_undistorted(u, v)
    return np.stack([x, y], axis=-1).astype(np.float32)


class CalibratedCamera(mi.Sensor):
    """A sensor whose rays are the calibrated camera's; :meth:`configure` gives it the camera."""

    def __init__(self, props) -> None:
        super().__init__(props)
        self.table = None
        self.to_world = mi.Transform4f()

    def configure(self, camera: Camera) -> None:
        table = undistortion_table(camera)
        self.table = mi.Texture2f(mi.TensorXf(table), filter_mode=dr.FilterMode.Linear,
                                  wrap_mode=dr.WrapMode.Clamp)  # fmt: skip
        # Texel centres lie at (k + 0.5) / N: film position x sits at entry x W TABLE_STEPS.
        nx, ny = table.shape[1], table.shape[0]
        self.scale = mi.ScalarVector2f((nx - 1.0) / nx, (ny - 1.0) / ny)
        self.offset = mi.ScalarVector2f(0.5 / nx, 0.5 / ny)

    def set_to_world(self, matrix: np.ndarray) -> None:
        """The camera's pose in Mitsuba's camera convention (+z ahead, +x left, +y up); opaque, so
        the kernel compiled for the first frame serves every other."""
        to_world = mi.Transform4f(np.asarray(matrix, float).tolist())
        dr.make_opaque(to_world)
        self.to_world = to_world

    def sample_ray(self, time, wavelength_sample, position_sample, aperture_sample, active=True):
        wavelengths, weight = self.sample_wavelengths(dr.zeros(mi.SurfaceInteraction3f), wavelength_sample, active)
        xy = self.table.eval(mi.Point2f(position_sample * self.scale + self.offset))
        # OpenCV's camera looks along +z with x right and y down; Mitsuba's has x left and y up.
        d = self.to_world @ dr.normalize(mi.Vector3f(-xy[0], -xy[1], 1.0))
        return mi.Ray3f(self.to_world.translation(), d, time, wavelengths), weight

    def sample_ray_differential(self, time, wavelength_sample, position_sample, aperture_sample, active=True):
        ray, weight = self.sample_ray(time, wavelength_sample, position_sample, aperture_sample, active)
        return mi.RayDifferential3f(ray), weight

    def to_string(self) -> str:
        return "CalibratedCamera[]"


mi.register_sensor(PLUGIN, lambda props: CalibratedCamera(props))


def calibrated_sensor(camera: Camera, sampler: dict, pixel_format: str | None = "rgb") -> CalibratedCamera:
    """A :class:`CalibratedCamera` for ``camera`` with a box-filtered film of its size (``pixel_format``
    None: the film an AOV integrator's channels need)."""
    film = {"type": "hdrfilm", "width": camera.width, "height": camera.height, "rfilter": {"type": "box"}}
    if pixel_format is not None:
        film["pixel_format"] = pixel_format
    sensor = mi.load_dict({"type": PLUGIN, "film": film, "sampler": sampler})
    sensor.configure(camera)
    return sensor
