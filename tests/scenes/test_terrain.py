"""Hills never rise above the camera's line of sight to the geometric horizon."""

import math

import numpy as np
import pytest
from horizon_bench.scenes.horizon import Earth
from horizon_bench.scenes.spec import load_spec
from horizon_bench.scenes.terrain import height_m, horizon_safe_scale


def _sightline_height(altitude: float, radius: float, d: np.ndarray) -> np.ndarray:
    """Height above the sphere, at arc distance ``d``, of the tangent ray from a camera at
    ``altitude``: plain vector geometry in the plane of the ray, independent of the module."""
    r = radius
    cam = np.array([0.0, r + altitude])
    t_len = math.sqrt((r + altitude) ** 2 - r * r)
    tangent = np.array([r * t_len / (r + altitude), r * r / (r + altitude)])  # the tangent point
    direction = (tangent - cam) / np.linalg.norm(tangent - cam)
    out = []
    for di in d:
        theta = di / r  # the ground point's angle from the camera's nadir
        ground_dir = np.array([math.sin(theta), math.cos(theta)])
        # Where the ray crosses the radial line through the ground point.
        a = np.array([direction, -ground_dir]).T
        s, rho = np.linalg.solve(a, -cam)
        out.append(rho - r if s > 0 else np.inf)
    return np.array(out)


@pytest.mark.parametrize("preset", ["hills", "paper-plains"])
def test_scaled_relief_stays_below_the_sightline_to_the_horizon(preset):
    spec = load_spec(preset)
    earth = spec.world.model()
    altitude = spec.flight.altitude_m
    d = np.linspace(10.0, 1.6 * earth.horizon_distance_m(altitude), 4000)
    rng = np.random.default_rng(3)
    bearing = rng.uniform(0, 2 * math.pi, d.size)
    hills = height_m(spec.terrain, spec.seed, d * np.sin(bearing), d * np.cos(bearing))
    scaled = hills * horizon_safe_scale(d, altitude, earth, spec.terrain.relief_height_m)
    sight = _sightline_height(altitude, earth.effective_radius_m, d)
    assert np.all(scaled <= 0.8 * sight + 1e-6)
    # Near the aircraft the hills keep their full height where the sightline allows it.
    if preset == "paper-plains":
        near = d < 2000.0
        np.testing.assert_allclose(scaled[near], hills[near])


def test_flat_earth_keeps_hills_below_the_camera():
    earth = Earth("flat")
    d = np.linspace(0.0, 1e5, 50)
    scale = horizon_safe_scale(d, 100.0, earth, 150.0)  # hills up to 300 m, camera at 100 m
    np.testing.assert_allclose(scale, 0.8 * 100.0 / 300.0)


def test_horizon_distance_is_the_tangent_length():
    earth = Earth("spherical", 6_371_000.0, 0.13)
    r = 6_371_000.0 / (1 - 0.13)
    assert earth.horizon_distance_m(250.0) == pytest.approx(math.sqrt((r + 250.0) ** 2 - r**2), rel=1e-12)
    assert Earth("flat").horizon_distance_m(250.0) == math.inf
