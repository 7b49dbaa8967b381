"""The sequence spec: one TOML file declares what is flown and how it is seen.

pydantic validates it; every error names the field, the value and the allowed range. The
resolved spec (defaults filled in) is stored in sequence.json, so a sequence records exactly what
made it.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from types import UnionType
from typing import Annotated, Any, Literal, TypeVar, Union, get_args, get_origin

from horizon_bench.core.errors import HorizonBenchError, InvalidParameterError
from horizon_bench.scenes.attitude import Mount
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import EARTH_RADIUS_M, Earth, EarthKind
from horizon_bench.scenes.presets import preset_names, preset_path
from horizon_bench.scenes.rig import Rig
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    ValidationError,
    model_serializer,
    model_validator,
)
from pydantic.fields import FieldInfo

# The named AHRS tiers (their parameters are in scenes.ahrs_model.TIERS); the one list of them.
AhrsTierName = Literal["good", "typical", "poor", "paper-like"]
AHRS_TIERS: tuple[str, ...] = get_args(AhrsTierName)


class SpecError(HorizonBenchError):
    """A spec file that does not validate; the message lists every bad field."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class WorldSpec(_Model):
    earth: EarthKind = "flat"
    radius_m: Annotated[float, Field(gt=1e5, le=1e8)] = EARTH_RADIUS_M
    refraction: Annotated[float, Field(ge=0.0, le=0.9)] = 0.0

    def model(self) -> Earth:
        return Earth(self.earth, self.radius_m, self.refraction)


