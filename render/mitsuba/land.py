"""The rich land's albedo as a Mitsuba texture: ``render.land_texture``'s three tiles combined by
its formula on the mesh's uv (one unit = the fields' period P, world x east and y north)."""

from __future__ import annotations

from horizon_bench.render.land_texture import WOODS_RGB, LandTiles


def land_texture(mi, tiles: LandTiles):
    """A ``mi.Texture`` of the albedo ``lerp(fields * detail_0, WOODS_RGB * detail_1, woods)``."""
    import drjit as dr

    def bitmap(values, period_m: float):
        scale = tiles.fields_m / period_m  # uv is in fields' periods; this layer repeats every period_m
        return mi.load_dict({"type": "bitmap", "bitmap": mi.Bitmap(values), "raw": True, "filter_type": "bilinear",
                             "wrap_mode": "repeat", "to_uv": mi.ScalarTransform3f().scale([scale, scale])})  # fmt: skip

    class LandTexture(mi.Texture):
        def __init__(self) -> None:
            super().__init__(mi.Properties())
            self.fields = bitmap(tiles.fields, tiles.fields_m)
            self.detail = bitmap(tiles.detail, tiles.detail_m)
            self.woods = bitmap(tiles.woods[..., None], tiles.woods_m)
            self.woods_rgb = mi.Color3f(*map(float, WOODS_RGB))

        def eval(self, si, active=True):
            g = self.detail.eval(si, active)
            w = self.woods.eval_1(si, active)
            return dr.lerp(self.fields.eval(si, active) * g[0], self.woods_rgb * g[1], w)

        def eval_1(self, si, active=True):
            return mi.luminance(self.eval(si, active))

        def mean(self):
            return float(tiles.fields.mean())

        def to_string(self):
            return "LandTexture[]"

    return LandTexture()
