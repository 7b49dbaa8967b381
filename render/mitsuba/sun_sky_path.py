"""A path tracer that lights every vertex by the sun exactly and samples the sky for the rest.

Mitsuba's ``path`` integrator takes one light sample per vertex from the environment map, and with
the sun inside the map that sample is either the sun or the sky: the estimate of each shading
point jumps between a warm bright value and a blue dim one, the ground's colour speckle at 4
samples per pixel. Here the sun is a directional light held outside the scene (``render.sun_disc``
splits it off the baked map): each vertex with a non-specular BSDF adds the sun's term with one
shadow ray, and samples the remaining, smooth map with multiple importance sampling against the
BSDF, as ``path`` does. Camera rays that leave the scene see the map with the disc still in it.

For skies without cloud sheets: a sheet's gaps would need the transmission that ``volpath``
traces (``render.mitsuba.haze`` keeps that for cloudy skies).
"""

from __future__ import annotations

import numpy as np
from horizon_bench.render.mitsuba import require_mitsuba

mi = require_mitsuba()
import drjit as dr  # noqa: E402  (after mitsuba, whose variant the caller has set)


def _power_heuristic(pdf_a, pdf_b):
    a2, b2 = dr.square(pdf_a), dr.square(pdf_b)
    w = a2 / (a2 + b2)
    return dr.select(dr.isfinite(w), w, 0.0)


class SunSkyPath(mi.SamplingIntegrator):
    """Paths of at most ``max_depth`` vertices (Mitsuba's meaning: 1 sees the sky only, 2 adds
    direct light); the sun along the unit ``sun_dir`` (world, z up) with ``sun_irradiance`` (RGB,
    on a surface facing it); ``camera_sky`` the environment emitter camera rays see (the map with
    its disc), while the scene's own environment is the map without it."""

    def __init__(self, max_depth: int, sun_dir: np.ndarray, sun_irradiance: np.ndarray, camera_sky: mi.Emitter) -> None:
        super().__init__(mi.Properties())
        if int(max_depth) < 1:
            raise ValueError(f"max_depth = {max_depth}: the tracer unrolls its paths, give it 1 or more vertices")
        self.max_depth = int(max_depth)
        self.sun_dir = mi.Vector3f(*(float(c) for c in sun_dir))
        self.sun_irradiance = mi.Color3f(*(float(c) for c in sun_irradiance))
        self.camera_sky = camera_sky

    def sample(self, scene, sampler, ray, medium=None, active=True):
        return self.trace(scene, sampler, ray, active)[0], mi.Bool(active), []

    def trace(self, scene: mi.Scene, sampler: mi.Sampler, ray: mi.Ray3f, active: mi.Bool = True):
        """The radiance along ``ray`` (Color3f), the distance to its first hit (scene metres) and
        whether it hit anything."""
        ctx = mi.BSDFContext()
        ray, active = mi.Ray3f(ray), mi.Bool(active)
        radiance, throughput = mi.Color3f(0.0), mi.Color3f(1.0)
        prev_si, prev_pdf, prev_delta = dr.zeros(mi.SurfaceInteraction3f), mi.Float(1.0), mi.Bool(True)
        # A handful of vertices (2 by default: direct light): the loop unrolls into one kernel.
        for depth in range(self.max_depth):
            si = scene.ray_intersect(ray, active)
            escaped = active & ~si.is_valid()
            if depth == 0:
                first_t, first_hit = si.t, si.is_valid()
                radiance += self.camera_sky.eval(si, escaped)
            else:
                ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
                light_pdf = scene.pdf_emitter_direction(prev_si, ds, escaped & ~prev_delta)
                weight = dr.select(prev_delta, 1.0, _power_heuristic(prev_pdf, light_pdf))
                # A mirror's sun comes only from the map: its BSDF cannot be lit by the sun's term.
                sky = dr.select(prev_delta, self.camera_sky.eval(si, escaped), scene.environment().eval(si, escaped))
                radiance += throughput * weight * sky
            active &= si.is_valid()
            if depth + 1 == self.max_depth:
                break
            bsdf = si.bsdf(ray)
            lit = active & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            # The sun: exact, one shadow ray.
            f_sun = bsdf.eval(ctx, si, si.to_local(self.sun_dir), lit)
            sunlit = lit & ~scene.ray_test(si.spawn_ray(self.sun_dir), lit)
            radiance += dr.select(sunlit, throughput * f_sun * self.sun_irradiance, 0.0)
            # The sky: one light sample, weighted against the BSDF's own sampling.
            ds, sky_weight = scene.sample_emitter_direction(si, sampler.next_2d(lit), True, lit)
            f_sky, bsdf_pdf = bsdf.eval_pdf(ctx, si, si.to_local(ds.d), lit)
            sky = throughput * f_sky * sky_weight * _power_heuristic(ds.pdf, bsdf_pdf)
            radiance += dr.select(lit & (ds.pdf != 0.0), sky, 0.0)
            # On along the BSDF's sample.
            bs, bsdf_weight = bsdf.sample(ctx, si, sampler.next_1d(active), sampler.next_2d(active), active)
            throughput *= bsdf_weight
            prev_si, prev_pdf = si, bs.pdf
            prev_delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
            ray = si.spawn_ray(si.to_world(bs.wo))
            active &= dr.max(throughput) != 0.0
        return radiance, first_t, first_hit

    def aov_names(self):
        return []

    def to_string(self):
        return "SunSkyPath[]"