class TerrainSpec(_Model):
    kind: Literal["plains", "hills", "sea", "urban-edge", "mixed"] = "plains"
    relief_height_m: Annotated[float, Field(ge=0.0, le=2000.0)] = 15.0
    relief_scale_m: Annotated[float, Field(gt=0.0, le=1e5)] = 800.0
    field_size_m: Annotated[float, Field(gt=1.0, le=5000.0)] = 150.0
    field_contrast: Annotated[float, Field(ge=0.0, le=1.0)] = 0.35
    sea_state: Annotated[int, Field(ge=0, le=9)] = 3
    building_density: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    building_height_m: Annotated[float, Field(ge=0.0, le=500.0)] = 12.0
    # "plain": fields of one flat tone each (the clean look); "rich": parcels, crop rows, hedges,
    # tracks, roads and woods at every scale an aerial camera resolves (render.land_texture).
    ground_detail: Literal["plain", "rich"] = "rich"
    # Trees as 3D geometry on the rich land's woods and hedgerows (render.vegetation); needs "rich".
    trees: bool = False
    # What covers the rich land's fields (render.land_texture): "summer" crops, pasture and soil, or
    # "snow", white fields with dark woods, hedges, fences and roads (brighter than a hazy horizon sky).
    land_cover: Literal["summer", "snow"] = "summer"
    # Farmsteads and villages as 3D geometry on the rich land's farmland (render.farmsteads); needs "rich".
    farmsteads: bool = False

    @model_validator(mode="after")
    def _farmsteads_on_rich_land(self) -> TerrainSpec:
        if self.farmsteads and self.ground_detail != "rich":
            raise ValueError(f'farmsteads = true needs ground_detail = "rich" (it is "{self.ground_detail}")')
        return self

    @model_validator(mode="after")
    def _trees_on_rich_land(self) -> TerrainSpec:
        if self.trees and self.ground_detail != "rich":
            raise ValueError(f'trees = true needs ground_detail = "rich" (it is "{self.ground_detail}")')
        if self.land_cover != "summer" and self.ground_detail != "rich":
            raise ValueError(f"land_cover = \"{self.land_cover}\" needs ground_detail = \"rich\" (it is"
                             f" \"{self.ground_detail}\")")  # fmt: skip
        return self

    @model_serializer(mode="wrap")
    def _without_default_cover(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # The default cover is left out of the dump, so every spec written before the field existed
        # keeps its resolved form: the same sequence (render.create), the same cached land tiles.
        data = handler(self)
        if self.land_cover == "summer":
            data.pop("land_cover", None)
        if not self.farmsteads:  # likewise: specs written before farmsteads existed keep their form
            data.pop("farmsteads", None)
        return data


class SkySpec(_Model):
    sun_elevation_deg: Annotated[float, Field(ge=-10.0, le=90.0)] = 35.0
    sun_azimuth_deg: Annotated[float, Field(ge=0.0, lt=360.0)] = 150.0
    aerosol_density: Annotated[float, Field(ge=0.0, le=10.0)] = 10.0
    haze_visibility_km: Annotated[float, Field(gt=0.05, le=500.0)] = 50.0
    cloud_cover: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    # A cloud layer between these altitudes above the datum (render/clouds.py); cover 0 has none.
    cloud_kind: Literal["cumulus", "stratocumulus", "overcast"] = "cumulus"
    cloud_base_m: Annotated[float, Field(ge=50.0, le=12_000.0)] = 1500.0
    cloud_top_m: Annotated[float, Field(ge=50.0, le=15_000.0)] = 2500.0

    @model_validator(mode="after")
    def _cloud_layer(self) -> SkySpec:
        if self.cloud_top_m <= self.cloud_base_m:
            raise ValueError(f"cloud_top_m ({self.cloud_top_m:g}) must be above cloud_base_m ({self.cloud_base_m:g})")
        return self


class SensorSpec(_Model):
    bit_depth: Literal[8, 10, 12, 14, 16] = 12
    exposure_ev: Annotated[float, Field(ge=-20.0, le=20.0)] = -4.5
    full_well_e: Annotated[float, Field(gt=100.0, le=1e6)] = 10_000.0
    read_noise_e: Annotated[float, Field(ge=0.0, le=1000.0)] = 5.0
    vignetting: Annotated[float, Field(ge=0.0, le=1.0)] = 0.05
    # The camera beyond a raw linear sensor (render/sensor.py). The defaults are REALISTIC_LOOK's
    # colour camera, calibrated against real footage; RAW_MONO / CLEAN_LOOK below is the raw sensor.
    # Tone curve of the ISP (render/camera_response.py); ``gamma`` is the "gamma" curve's exponent.
    response: Literal["linear", "srgb", "gamma", "film"] = "film"
    gamma: Annotated[float, Field(ge=1.0, le=5.0)] = 2.2
    # "auto": the frame's own meter (render/exposure.py) sets the EV within [auto_min_ev, auto_max_ev].
    exposure: Literal["fixed", "auto"] = "auto"
    metering: Literal["centre-weighted", "percentile"] = "percentile"
    meter_percentile: Annotated[float, Field(ge=1.0, le=100.0)] = 95.0
    meter_target: Annotated[float, Field(gt=0.0, le=1.0)] = 0.55  # linear share of full scale
    auto_min_ev: Annotated[float, Field(ge=-20.0, le=20.0)] = -20.0
    auto_max_ev: Annotated[float, Field(ge=-20.0, le=20.0)] = 20.0
    # With "auto": the EV follows the meter with this time constant (s) across frames, as a camera's
    # auto-exposure does (render/exposure_lag.py); 0: each frame exposed from its own meter alone.
    exposure_lag_s: Annotated[float, Field(ge=0.0, le=60.0)] = 0.0
    # An RGB sensor, optionally behind a Bayer mosaic demosaiced by OpenCV (render/bayer.py); "mono"
    # with a mosaic stores the luminance of the demosaiced colour image.
    colour: Literal["mono", "rgb"] = "rgb"
    bayer: Literal["none", "RGGB", "BGGR", "GRBG", "GBRG"] = "RGGB"
    # Edge-aware demosaicing moves the horizon's step 0.1-0.2 px less towards the ground than bilinear.
    demosaic: Literal["bilinear", "edge-aware"] = "edge-aware"
    # The camera's encoder on the 8-bit image, decoded back (render/compression.py).
    compression: Literal["none", "jpeg", "h264"] = "jpeg"
    jpeg_quality: Annotated[int, Field(ge=1, le=100)] = 90
    h264_crf: Annotated[int, Field(ge=0, le=51)] = 23
    # The sun's light the lens spreads around its image (render/glare.py): shares of its energy in a
    # Gaussian core (bloom, sigma bloom_px) and a power-law halo (glare, (1 + r / glare_px)^-glare_power).
    bloom: Annotated[float, Field(ge=0.0, le=0.5)] = 0.0
    bloom_px: Annotated[float, Field(gt=0.0, le=100.0)] = 2.0
    glare: Annotated[float, Field(ge=0.0, le=0.5)] = 0.0
    glare_px: Annotated[float, Field(gt=0.0, le=500.0)] = 4.0
    glare_power: Annotated[float, Field(gt=2.0, le=8.0)] = 3.0
    sun_to_sky: Annotated[float, Field(ge=1.0, le=1e8)] = 1.5e5  # sun disc radiance / the frame's median sky
    # The ISP's local tone mapping (render/local_tone.py): share of the large-scale log contrast to mid
    # grey it removes, detail kept; 0: none.
    local_tone: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0

    @property
    def spreads_sun(self) -> bool:
        """Does the camera spread the sun's light around its image (bloom or glare)?"""
        return self.bloom + self.glare > 0.0

    @model_validator(mode="after")
    def _auto_limits(self) -> SensorSpec:
        if self.auto_min_ev > self.auto_max_ev:
            raise ValueError(f"auto_min_ev ({self.auto_min_ev}) must be at most auto_max_ev ({self.auto_max_ev})")
        if self.exposure_lag_s > 0.0 and self.exposure != "auto":
            raise ValueError(f"exposure_lag_s ({self.exposure_lag_s}) needs exposure = 'auto' (a fixed one has no lag)")
        return self

    @model_serializer(mode="wrap")
    def _without_default_local_tone(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # No local tone mapping is left out of the dump, so every spec written before the field
        # existed keeps its resolved form: the same sequence (render.create).
        data = handler(self)
        if self.local_tone == 0.0:
            data.pop("local_tone", None)
        return data


class MountSpec(_Model):
    yaw_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0
    pitch_deg: Annotated[float, Field(ge=-90.0, le=90.0)] = 0.0
    roll_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0

    def model(self) -> Mount:
        return Mount(self.yaw_deg, self.pitch_deg, self.roll_deg)


class CameraSpec(_Model):
    """One camera: either ``hfov_deg`` (square pixels, centred principal point) or fx/fy/cx/cy."""

    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]{1,32}$")]
    width: Annotated[int, Field(ge=16, le=16384)] = 1280
    height: Annotated[int, Field(ge=16, le=16384)] = 960
    hfov_deg: Annotated[float, Field(gt=1.0, lt=179.0)] | None = None
    fx: Annotated[float, Field(gt=0.0)] | None = None
    fy: Annotated[float, Field(gt=0.0)] | None = None
    cx: float | None = None
    cy: float | None = None
    k1: Annotated[float, Field(ge=-2.0, le=2.0)] = 0.0
    k2: Annotated[float, Field(ge=-2.0, le=2.0)] = 0.0
    mount: MountSpec = MountSpec()

    @model_validator(mode="after")
    def _intrinsics(self) -> CameraSpec:
        explicit = [self.fx, self.fy, self.cx, self.cy]
        if self.hfov_deg is None and any(v is None for v in explicit):
            raise ValueError("give either hfov_deg or all of fx, fy, cx, cy")
        if self.hfov_deg is not None and any(v is not None for v in explicit):
            raise ValueError("give either hfov_deg or fx/fy/cx/cy, not both")
        self.camera()  # the camera model's own checks: principal point, folding distortion
        return self

    def camera(self) -> Camera:
        if self.hfov_deg is not None:
            return Camera.from_fov(self.width, self.height, self.hfov_deg, self.k1, self.k2)
        return Camera(self.width, self.height, self.fx, self.fy, self.cx, self.cy, self.k1, self.k2)


class RigSpec(_Model):
    cameras: Annotated[list[CameraSpec], Field(min_length=1, max_length=8)]
    sensor: SensorSpec = SensorSpec()

    @model_validator(mode="after")
    def _unique(self) -> RigSpec:
        names = [c.name for c in self.cameras]
        if len(set(names)) != len(names):
            raise ValueError(f"camera names must be unique, got {names}")
        return self

    def model(self) -> Rig:
        return Rig(tuple(Calibration(c.camera(), c.mount.model(), c.name) for c in self.cameras))


class SegmentSpec(_Model):
    """One piece of the flight plan. ``bank_deg`` > 0 turns right; ``climb_mps`` > 0 climbs."""

    kind: Literal["straight", "turn", "climb", "s-turn"]
    duration_s: Annotated[float, Field(gt=0.0, le=36000.0)]
    bank_deg: Annotated[float, Field(ge=-75.0, le=75.0)] = 0.0
    climb_mps: Annotated[float, Field(ge=-30.0, le=30.0)] = 0.0
    period_s: Annotated[float, Field(gt=1.0, le=3600.0)] = 30.0

    @model_validator(mode="after")
    def _consistent(self) -> SegmentSpec:
        if self.kind in ("turn", "s-turn") and self.bank_deg == 0.0:
            raise ValueError(f"a {self.kind} segment needs a non-zero bank_deg")
        if self.kind == "climb" and self.climb_mps == 0.0:
            raise ValueError("a climb segment needs a non-zero climb_mps (negative descends)")
        return self


class TurbulenceSpec(_Model):
    """Band-limited random attitude rates (deg/s, 1 sigma) below ``bandwidth_hz``."""

    roll_rate_dps: Annotated[float, Field(ge=0.0, le=100.0)] = 2.0
    pitch_rate_dps: Annotated[float, Field(ge=0.0, le=100.0)] = 1.0
    yaw_rate_dps: Annotated[float, Field(ge=0.0, le=100.0)] = 0.5
    bandwidth_hz: Annotated[float, Field(gt=0.01, le=20.0)] = 1.5
    # Perturbations relax back to the flight plan with this time constant (s).
    recovery_s: Annotated[float, Field(gt=0.1, le=600.0)] = 2.0


class FlightSpec(_Model):
    altitude_m: Annotated[float, Field(ge=30.0, le=3000.0)] = 250.0
    speed_mps: Annotated[float, Field(ge=5.0, le=120.0)] = 25.0
    heading_deg: Annotated[float, Field(ge=0.0, lt=360.0)] = 0.0
    trim_pitch_deg: Annotated[float, Field(ge=-10.0, le=15.0)] = 2.0
    transition_s: Annotated[float, Field(ge=0.1, le=60.0)] = 3.0
    imu_rate_hz: Annotated[float, Field(ge=100.0, le=2000.0)] = 200.0
    segments: Annotated[list[SegmentSpec], Field(min_length=1)] = [SegmentSpec(kind="straight", duration_s=60.0)]
    turbulence: TurbulenceSpec = TurbulenceSpec()


class AxisErrorSpec(_Model):
    """Output-level error of one AHRS angle, degrees: bias + Gauss-Markov drift + white noise."""

    bias_deg: Annotated[float, Field(ge=-30.0, le=30.0)] = 0.0
    drift_sigma_deg: Annotated[float, Field(ge=0.0, le=30.0)] = 0.0
    drift_tau_s: Annotated[float, Field(gt=0.01, le=1e5)] = 30.0
    noise_deg: Annotated[float, Field(ge=0.0, le=30.0)] = 0.0


class SensorGradeSpec(_Model):
    """IEEE-style IMU noise terms and the magnetometer noise for the filter-in-the-loop model."""

    gyro_arw_dps_rthz: Annotated[float, Field(ge=0.0, le=10.0)] = 0.01
    gyro_bias_instability_dph: Annotated[float, Field(ge=0.0, le=3600.0)] = 10.0
    gyro_rrw_dps_per_s_rthz: Annotated[float, Field(ge=0.0, le=1.0)] = 1e-4
    gyro_bias_tau_s: Annotated[float, Field(gt=0.1, le=1e5)] = 100.0
    accel_vrw_mps2_rthz: Annotated[float, Field(ge=0.0, le=10.0)] = 0.002
    accel_bias_mps2: Annotated[float, Field(ge=0.0, le=10.0)] = 0.02
    mag_noise_ut: Annotated[float, Field(ge=0.0, le=100.0)] = 0.3


class AhrsSpec(_Model):
    """The prior a detector gets. ``tier`` picks a named parameter set; fields given here override it."""

    tier: Literal[AhrsTierName, "custom"] = "typical"
    model: Literal["output", "filter"] = "output"
    roll: AxisErrorSpec | None = None
    pitch: AxisErrorSpec | None = None
    yaw: AxisErrorSpec | None = None
    latency_s: Annotated[float, Field(ge=0.0, le=2.0)] | None = None
    misalignment: MountSpec | None = None
    filter: Literal["ekf", "mahony", "madgwick"] = "ekf"
    sensors: SensorGradeSpec | None = None


class SequenceSpec(_Model):
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")] = "sequence"
    description: str = ""
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0
    frames: Annotated[int, Field(ge=1, le=1_000_000)] = 100
    frame_rate_hz: Annotated[float, Field(gt=0.0, le=1000.0)] = 8.0
    world: WorldSpec = WorldSpec()
    terrain: TerrainSpec = TerrainSpec()
    sky: SkySpec = SkySpec()
    rig: RigSpec = RigSpec(cameras=[CameraSpec(name="cam0", hfov_deg=60.0)])
    flight: FlightSpec = FlightSpec()
    ahrs: AhrsSpec = AhrsSpec()

    @model_validator(mode="after")
    def _rates(self) -> SequenceSpec:
        ratio = self.flight.imu_rate_hz / self.frame_rate_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"flight.imu_rate_hz ({self.flight.imu_rate_hz:g}) must be a whole multiple of"
                f" frame_rate_hz ({self.frame_rate_hz:g}) so that frames fall on IMU samples"
            )
        return self

    @property
    def duration_s(self) -> float:
        return (self.frames - 1) / self.frame_rate_hz

    def resolved(self) -> dict[str, Any]:
        """The spec with every default filled in, as plain data (for sequence.json); the serializers
        of ``TerrainSpec`` and ``SensorSpec`` leave out ``land_cover``, ``farmsteads`` and
        ``local_tone`` at their defaults, so that older sequences keep their identity."""
        return self.model_dump(mode="json")


