"""The cloud deck (render.clouds) and both renderers' sky masks over it.

The renders are checked against a reference written here alone: each pixel centre's ray cut with
the two sheets of a flat earth in numpy, the opacity looked up where it crosses them.
"""

import functools
import math

import numpy as np
import pytest
from horizon_bench.core.errors import HorizonBenchError
from horizon_bench.render import clouds
from horizon_bench.render.blender.camera import BLENDER_FROM_NED
from horizon_bench.render.sky_band import COLUMNS
from horizon_bench.render.warp import overscan_for
from horizon_bench.scenes.attitude import world_from_body
from horizon_bench.scenes.labels import make_labels
from horizon_bench.scenes.spec import SkySpec, load_spec, parse_spec, with_overrides

TEXELS = 256  # a small tile: the field's statistics do not depend on its size


def _sky(kind: str, cover: float) -> SkySpec:
    return SkySpec(cloud_kind=kind, cloud_cover=cover)


def test_the_deck_is_fixed_by_the_seed():
    a = clouds.cloud_deck(_sky("cumulus", 0.4), 7, TEXELS)
    b = clouds.cloud_deck(_sky("cumulus", 0.4), 7, TEXELS)
    c = clouds.cloud_deck(_sky("cumulus", 0.4), 8, TEXELS)
    assert np.array_equal(a.opacity, b.opacity) and np.array_equal(a.base_albedo, b.base_albedo)
    assert np.abs(a.opacity - c.opacity).mean() > 0.1


@pytest.mark.parametrize("kind", sorted(clouds.KINDS))
@pytest.mark.parametrize("cover", [0.15, 0.5, 0.9, 1.0])
def test_cover_is_the_share_of_the_area_that_counts_as_cloud(kind, cover):
    deck = clouds.cloud_deck(_sky(kind, cover), 3, TEXELS)
    share = float((deck.opacity > clouds.SKY_OPACITY).mean())
    assert abs(share - cover) <= 2.0 / TEXELS**2, share
    assert deck.opacity.min() >= 0.0 and deck.opacity.max() <= 1.0
    # Thick cloud greys the base, never the top.
    assert np.all(deck.base_albedo <= deck.top_albedo + 1e-7)
    if cover < 1.0:
        assert deck.opacity.min() == 0.0  # the gaps are clear


def test_the_base_transmits_the_two_stream_share_of_the_light_on_the_top():
    # The two-stream diffuse transmission of a conservative layer: T = 1 / (1 + 3/4 (1 - g) tau).
    g = clouds.ASYMMETRY
    for tau in (0.0, 10.0, 60.0):
        assert math.isclose(float(clouds.diffuse_transmission(tau)), 1.0 / (1.0 + 0.75 * (1.0 - g) * tau))
    deck = clouds.cloud_deck(_sky("cumulus", 0.4), 7, TEXELS)
    thin, thick = clouds.diffuse_transmission(clouds.TAU_EDGE), clouds.diffuse_transmission(clouds.TAU_THICK)
    assert deck.transmission.max() <= thin + 1e-6 and deck.transmission.min() >= thick - 1e-6
    # Thicker cloud (a greyer base) lets less through.
    order = np.argsort(deck.base_albedo[..., 0].ravel(), kind="stable")
    assert np.all(np.diff(deck.transmission.ravel()[order]) >= -1e-6)
    assert deck.transmission.max() - deck.transmission.min() > 0.5 * (thin - thick)
    e = np.array([300.0, 250.0, 200.0])
    glow = clouds.underside_radiance(deck, e)
    assert glow.shape == (*deck.opacity.shape, 3)
    assert np.allclose(glow, deck.transmission[..., None] * e / math.pi, rtol=1e-6)


def test_no_cover_no_deck_and_the_top_above_the_base():
    assert clouds.cloud_deck(SkySpec(), 1) is None
    with pytest.raises(HorizonBenchError, match="cloud_top_m"):
        parse_spec({"name": "x", "sky": {"cloud_base_m": 2000.0, "cloud_top_m": 1500.0}})


