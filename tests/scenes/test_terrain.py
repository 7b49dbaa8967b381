"""The hills are one world for the whole flight: the same height above the earth from every frame."""

import math

import numpy as np
import pytest
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.spec import load_spec
from horizon_bench.scenes.terrain import height_m, relief_z_m


def _height_above_sphere(point: np.ndarray, camera_en: np.ndarray, radius: float) -> np.ndarray:
    """Radial height above the earth of points (N, 3; east, north, up) drawn in the frame of a
    camera's tangent plane, whose sphere's centre lies ``radius`` below the camera's foot."""
    centre = np.array([camera_en[0], camera_en[1], -radius])
    return np.linalg.norm(point - centre, axis=1) - radius


@pytest.mark.parametrize("earth", [Earth("spherical", refraction=0.13), Earth("flat")])
def test_the_relief_at_a_world_point_is_the_same_in_every_frame(earth):
    spec = load_spec("hills")
    gen = np.random.default_rng(5)
    east, north = gen.uniform(-60e3, 60e3, (2, 2000))
    hills = height_m(spec.terrain, spec.seed, east, north)
    seen = []
    for camera_en in (np.array([0.0, 0.0]), np.array([2500.0, -4000.0])):  # two frames of a flight
        z = relief_z_m(hills, east, north, camera_en, earth)
        pts = np.stack([east, north, z], -1)
        if earth.kind == "flat":
            seen.append(z)
        else:
            seen.append(_height_above_sphere(pts, camera_en, earth.effective_radius_m))
    # Vertical drop against radial height differ by h (1 - cos theta): centimetres at 80 km.
    np.testing.assert_allclose(seen[0], hills, atol=0.05)
    np.testing.assert_allclose(seen[1], hills, atol=0.05)
    assert hills.max() > 250.0  # hills of the preset's full height (up to 360 m), not scaled down


def test_horizon_distance_is_the_tangent_length():
    earth = Earth("spherical", 6_371_000.0, 0.13)
    r = 6_371_000.0 / (1 - 0.13)
    assert earth.horizon_distance_m(250.0) == pytest.approx(math.sqrt((r + 250.0) ** 2 - r**2), rel=1e-12)
    assert Earth("flat").horizon_distance_m(250.0) == math.inf