def _unwrap(t: Any, limits: list) -> Any:
    """``t`` without ``Annotated`` and ``| None``; the constraints met on the way go to ``limits``."""
    while True:
        if get_origin(t) is Annotated:
            t, *extra = get_args(t)
            limits += [m for e in extra for m in (e.metadata if isinstance(e, FieldInfo) else [e])]
        elif get_origin(t) in (Union, UnionType) and len(kept := [a for a in get_args(t) if a is not type(None)]) == 1:
            t = kept[0]
        else:
            return t


def _type_at(model: type[BaseModel] | None, loc: tuple, limits: list) -> Any:
    """The annotated type at ``loc`` inside ``model`` (its constraints into ``limits``); None where the
    path leaves what the annotations say."""
    t: Any = model
    for part in loc:
        t = _unwrap(t, [])
        if isinstance(t, type) and issubclass(t, BaseModel) and part in t.model_fields:
            field = t.model_fields[part]
            t, limits[:] = field.annotation, list(field.metadata)
        elif (get_origin(t) is list and isinstance(part, int)) or get_origin(t) is dict:
            t, limits[:] = get_args(t)[-1], []
        else:
            return None
    return _unwrap(t, limits)


_BOUNDS = {"ge": ">=", "gt": ">", "le": "<=", "lt": "<"}


