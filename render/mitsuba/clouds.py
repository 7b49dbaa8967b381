"""Mitsuba's cloud deck: ``render.clouds``' two sheets as meshes, and the labels pass that reads them.

Each sheet is a ``mask`` BSDF (the tile's opacity) over a two-sided white ``diffuse`` one (the
tile's albedo), the same surfaces as Blender's (``render.blender.clouds``). Both sheets are wound
to face down and carry an ``area`` emitter of ``render.clouds.underside_radiance`` times the
opacity (an emitter shines whatever the mask lets through), with a sampling weight of 0: no shadow
ray aims at a 300 km sheet whose light is a share of the sky's, which only added noise to the
ground; paths that meet it by chance still see it, as Blender's emission of the same. The top's
underside reflects nothing (black ``front``): from below it is the cloud's body, as in Blender. Mitsuba's depth AOV
stops at any surface, so the labels pass here walks each pixel-centre ray through the sheets: a
first hit on cloud of opacity above ``render.clouds.SKY_OPACITY`` labels the pixel as sky (depth
0, as a ray that hit nothing), a thinner edge lets the ray on to what lies behind.
"""

from __future__ import annotations

import numpy as np
from horizon_bench.render.clouds import SKY_OPACITY, CloudDeck, cloud_deck, sheets, underside_radiance
from horizon_bench.scenes.spec import SequenceSpec

MAX_CROSSINGS = 4  # two sheets, each crossed at most twice by a ray on a curved earth


def _tile(mi, values: np.ndarray):
    """A tile as a repeating bilinear texture over one uv unit (the mesh's uv is in tile periods)."""
    return mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(values, np.float32)), "raw": True,
                         "filter_type": "bilinear", "wrap_mode": "repeat"})  # fmt: skip


def cloud_shapes(mi, spec: SequenceSpec, irradiance_rgb: np.ndarray) -> tuple[dict, CloudDeck | None]:
    """The spec's cloud sheets as Mitsuba meshes by name (empty without cover), and the deck;
    ``irradiance_rgb`` (3,) is the sky's horizontal irradiance (``sky_band.horizontal_irradiance``)."""
    deck = cloud_deck(spec.sky, spec.seed)
    if deck is None:
        return {}, None
    shapes = {}
    glow = underside_radiance(deck, irradiance_rgb) * deck.opacity[..., None]
    for name, verts, tris, albedo in sheets(spec, deck):
        diffuse = mi.load_dict({"type": "diffuse", "reflectance": _tile(mi, albedo)})
        # Wound to face down (below): the base reflects the ground's light on both sides; the top,
        # seen from below only through a gap in the base, shows the diffused light alone there.
        sides = ({"bsdf": diffuse} if name == "clouds-base"
                 else {"front": {"type": "diffuse", "reflectance": 0.0}, "back": diffuse})  # fmt: skip
        bsdf = mi.load_dict({"type": "mask", "opacity": _tile(mi, deck.opacity[..., None]),
                             "bsdf": {"type": "twosided", **sides}})  # fmt: skip
        props = mi.Properties()
        props["bsdf"] = bsdf
        props["emitter"] = mi.load_dict({"type": "area", "radiance": _tile(mi, glow), "sampling_weight": 0.0})
        tris = tris[:, ::-1]  # an area emitter shines along the normal: down
        key = name.replace("-", "_")
        mesh = mi.Mesh(key, len(verts), len(tris), props=props, has_vertex_normals=False, has_vertex_texcoords=True)
        p = mi.traverse(mesh)
        p["vertex_positions"] = mi.Float(np.ascontiguousarray(verts, np.float32).ravel())
        p["faces"] = mi.UInt32(np.ascontiguousarray(tris, np.uint32).ravel())
        # uv in tile periods from the world's origin: the sheets never move.
        p["vertex_texcoords"] = mi.Float(np.ascontiguousarray(verts[:, :2] / deck.period_m, np.float32).ravel())
        p.update()
        shapes[key] = mesh
    return shapes, deck


class CloudHits:
    """Where camera rays stop among the cloud sheets: a hit on cloud counts where its opacity
    exceeds a threshold, a thinner one lets the ray on (the sheets are the only surfaces with an
    opacity: ``mask`` BSDFs)."""

    def __init__(self, mi, deck: CloudDeck) -> None:
        self.mi = mi
        self.opacity = _tile(mi, deck.opacity[..., None])

    def first_hit(self, scene, ray, threshold, active=True):
        """(distance, whether anything was hit, whether that is cloud) per ray: the first surface
        that is not cloud of opacity at most ``threshold`` (a number, or one per ray)."""
        import drjit as dr

        mi = self.mi
        ray = mi.Ray3f(ray)
        t, found, cloud = mi.Float(0.0), mi.Bool(False), mi.Bool(False)
        travelled = mi.Float(0.0)
        going = mi.Bool(active)
        for _ in range(MAX_CROSSINGS + 1):
            si = scene.ray_intersect(ray, going)
            hit = going & si.is_valid()
            on_cloud = hit & si.bsdf().has_attribute("opacity", hit)
            thin = on_cloud & (self.opacity.eval_1(si, on_cloud) <= threshold)
            stop = hit & ~thin
            t = dr.select(stop, travelled + si.t, t)
            found |= stop
            cloud |= stop & on_cloud
            travelled = dr.select(thin, travelled + si.t, travelled)
            ray = dr.select(thin, si.spawn_ray(ray.d), ray)
            going = thin
        return t, found, cloud


def cloud_labels(mi, deck: CloudDeck | None, labels):
    """The labels integrator: ``labels`` (Mitsuba's depth AOV) without clouds, else one whose
    depth is 0 (sky) where a ray's first hit counts as cloud by ``render.clouds.SKY_OPACITY``."""
    if deck is None:
        return labels
    import drjit as dr

    hits = CloudHits(mi, deck)

    class CloudLabels(mi.SamplingIntegrator):
        def __init__(self) -> None:
            super().__init__(mi.Properties())

        def sample(self, scene, sampler, ray, medium=None, active=True):
            t, found, cloud = hits.first_hit(scene, ray, SKY_OPACITY, active)
            return mi.Color3f(dr.select(found & ~cloud, t, 0.0)), mi.Bool(True), []

        def aov_names(self):
            return []

        def to_string(self):
            return "CloudLabels[]"

    return CloudLabels()
