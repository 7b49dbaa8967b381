"""``render.mitsuba.sun_sky_path``: the sun as a light of its own lights a plane as the analytic
irradiance says, as Mitsuba's own path tracer does with the sun inside the map, with less noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mitsuba")

ALBEDO = 0.5


def _render(integrator_kind: str, spp: int) -> tuple[np.ndarray, np.ndarray]:
    """A diffuse plane under a smooth sky and a strong sun, seen straight down: the radiance image
    (H, W, 3) and the sky map's horizontal irradiance (3,)."""
    import mitsuba as mi
    from horizon_bench.render.mitsuba import choose_variant

    choose_variant(quiet=True)
    from horizon_bench.render.mitsuba.scene import ENVMAP_TO_WORLD
    from horizon_bench.render.mitsuba.sun_sky_path import SunSkyPath
    from horizon_bench.render.sky_band import horizontal_irradiance, sun_direction
    from horizon_bench.render.sun_disc import split_sun, texel_directions

    h, w = 256, 512
    dirs, solid = texel_directions(h, w)
    sky = np.stack([1.0 + 0.5 * np.maximum(dirs[..., 2], 0.0)] * 3, axis=-1)
    sun = sun_direction(35.0, 120.0)
    near = np.arccos(np.clip(dirs @ sun, -1.0, 1.0)) < math.radians(0.6)  # a disc of a few texels
    sky[near] += np.array([40.0, 36.0, 30.0]) / solid[np.nonzero(near)[0]].sum()  # flux 40 / 36 / 30

    def envmap(radiance):
        return {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(radiance, np.float32)),
                "to_world": mi.ScalarTransform4f(ENVMAP_TO_WORLD)}  # fmt: skip

    split = split_sun(sky, sun)
    plane = {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale(1e4),
             "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": ALBEDO}}}  # fmt: skip
    camera = {"type": "perspective", "fov": 30.0,
              "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 10], target=[0, 0, 0], up=[0, 1, 0]),
              "film": {"type": "hdrfilm", "width": 48, "height": 48, "rfilter": {"type": "box"}}}  # fmt: skip
    if integrator_kind == "sun-sky":
        scene = mi.load_dict({"type": "scene", "sky": envmap(split.sky), "plane": plane, "camera": camera})
        integrator = SunSkyPath(2, split.direction, split.irradiance, mi.load_dict(envmap(sky)))
    else:
        scene = mi.load_dict({"type": "scene", "sky": envmap(sky), "plane": plane, "camera": camera})
        integrator = mi.load_dict({"type": "path", "max_depth": 2})
    image = np.array(mi.render(scene, integrator=integrator, spp=spp, seed=3), np.float64)[..., :3]
    return image, horizontal_irradiance(sky)


@pytest.mark.slow  # two Mitsuba renders, 48x48
def test_the_plane_shines_with_the_analytic_irradiance_and_less_noise_than_with_the_sun_in_the_map():
    ours, irradiance = _render("sun-sky", 4)
    theirs, _ = _render("path", 4)
    expected = ALBEDO * irradiance / math.pi  # a Lambertian plane under the whole upper hemisphere
    np.testing.assert_allclose(ours.mean(axis=(0, 1)), expected, rtol=0.01)
    np.testing.assert_allclose(theirs.mean(axis=(0, 1)), expected, rtol=0.05)
    # The same plane everywhere: the spread between pixels is the renderers' noise alone.
    assert ours.std(axis=(0, 1)).max() < 0.2 * theirs.std(axis=(0, 1)).min()