def _allowed(model: type[BaseModel] | None, err: dict) -> str:
    """What the model allows where ``err`` lies, as far as pydantic's message does not say it: the
    keys of the table that holds an unknown one, or the range of a value of the wrong type."""
    limits: list = []
    if err["type"] == "extra_forbidden":
        parent = _type_at(model, tuple(err["loc"][:-1]), limits)
        if isinstance(parent, type) and issubclass(parent, BaseModel):
            return f"; allowed keys: {', '.join(parent.model_fields)}"
    elif err["type"].endswith(("_type", "_parsing")) and _type_at(model, tuple(err["loc"]), limits) is not None:
        bounds = [f"{op} {getattr(m, k)}" for m in limits for k, op in _BOUNDS.items() if hasattr(m, k)]
        if bounds:
            return f" ({', '.join(bounds)})"
    return ""


def format_validation_error(exc: ValidationError, source: str, model: type[BaseModel] | None = None) -> str:
    """One line naming every bad field, its value and what is allowed (with ``model``, the one
    validated: the keys allowed beside an unknown one and the range of a value of the wrong type)."""
    parts = []
    for err in exc.errors():
        error = (err.get("ctx") or {}).get("error")
        if isinstance(error, InvalidParameterError) and error.field.isidentifier():
            # A validator's own error names a key: say it under the table that holds it.
            parent = [str(p) for p in err["loc"]]
            if parent and parent[-1] == error.field:
                parent.pop()
            parts.append(".".join([*parent, str(error)]))
            continue
        where = ".".join(str(p) for p in err["loc"]) or "(spec)"
        value = err.get("input")
        shown = "" if isinstance(value, dict | list) else f" = {value!r}"
        msg = err["msg"].removeprefix("Value error, ")
        parts.append(f"{where}{shown}: {msg}{_allowed(model, err)}")
    return f"{source}: " + "; ".join(parts)