def test_the_tile_repeats_without_a_seam():
    field = clouds.cloud_field("stratocumulus", 5, TEXELS)
    inner = np.abs(np.diff(field, axis=0)).mean()
    seam = np.abs(field[0] - field[-1]).mean()
    assert seam < 1.5 * inner, (seam, inner)


def _anisotropy(field: np.ndarray) -> float:
    """The ratio of the gradient's structure tensor's eigenvalues: 1 for round cells."""
    gy, gx = np.gradient(field)
    w = np.linalg.eigvalsh([[np.mean(gx * gx), np.mean(gx * gy)], [np.mean(gx * gy), np.mean(gy * gy)]])
    return float(w[1] / w[0])


def test_stratocumulus_lies_in_rolls_and_cumulus_in_round_cells():
    # Elongation 2 doubles the gradient across the rolls: about 4 in the squared ratio, less the
    # isotropic fine detail; the direction is seeded, so the eigenvalues measure it.
    assert _anisotropy(clouds.cloud_field("stratocumulus", 5, TEXELS)) > 2.0
    assert _anisotropy(clouds.cloud_field("cumulus", 5, TEXELS)) < 1.3


def test_a_sheet_lies_on_the_curved_earth_and_reaches_past_the_view():
    spec = with_overrides(load_spec("overcast"), frames=1)
    altitude = spec.sky.cloud_top_m
    verts, tris = clouds.sheet_mesh(spec, altitude)
    d = np.hypot(verts[:, 0], verts[:, 1])
    r = spec.world.model().effective_radius_m
    # The sphere of radius r + altitude about the earth's centre (r below the start), exactly.
    expected = np.sqrt((r + altitude) ** 2 - d**2) - r
    assert np.allclose(verts[:, 2], expected, atol=1e-3 * (1 + d / 1e4))  # float64 rounding at 300 km
    # Far enough that the highest flight's view of the sheet grazes it, or the haze hides it.
    top = clouds.MAX_ALTITUDE_M
    grazing = math.sqrt(altitude * (2 * r + altitude)) + math.sqrt(top * (2 * r + top))
    assert d.max() >= min(grazing, 10_000.0 * spec.sky.haze_visibility_km)
    assert tris.max() == len(verts) - 1


# -- the renders ----------------------------------------------------------------------------------
def _render_spec():
    """A soft-edged deck 600-900 m below a camera at 1500 m over a flat earth, looking 10 deg down."""
    data = with_overrides(load_spec("paper-plains"), frames=1, resolution=(96, 72)).model_dump(mode="python")
    data["world"] = {"earth": "flat"}
    data["terrain"].update(relief_height_m=0.0)
    data["flight"]["altitude_m"] = 1500.0
    data["seed"] = 2  # a deck with both cloud and wide soft edges below the camera
    data["sky"].update(cloud_cover=0.6, cloud_kind="overcast", cloud_base_m=600.0, cloud_top_m=900.0)
    cam = {**data["rig"]["cameras"][0], "k1": 0.0, "k2": 0.0, "mount": {"pitch_deg": -10.0}}
    data["rig"]["cameras"] = [cam]
    return parse_spec(data)


