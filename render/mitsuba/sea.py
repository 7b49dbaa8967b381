"""The sea's whitecaps as a Mitsuba texture: ``render.wave_texture``'s foam tile near the camera,
its mean coverage far off, as Blender's water material draws them."""

from __future__ import annotations

from horizon_bench.render.wave_texture import SeaTile


def foam_weight(mi, tile: SeaTile, repeats: float, sharp_m: float):
    """A ``mi.Texture`` of the foam's share ``lerp(mean, tile, min(1, (sharp_m / d)^2))`` at the
    distance ``d`` (m) along the ray; the tile repeats ``repeats`` times per uv unit."""
    import drjit as dr

    mean = float(tile.foam.mean())

    class FoamWeight(mi.Texture):
        def __init__(self) -> None:
            super().__init__(mi.Properties())
            self.tile = mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(tile.foam[..., None]), "raw": True,
                                      "filter_type": "bilinear", "wrap_mode": "repeat",
                                      "to_uv": mi.ScalarTransform3f().scale([repeats, repeats])})  # fmt: skip

        def eval_1(self, si, active=True):
            near = dr.minimum(1.0, sharp_m * sharp_m / dr.maximum(si.t * si.t, 1e-6))
            return dr.lerp(mean, self.tile.eval_1(si, active), near)

        def eval(self, si, active=True):
            return mi.Color3f(self.eval_1(si, active))

        def mean(self):
            return mean

        def to_string(self):
            return "FoamWeight[]"

    return FoamWeight()