def parse_spec(data: dict[str, Any], source: str = "<spec>") -> SequenceSpec:
    """Validate spec data; a :class:`SpecError` lists every bad field with its value and range."""
    try:
        return SequenceSpec.model_validate(data)
    except ValidationError as exc:
        raise SpecError(format_validation_error(exc, source)) from None
    except InvalidParameterError as exc:
        raise SpecError(f"{source}: {exc}") from None


Model = TypeVar("Model", bound=BaseModel)


def load_toml_model(
    path: str | Path, model: type[Model], what: str, error: type[HorizonBenchError] = HorizonBenchError
) -> tuple[Model, bytes]:
    """Read the TOML file at ``path`` and validate it as ``model``; returns the model and the file's bytes.

    Every failure raises ``error`` with one line naming the file: it is missing (``no such WHAT
    file``), it is not TOML, or it does not validate (every bad field, its value and what is allowed).
    """
    p = Path(path)
    if not p.is_file():
        raise error(f"{p}: no such {what} file")
    raw = p.read_bytes()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{p}: malformed TOML: {exc}") from None
    try:
        return model.model_validate(data), raw
    except ValidationError as exc:
        raise error(format_validation_error(exc, str(p), model)) from None
    except InvalidParameterError as exc:
        raise error(f"{p}: {exc}") from None


