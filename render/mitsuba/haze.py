"""Aerial perspective on camera rays, as an integrator around Mitsuba's path tracer.

Per sample, where the camera ray hits the ground at distance ``t``,

    L = L_ground T + L_path (1 - T),    T = exp(-t / visibility),

with ``L_path`` the corrected sky at the horizontal in the ray's azimuth (``render.sky_band``,
the same model as the Blender renderer's materials). Mixing per sample, before the pixel filter
averages them, keeps the sky's radiance out of the ground's haze at the horizon's edge pixels.
"""

from __future__ import annotations

import numpy as np
from horizon_bench.render.mitsuba import require_mitsuba

mi = require_mitsuba()
import drjit as dr  # noqa: E402  (after mitsuba, whose variant the caller has set)


class HazeIntegrator(mi.SamplingIntegrator):
    """A path tracer (``inner``) with haze mixed into the first hit."""

    def __init__(self, path_radiance: np.ndarray, visibility_m: float, inner: mi.SamplingIntegrator,
                 clouds=None) -> None:  # fmt: skip
        super().__init__(mi.Properties())
        # ``inner`` traces the light: ``render.mitsuba.sun_sky_path`` in a clear sky; with cloud
        # sheets (``clouds``, ``render.mitsuba.clouds.CloudHits``) ``volpath``, which lets the sun
        # through a sheet's gaps where a plain path tracer takes every sheet as opaque.
        self.inner = inner
        self.clouds = clouds
        # Columns at the centres of sky_band's azimuth layout: a texture repeating in u.
        rgb = np.ascontiguousarray(np.asarray(path_radiance, np.float32)[:, :3])
        self.path = mi.Texture1f(mi.TensorXf(rgb), filter_mode=dr.FilterMode.Linear, wrap_mode=dr.WrapMode.Repeat)
        self.inv_visibility = 1.0 / float(visibility_m)

    def sample(self, scene, sampler, ray, medium=None, active=True):
        if self.clouds is not None:  # the haze reaches a cloud with its opacity's probability, else what lies behind it
            t_hit, found, _ = self.clouds.first_hit(scene, ray, sampler.next_1d(active), active)
            L, valid, aovs = self.inner.sample(scene, sampler, ray, medium, active)
        elif hasattr(self.inner, "trace"):  # the clear sky's tracer knows its first hit
            L, t_hit, found = self.inner.trace(scene, sampler, ray, active)
            valid, aovs = mi.Bool(active), []
        else:  # Mitsuba's own path tracer (scalar_rgb): only the distance, from a preliminary intersection
            hit = scene.ray_intersect_preliminary(ray, True, active)
            t_hit, found = hit.t, hit.is_valid()
            L, valid, aovs = self.inner.sample(scene, sampler, ray, medium, active)
        # sky_band: azimuth atan2(y, x) = 2 pi (0.5 - u) in the z-up world.
        u = 0.5 - dr.atan2(ray.d.y, ray.d.x) * dr.inv_two_pi
        p = self.path.eval(mi.Point1f(u))
        path = mi.Color3f(p[0], p[1], p[2])
        t = dr.exp(-t_hit * self.inv_visibility)
        hazed = L * t + path * (1.0 - t)
        return dr.select(found, hazed, L), valid, aovs

    def aov_names(self):
        return []

    def to_string(self):
        return "HazeIntegrator[]"