def _pose(spec):
    row = make_labels(spec).frames.iloc[0]
    r_wb = world_from_body(*(math.radians(row[c]) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
    return np.array([row.north_m, row.east_m, -row.altitude_m]), r_wb, spec.rig.cameras[0].mount.model()


def _pixel_rays(spec) -> tuple[np.ndarray, np.ndarray]:
    """The camera's position and every overscan pixel centre's ray direction (H, W, 3), z-up world."""
    pos, r_wb, mount = _pose(spec)
    over = overscan_for(spec.rig.cameras[0].camera())
    v, u = np.mgrid[0 : over.height, 0 : over.width].astype(float)
    d_cv = np.stack([(u - over.cx) / over.f, (v - over.cy) / over.f, np.ones_like(u)], -1)
    return BLENDER_FROM_NED @ pos, d_cv @ (BLENDER_FROM_NED @ r_wb @ mount.body_from_camera()).T


def _reference_sky(spec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pixel: sky by the rule (first sheet crossed with opacity above one half, or no ground
    ahead); whether the ray crossed a thinner cloud edge (0.1 < opacity <= 0.5) on its way to the
    ground; and whether every sheet it crossed is clearly clear or clearly cloud (the rule and any
    way of sampling the edge then agree)."""
    origin, d = _pixel_rays(spec)
    deck = clouds.cloud_deck(spec.sky, spec.seed)
    down = d[..., 2] < 0
    sky = ~down
    thin_crossed = np.zeros_like(sky)
    clear_cut = np.ones_like(sky)
    decided = ~down
    for z in (deck.top_m, deck.base_m):
        t = np.where(down, (z - origin[2]) / np.where(down, d[..., 2], -1.0), 0.0)
        alpha = clouds.tile_lookup(deck.opacity, deck.period_m, origin[0] + t * d[..., 0], origin[1] + t * d[..., 1])
        cloud = ~decided & (alpha > clouds.SKY_OPACITY)
        sky |= cloud
        thin_crossed |= ~decided & (alpha > 0.1) & ~cloud
        clear_cut &= decided | (alpha < 0.02) | (alpha > 0.98)
        decided |= cloud
    return sky, thin_crossed & ~sky, clear_cut


@functools.cache
def _masks() -> dict[str, np.ndarray]:
    from horizon_bench.render.blender.readback import SKY_DEPTH
    from horizon_bench.render.blender.scene import BlenderScene
    from horizon_bench.render.blender.scene import Quality as BlenderQuality
    from horizon_bench.render.mitsuba.scene import MitsubaScene
    from horizon_bench.render.mitsuba.scene import Quality as MitsubaQuality

    spec = _render_spec()
    pos, r_wb, mount = _pose(spec)
    over = overscan_for(spec.rig.cameras[0].camera())
    blender = BlenderScene(spec, BlenderQuality(samples=1))
    blender.set_camera(over)
    blender.set_pose(pos, r_wb, mount)
    b_depth = blender.render((0, "cam0"))[1]
    # The mask does not depend on the sky's radiance: a constant one spares the bake.
    sky = {"radiance": np.ones((32, 64, 3), np.float32), "path_radiance": np.ones((COLUMNS, 3), np.float32)}
    mitsuba = MitsubaScene(spec, sky, MitsubaQuality(samples=1))
    mitsuba.set_pose(pos, r_wb, mount)
    m_depth = mitsuba.render(over, (0, "cam0"))[1]
    return {"blender": b_depth > SKY_DEPTH, "mitsuba": m_depth <= 0.0}


@pytest.mark.slow  # a Blender and a Mitsuba render, 96x72, 1 sample
@pytest.mark.parametrize("renderer", ["blender", "mitsuba"])
def test_cloud_below_the_aircraft_is_sky_in_the_mask(renderer):
    sky_ref, _, clear_cut = _reference_sky(_render_spec())
    mask = _masks()[renderer]
    below = np.zeros_like(mask)
    below[40:] = True  # the horizon lies near row 20: these rows look down on the deck
    assert sky_ref[below].mean() > 0.3  # the case has teeth: much of the deck counts as sky
    assert clear_cut.mean() > 0.5
    assert (mask != sky_ref)[clear_cut].mean() < 0.02, (mask != sky_ref)[clear_cut].mean()
    assert mask[below].mean() > 0.3


@pytest.mark.slow
@pytest.mark.parametrize("renderer", ["blender", "mitsuba"])
def test_ground_seen_through_a_thin_cloud_edge_stays_ground(renderer):
    # Blender's labels pass exists for this: without it a camera path that bounced off a thin
    # edge wrote no label, which read as sky (render.blender.readback).
    _, thin, _ = _reference_sky(_render_spec())
    mask = _masks()[renderer]
    assert thin.sum() > 500
    assert (~mask[thin]).mean() > 0.98, (~mask[thin]).mean()


@pytest.mark.slow
def test_both_renderers_give_the_same_mask_over_clouds():
    _, _, clear_cut = _reference_sky(_render_spec())
    masks = _masks()
    assert (masks["blender"] != masks["mitsuba"])[clear_cut].mean() < 0.02


# -- the bases' light ------------------------------------------------------------------------------
def _overcast_above_spec():
    """A full deck 900 m above a camera at 300 m over a flat earth, looking 60 deg up, the haze
    thin enough (500 km) to leave the cloud's own light as it is."""
    data = with_overrides(load_spec("paper-plains"), frames=1, resolution=(64, 48)).model_dump(mode="python")
    data["world"] = {"earth": "flat"}
    data["terrain"].update(relief_height_m=0.0)
    data["flight"]["altitude_m"] = 300.0
    data["sky"].update(cloud_cover=1.0, cloud_kind="overcast", cloud_base_m=1200.0, cloud_top_m=1600.0,
                       haze_visibility_km=500.0)  # fmt: skip
    cam = {**data["rig"]["cameras"][0], "k1": 0.0, "k2": 0.0, "mount": {"pitch_deg": 60.0}}
    data["rig"]["cameras"] = [cam]
    return parse_spec(data)


def _base_transmission_seen(spec) -> np.ndarray:
    """Per overscan pixel: the deck's transmission where the pixel centre's ray meets the base."""
    origin, d = _pixel_rays(spec)
    deck = clouds.cloud_deck(spec.sky, spec.seed)
    assert np.all(d[..., 2] > 0.2)  # every ray rises to the base
    t = (deck.base_m - origin[2]) / d[..., 2]
    return clouds.tile_lookup(deck.transmission, deck.period_m, origin[0] + t * d[..., 0], origin[1] + t * d[..., 1])


@pytest.mark.slow  # a Blender and a Mitsuba render, 64x48, 16 samples
@pytest.mark.parametrize("renderer", ["blender", "mitsuba"])
def test_a_cloud_base_shines_with_the_light_diffused_through_it(renderer):
    # Seen from below, a full deck's base is its transmission times the light on its top over pi,
    # plus a little of the ground's light reflected (a dark ground under a grey base: under a tenth).
    # Lit only from below, as before, it came out at a small share of that.
    from horizon_bench.core.images import LUMA
    from horizon_bench.render.blender.scene import BlenderScene
    from horizon_bench.render.blender.scene import Quality as BlenderQuality
    from horizon_bench.render.mitsuba.scene import MitsubaScene
    from horizon_bench.render.mitsuba.scene import Quality as MitsubaQuality

    spec = _overcast_above_spec()
    pos, r_wb, mount = _pose(spec)
    over = overscan_for(spec.rig.cameras[0].camera())
    if renderer == "blender":
        scene = BlenderScene(spec, BlenderQuality(samples=16))
        scene.set_camera(over)
        scene.set_pose(pos, r_wb, mount)
        rgb = scene.render((0, "cam0"))[0]
        irradiance = scene.cloud_irradiance
    else:  # a uniform sky of radiance 1: E = pi, so the base shines with its transmission itself
        sky = {"radiance": np.ones((64, 128, 3), np.float32), "path_radiance": np.ones((COLUMNS, 3), np.float32)}
        scene = MitsubaScene(spec, sky, MitsubaQuality(samples=16))
        scene.set_pose(pos, r_wb, mount)
        rgb = scene.render(over, (0, "cam0"))[0]
        irradiance = np.full(3, math.pi)
    expected = _base_transmission_seen(spec) * float(np.asarray(irradiance) @ LUMA) / math.pi
    ratio = float(np.median((np.asarray(rgb) @ LUMA) / expected))
    assert 0.97 < ratio < 1.2, ratio