def load_spec_file(path: str | Path) -> SequenceSpec:
    """Read and validate a spec TOML file."""
    return load_toml_model(path, SequenceSpec, "spec", SpecError)[0]


def parse_resolution(text: str) -> tuple[int, int]:
    """``"WxH"`` to (width, height)."""
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise InvalidParameterError("--resolution", text, "must be WIDTHxHEIGHT, for example 320x240") from None
    if not (16 <= w <= 16384 and 16 <= h <= 16384):
        raise InvalidParameterError("--resolution", text, "width and height must lie in [16, 16384] px")
    return w, h


# The clean look (the defaults before the realistic look, an explicit option for tests): a raw
# linear monochrome sensor at a fixed exposure and fields of one flat tone each. The sky, haze and
# vignetting stay the spec's (a hazy preset stays hazy).
# The sensor fields whose values make the raw monochrome sensor (render.sensor keeps its exact
# code path for them).
RAW_MONO: dict[str, Any] = {"response": "linear", "exposure": "fixed", "colour": "mono", "bayer": "none",
                            "compression": "none", "bloom": 0.0, "glare": 0.0, "local_tone": 0.0}  # fmt: skip
CLEAN_LOOK: dict[str, dict[str, Any]] = {
    "sensor": {**RAW_MONO, "exposure_lag_s": 0.0, "metering": "centre-weighted", "meter_percentile": 99.0,
               "meter_target": 0.18, "demosaic": "bilinear"},
    "sky": {},
    "terrain": {"ground_detail": "plain", "trees": False, "farmsteads": False, "land_cover": "summer"},
}  # fmt: skip
# The look calibrated against real footage (results/real-footage/: Horizon-UAV's 10-90 % band of the
# appearance statistics): a colour camera's film curve, highlight-protecting metering (the 95th
# percentile at 0.55 of full scale puts a clear sky near 0.8, as real footage shows it), a Bayer
# mosaic demosaiced edge-aware and JPEG; a hazy summer day's aerosol (about 17 km visibility) that
# whitens and evens the sky; the rich land. These are the specs' defaults; the picture check finds
# the horizon's step in linear light, behind the tone curve (render/visibility.py).
REALISTIC_LOOK: dict[str, dict[str, Any]] = {
    "sensor": {"vignetting": 0.05, "response": "film", "exposure": "auto", "metering": "percentile",
               "meter_percentile": 95.0, "meter_target": 0.55, "colour": "rgb", "bayer": "RGGB",
               "demosaic": "edge-aware", "compression": "jpeg", "jpeg_quality": 90, "local_tone": 0.0},
    "sky": {"aerosol_density": 10.0},
    "terrain": {"ground_detail": "rich"},
}  # fmt: skip
LOOKS = {"clean": CLEAN_LOOK, "realistic": REALISTIC_LOOK}


def with_overrides(
    spec: SequenceSpec,
    *,
    frames: int | None = None,
    resolution: tuple[int, int] | None = None,
    ahrs_tier: str | None = None,
    seed: int | None = None,
    look: str | None = None,
) -> SequenceSpec:
    """A copy of ``spec`` shortened, resampled to another resolution, given another AHRS tier or
    seed, or given a named look's fields (``look``: a key of :data:`LOOKS`).

    A new resolution keeps each lens: a field-of-view camera keeps its field of view, an explicit
    camera matrix is scaled with the image.
    """
    data = spec.model_dump(mode="python")
    if look is not None:
        if look not in LOOKS:
            raise InvalidParameterError("look", look, f"one of {', '.join(LOOKS)}")
        data["rig"]["sensor"].update(LOOKS[look]["sensor"])
        data["sky"].update(LOOKS[look]["sky"])
        data["terrain"].update(LOOKS[look]["terrain"])
    if frames is not None:
        data["frames"] = frames
    if seed is not None:
        data["seed"] = seed
    if ahrs_tier is not None:
        data["ahrs"]["tier"] = ahrs_tier
    if resolution is not None:
        w, h = resolution
        for cam, cam_spec in zip(data["rig"]["cameras"], spec.rig.cameras, strict=True):
            if cam_spec.hfov_deg is None:
                scaled = cam_spec.camera().scaled(w, h)
                cam.update(fx=scaled.fx, fy=scaled.fy, cx=scaled.cx, cy=scaled.cy)
            cam.update(width=w, height=h)
    return parse_spec(data, f"{spec.name} (with overrides)")


def load_spec(source: str | Path) -> SequenceSpec:
    """A spec from a TOML file path, or from a bundled preset's name."""
    p = Path(source)
    if p.suffix == "" and not p.exists() and str(source) in preset_names():
        p = preset_path(str(source))
    if not p.is_file():
        raise SpecError(f"{source}: no such spec file or preset (presets: {', '.join(preset_names())})")
    return load_spec_file(p)


def first_camera(spec: SequenceSpec) -> SequenceSpec:
    """``spec`` with its rig cut to its first camera (a benchmark times one camera's images; the
    flight's attitude needs one camera's labels only)."""
    return spec.model_copy(update={"rig": spec.rig.model_copy(update={"cameras": spec.rig.cameras[:1]})})
