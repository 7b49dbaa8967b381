"""Does the picture show its horizon at the label? An edge finder along the true curve.

Independent of every detector: at points every ``SPACING_PX`` along the true (distorted) horizon
curve it samples the image across the curve, from the sky side to the ground side, and averages
those profiles. From the mean profile it reads

- ``horizon_contrast``: mean sky minus mean ground, 2-4 px either side of the label, in
  full-scale units (positive when the sky is the brighter side, negative where the ground is, as
  snow under a hazy sky); its sign is the sign of the step the finder looks for;
- ``edge_offset_px``: where the strongest step of that sign (sky to ground: a fall where the sky is
  brighter, a rise where the ground is) lies relative to the label, positive towards the ground
  (sub-pixel, by a parabola through the peak of the profile's signed difference);
- ``horizon_noise``: the image's own pixel noise next to the curve (sky side, robust estimate
  from neighbouring samples along the curve), in full-scale units;
- ``horizon_step``: the step across the label itself, mean profile half a pixel on the sky side
  minus half a pixel on the ground side (full scale);
- ``horizon_seen``: whether that step, of the contrast's sign, stands clearly above the pixel noise
  (``|step| >= SEEN_SIGMA * noise`` and ``>= SEEN_FLOOR``), and the strongest step of that sign
  lies at the label (within ``SEEN_MAX_OFFSET_PX``). With the sky the brighter side (every clear
  frame of a summer land) this is the check as it was before either side could be the brighter.
  A hazy frame can still darken gradually below the label (a difference of means), yet show no
  edge there: it is not seen. The offset matters where the noise does not tell: an encoder smooths
  a hazy sky until neighbouring samples are equal, and then only the place of the steepest step
  shows that there is no edge.
  This is distinct from ``visible``, which says only that the true horizon lies inside the frame;
- ``horizon_glare``: the sun's glare and bloom on the horizon (``render.glare.glare_to_sky``, mean
  over the curve's points), in units of the frame's median sky, where the camera has bloom or glare
  and the check was given the sun (0 with the sun out of reach; NaN otherwise). A frame whose glare
  is at least ``GLARE_HIDES`` (as bright as the sky itself) and whose check fails is hidden by the
  glare (:func:`glare_hidden`), not a failure.

Beside it, the visible skyline of the frame's sky mask (``scenes.skyline``), where the mask is
given: its fitted line (``skyline_nx``, ``skyline_ny``, ``skyline_d``), how far it stands above
the geometric horizon (``skyline_above_px``, ``skyline_median_px``; ``skyline_below_px`` where
it dips below), and the same edge finder run across the skyline instead of the label
(``skyline_offset_px``, ``skyline_step``). Distant ridges can stand above the geometric horizon;
there the picture's edge is the skyline, and the check judges the frame against it.

All of it is measured in linear light: the stored luminance mapped back through the rig's tone
curve (``render.camera_response.linear_signal``; ``SensorSpec.response``, linear for imported
footage), because the scene puts the edge there. A camera's curve is monotone, so it moves no
pixel from sky to ground, but its shoulder compresses the bright side of a soft edge and so moves
the edge's steepest point in code values towards the ground (0.2-0.7 px at 640x480 under the film
curve). That shift is recorded as ``coded_offset_px`` (the same finder on the stored values): it is
what a detector working on code values meets, and it is not judged.

It runs on every rendered frame (the values go into frames.parquet) and on any sequence through
``horizon-bench check``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
import pandas as pd
from horizon_bench.core.errors import SequenceError
from horizon_bench.core.images import read_image, read_mask
from horizon_bench.core.tables import VISIBILITY_COLUMNS
from horizon_bench.render.camera_response import RESPONSES, linear_signal
from horizon_bench.render.glare import glare_to_sky, sun_in_camera
from horizon_bench.scenes.attitude import world_down_in_camera, world_from_body
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import Earth, ground_mask_of_rays, true_horizon
from horizon_bench.scenes.sequence import Sequence
from horizon_bench.scenes.skyline import measure_skyline, skyline_points
from horizon_bench.scenes.spec import SensorSpec, SkySpec

SPACING_PX = 2.0
REACH_PX = 16.0  # how far across the curve the strongest step is looked for
STEP_PX = 0.25
SIDE_PX = (2.0, 4.0)  # the band either side of the label that the contrast averages
SEEN_SIGMA = 2.0
SEEN_FLOOR = 0.005
SEEN_MAX_OFFSET_PX = 2.0
MIN_POINTS = 8
# A frame whose atmosphere lets at least this share of the horizon's ground radiance through
# (``exp(-distance / visibility)`` at the horizon) is "clear air": its horizon must be seen.
CLEAR_AIR_TRANSMITTANCE = 0.05
CLEAR_AIR_MAX_OFFSET_PX = 1.0
# A skyline farther than this above the geometric horizon (a ridge) is the picture's edge there;
# farther below it (sky shown below the horizon: cloud or haze hiding the ground), the horizon is hidden.
SKYLINE_MARGIN_PX = 1.0
SKYLINE_NORMAL_SIGMA_PX = 1.5  # the mask is smoothed this much for the skyline's normals
# Glare at the horizon as bright as the frame's median sky doubles the light there: where the check
# then fails, the sun's veil (its slope, the sensor's clipping, its shot noise) hides the horizon.
GLARE_HIDES = 1.0


@dataclass(frozen=True)
class Visibility:
    """The visible step at the true horizon of one image (full-scale units, pixels)."""

    horizon_contrast: float = math.nan
    edge_offset_px: float = math.nan
    horizon_noise: float = math.nan
    horizon_step: float = math.nan
    horizon_seen: bool = False
    points: int = 0
    skyline_nx: float = math.nan
    skyline_ny: float = math.nan
    skyline_d: float = math.nan
    skyline_above_px: float = math.nan
    skyline_median_px: float = math.nan
    skyline_below_px: float = math.nan
    skyline_offset_px: float = math.nan
    skyline_step: float = math.nan
    coded_offset_px: float = math.nan
    horizon_glare: float = math.nan

    def to_row(self) -> dict:
        """The frame table's picture-check columns (``core.tables.VISIBILITY_COLUMNS``, named as the fields)."""
        return {col: getattr(self, col) for col in VISIBILITY_COLUMNS}


def full_scale(image: np.ndarray) -> np.ndarray:
    """A stored image (uint8, uint16 MSB-aligned, or float in [0, 1]) as float32 in [0, 1]."""
    img = np.asarray(image)
    if img.dtype == np.uint8:
        return img.astype(np.float32) / 255.0
    if img.dtype == np.uint16:
        return img.astype(np.float32) / 65535.0
    return img.astype(np.float32)


@functools.lru_cache(maxsize=8)
def linear_of_codes(response: str, gamma: float, max_code: int) -> np.ndarray:
    """The linear signal (float32, read-only, kept per curve) of every stored code 0 .. ``max_code``
    of a uint8 (255) or uint16 (65535) image: ``linear_signal`` of its :func:`full_scale` value."""
    if max_code not in (255, 65535):
        raise ValueError(f"max_code = {max_code} is not allowed: 255 (uint8) or 65535 (uint16)")
    codes = np.arange(max_code + 1, dtype=np.uint8 if max_code == 255 else np.uint16)
    out = linear_signal(full_scale(codes), response, gamma).astype(np.float32)
    out.flags.writeable = False
    return out


def _curve_points(camera: Camera, g_cam: np.ndarray, dip_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 2) on the true curve, every SPACING_PX, and unit normals (N, 2) towards the ground."""
    truth = true_horizon(camera, g_cam, dip_rad, spacing_px=SPACING_PX)
    pts, normals = [], []
    for piece in truth.polyline_px:
        if len(piece) < 3:
            continue
        tangent = np.gradient(piece, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], -1)
        probe = piece + 2.0 * normal
        rays = camera.unproject(probe[:, 0], probe[:, 1])
        flip = ~ground_mask_of_rays(rays, g_cam, dip_rad)
        normal[flip] *= -1.0
        pts.append(piece)
        normals.append(normal)
    if not pts:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.concatenate(pts), np.concatenate(normals)


Step = tuple[float, float, float]  # contrast, offset of the strongest step, step at the points


def edge_sign(contrast):
    """The sign of the step the finder looks for: -1 where the ground is the brighter side (a
    negative contrast), else +1 (the sky brighter; also a contrast of 0 or NaN, as before); a
    float for a float, an array for an array."""
    sign = np.where(np.asarray(contrast, dtype=float) < 0, -1.0, 1.0)
    return float(sign) if sign.ndim == 0 else sign


def _step(
    img: np.ndarray, pts: np.ndarray, normals: np.ndarray, sign: float | None = None
) -> tuple[Step | None, np.ndarray]:
    """((contrast, offset of the strongest step of the sign ``sign``, step at the points) of the mean
    profile across ``pts`` along ``normals`` (towards the ground), or None when fewer than
    ``MIN_POINTS`` profiles lie inside the image; which profiles do). Steps are sky minus ground
    across one pixel; ``sign`` (+1 a fall towards the ground, -1 a rise) is the contrast's own
    (:func:`edge_sign`) unless given."""
    s = np.arange(-REACH_PX - 1.0, REACH_PX + 1.0 + 1e-9, STEP_PX)
    u = pts[:, 0:1] + s[None, :] * normals[:, 0:1]
    v = pts[:, 1:2] + s[None, :] * normals[:, 1:2]
    h, w = img.shape[:2]
    inside = np.all((u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1), axis=1)
    if inside.sum() < MIN_POINTS:
        return None, inside
    u, v = u[inside].astype(np.float32), v[inside].astype(np.float32)
    profiles = cv2.remap(img, u, v, cv2.INTER_LINEAR)
    mean = profiles.mean(axis=0)
    sky_band = (s >= -SIDE_PX[1]) & (s <= -SIDE_PX[0])
    ground_band = (s >= SIDE_PX[0]) & (s <= SIDE_PX[1])
    contrast = float(mean[sky_band].mean() - mean[ground_band].mean())
    # Step across one pixel, centred on each offset: sky minus ground.
    half = round(0.5 / STEP_PX)
    step = mean[: len(mean) - 2 * half] - mean[2 * half :]
    centre = s[half : len(s) - half]
    search = np.abs(centre) <= REACH_PX
    idx = np.flatnonzero(search)
    # The strongest step of the expected sign; a sign of +1 takes the steps as they are, so frames
    # whose sky is the brighter side get the very numbers of a finder that knew only that case.
    signed = step if (edge_sign(contrast) if sign is None else sign) > 0 else -step
    i = int(idx[np.argmax(signed[idx])])
    offset = float(centre[i])
    if 0 < i < len(step) - 1:
        a, b, c = signed[i - 1], signed[i], signed[i + 1]
        denom = a - 2.0 * b + c
        if denom < 0:
            offset += STEP_PX * float(np.clip(0.5 * (a - c) / denom, -0.5, 0.5))
    at_label = float(step[int(np.argmin(np.abs(centre)))])
    return (contrast, offset, at_label), inside


def measure(
    image: np.ndarray,
    camera: Camera,
    g_cam: np.ndarray,
    dip_rad: float = 0.0,
    sky: np.ndarray | None = None,
    response: str = "linear",
    gamma: float = 2.2,
    sensor: SensorSpec | None = None,
    sun_cam: np.ndarray | None = None,
) -> Visibility:
    """The visible step of the grey ``image`` at the true horizon of a camera seeing world down as
    ``g_cam``, in linear light (``response``, ``gamma``: the camera's tone curve, undone first), and,
    given the frame's sky mask ``sky`` (H, W, True = sky), its skyline's columns; given the camera's
    ``sensor``, the sun's glare on the horizon from the sun's direction ``sun_cam`` (camera frame,
    None: no sun) as ``horizon_glare`` (NaN without a ``sensor``; pass one only where it has bloom
    or glare, as :func:`measure_frame` does, so that both agree)."""
    image = np.asarray(image)
    coded = full_scale(image)
    if response == "linear":
        img = coded
    elif image.dtype in (np.uint8, np.uint16):  # a table per code: the same values at a tenth of the cost
        img = linear_of_codes(response, gamma, np.iinfo(image.dtype).max)[image]
    else:
        img = linear_signal(coded, response, gamma).astype(np.float32)
    pts, normals = _curve_points(camera, g_cam, dip_rad)
    found, inside = _step(img, pts, normals) if len(pts) else (None, np.zeros(0, bool))
    if found is None:
        seen = Visibility(points=int(inside.sum()))
    else:
        contrast, offset, at_label = found
        sign = edge_sign(contrast)
        noise = _pixel_noise(img, pts[inside] - 3.0 * normals[inside])
        at_edge = abs(offset) <= SEEN_MAX_OFFSET_PX
        # The step at the label judged by its size, in the contrast's sense (never against it).
        strong = sign * at_label >= max(SEEN_SIGMA * noise, SEEN_FLOOR)
        visible_step = bool(contrast != 0 and at_edge and strong)
        as_coded = offset if img is coded else _step(coded, pts, normals, sign)[0][1]
        glare = math.nan if sensor is None else _horizon_glare(camera, sensor, sun_cam, pts[inside])
        seen = Visibility(contrast, offset, noise, at_label, visible_step, int(inside.sum()), coded_offset_px=as_coded,
                          horizon_glare=glare)  # fmt: skip
    return seen if sky is None else _with_skyline(seen, img, camera, np.asarray(sky, bool), g_cam, dip_rad)


def _horizon_glare(camera: Camera, sensor: SensorSpec, sun_cam: np.ndarray | None, pts: np.ndarray) -> float:
    """The mean glare (``render.glare.glare_to_sky``) at the pixels ``pts`` (N, 2) of the curve."""
    return float(np.mean(glare_to_sky(camera, sensor, sun_cam, camera.unproject(pts[:, 0], pts[:, 1]))))


def _skyline_normals(sky: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Unit normals (N, 2) towards the ground at skyline points: the gradient of the smoothed mask."""
    ground = cv2.GaussianBlur((~sky).astype(np.float32), (0, 0), SKYLINE_NORMAL_SIGMA_PX)
    gx, gy = cv2.Sobel(ground, cv2.CV_32F, 1, 0), cv2.Sobel(ground, cv2.CV_32F, 0, 1)
    mu, mv = pts[:, 0:1].astype(np.float32), pts[:, 1:2].astype(np.float32)
    n = np.concatenate([cv2.remap(gx, mu, mv, cv2.INTER_LINEAR), cv2.remap(gy, mu, mv, cv2.INTER_LINEAR)], 1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def _with_skyline(
    seen: Visibility, img: np.ndarray, camera: Camera, sky: np.ndarray, g_cam: np.ndarray, dip_rad: float
) -> Visibility:
    """``seen`` with the skyline's columns of the mask ``sky``."""
    line = measure_skyline(camera, sky, g_cam, dip_rad)
    fields = {"skyline_above_px": line.above_px, "skyline_median_px": line.median_px, "skyline_below_px": line.below_px}
    if line.line is not None:
        fields.update(skyline_nx=line.line.nx, skyline_ny=line.line.ny, skyline_d=line.line.d)
        pts = skyline_points(sky)
        found, _ = _step(img, pts, _skyline_normals(sky, pts), edge_sign(seen.horizon_contrast))
        if found is not None:
            fields.update(skyline_offset_px=found[1], skyline_step=found[2])
    return replace(seen, **fields)


def _pixel_noise(img: np.ndarray, sky_points: np.ndarray) -> float:
    """Robust per-pixel noise from nearest-pixel samples next to the curve on its sky side:
    neighbours along the curve differ by noise alone (the sky varies slowly along it)."""
    h, w = img.shape[:2]
    col = np.clip(np.rint(sky_points[:, 0]).astype(int), 0, w - 1)
    row = np.clip(np.rint(sky_points[:, 1]).astype(int), 0, h - 1)
    values = img[row, col].astype(np.float64)
    diff = np.diff(values)
    if len(diff) < 4:
        return math.nan
    return float(1.4826 * np.median(np.abs(diff - np.median(diff))) / math.sqrt(2.0))


def horizon_transmittance(earth: Earth, altitude_m: float, visibility_km: float) -> float:
    """``exp(-distance / visibility)`` for the ground at the horizon: the share of its radiance that
    reaches the camera through the haze (0 on a flat earth, whose horizon is infinitely far)."""
    return math.exp(-earth.horizon_distance_m(altitude_m) / (1000.0 * visibility_km))


def measure_frame(seq: Sequence, row: pd.Series) -> Visibility:
    """:func:`measure` for one row of a sequence's frames table, from its image on disk."""
    cal = seq.calibration(str(row["camera"]))
    image = read_image(seq.root / str(row["image"]), (cal.camera.width, cal.camera.height))
    r_wb = world_from_body(*(math.radians(float(row[c])) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
    g_cam = world_down_in_camera(r_wb, seq.true_mount(str(row["camera"])).body_from_camera())
    dip = seq.earth().dip_rad(float(row["altitude_m"]))  # 0 on a flat earth
    mask = row.get("mask")
    size = (cal.camera.width, cal.camera.height)
    # A rendered mask is the visible skyline; an imported one is a hand label that its horizon line
    # was fitted to, so measuring one against the other would only measure the labelling.
    spec = seq.meta.get("spec") or {}
    rendered = "imported" not in spec
    sky = read_mask(seq.root / str(mask), size) if isinstance(mask, str) and rendered else None
    sensor = spec.get("rig", {}).get("sensor", {}) if rendered else {}
    # A sequence written before the camera had a tone curve was linear.
    response = sensor.get("response", "linear")
    if response not in RESPONSES:
        raise SequenceError(f"{seq.root / 'sequence.json'}: rig.sensor.response = {response!r} is not one of"
                            f" {', '.join(RESPONSES)}")  # fmt: skip
    gamma = float(sensor.get("gamma", SensorSpec.model_fields["gamma"].default))
    glare_of, sun_cam = _sun_of(spec, r_wb, seq.true_mount(str(row["camera"])).body_from_camera())
    return measure(image, cal.camera, g_cam, dip, sky, response, gamma, glare_of, sun_cam)


def _sun_of(spec: dict, r_wb: np.ndarray, r_bc: np.ndarray) -> tuple[SensorSpec | None, np.ndarray | None]:
    """The rendered spec's sensor and the sun's direction in the camera frame (as ``render.glare``
    has it) where the camera spreads the sun's light (bloom or glare), else (None, None): no glare
    to measure (imported footage has neither)."""
    sensor, sky = spec.get("rig", {}).get("sensor"), spec.get("sky")
    if "imported" in spec or not isinstance(sensor, dict) or not isinstance(sky, dict):
        return None, None
    camera = SensorSpec.model_validate(sensor)
    if not camera.spreads_sun:
        return None, None
    return camera, sun_in_camera(SkySpec.model_validate(sky), r_wb, r_bc)


def clear_air(seq: Sequence, frames: pd.DataFrame) -> np.ndarray:
    """Per row: does the haze let at least ``CLEAR_AIR_TRANSMITTANCE`` of the horizon's ground
    through? (False where the sequence has no haze model, such as imported footage.)"""
    sky = seq.meta.get("spec", {}).get("sky") if isinstance(seq.meta.get("spec"), dict) else None
    if not sky or "haze_visibility_km" not in sky:
        return np.zeros(len(frames), bool)
    earth = seq.earth()
    t = [horizon_transmittance(earth, float(h), float(sky["haze_visibility_km"])) for h in frames["altitude_m"]]
    return np.asarray(t) >= CLEAR_AIR_TRANSMITTANCE


def summary(seq: Sequence, frames: pd.DataFrame) -> dict:
    """The check of a sequence: how many pictures show their horizon, how strongly and where.

    ``failures`` lists the clear-air frames (see :func:`clear_air`) whose horizon is not seen or
    whose strongest step lies more than ``CLEAR_AIR_MAX_OFFSET_PX`` from the label: such a render
    does not show what its labels say. A frame whose skyline stands above the geometric horizon
    (:func:`skyline_flags`) is judged the same way against its skyline instead; one whose horizon
    is hidden is not judged: behind cloud (``hidden``) or the sun's glare (``glare_hidden``, not
    counted again where cloud hides it too), counted apart.
    """
    f = frames[frames["visible"].astype(bool)]
    measured = f[f["horizon_contrast"].notna()] if "horizon_contrast" in f else f.iloc[0:0]
    seen = measured["horizon_seen"].astype(bool) if len(measured) else pd.Series(dtype=bool)
    clear = clear_air(seq, measured)
    off = measured["edge_offset_px"].to_numpy(float) if len(measured) else np.empty(0)
    above, hidden = skyline_flags(measured)
    glared = glare_hidden(measured)
    bad = clear & ~hidden & ~glared & ~passes(measured)
    fails = measured[bad]

    def med(x):
        x = np.asarray(x, float)
        x = x[np.isfinite(x)]
        return float(np.median(x)) if x.size else math.nan

    return {
        "rows": len(frames),
        "horizon_in_frame": len(f),
        "measured": len(measured),
        "seen": int(seen.sum()),
        "shown": int(shown(measured).sum()) if len(measured) else 0,
        "clear_air": int(clear.sum()),
        "median_contrast": med(measured.get("horizon_contrast", [])),
        "median_edge_offset_px": med(off),
        "median_abs_edge_offset_px": med(np.abs(off)),
        "median_noise": med(measured.get("horizon_noise", [])),
        "skyline_above": int(above.sum()),
        "hidden": int(hidden.sum()),
        "glare_hidden": int((glared & ~hidden).sum()),
        "failures": [
            {
                "frame": int(r.frame),
                "camera": str(r.camera),
                "contrast": float(r.horizon_contrast),
                "edge_offset_px": float(r.edge_offset_px),
                "seen": bool(r.horizon_seen),
                "skyline_above": bool(a),
            }
            for r, a in zip(fails.itertuples(), above[bad], strict=True)
        ],
    }


def _column(frames: pd.DataFrame, col: str) -> np.ndarray:
    """A number column of the frame table as floats (NaN where absent: a table from before it)."""
    return frames[col].to_numpy(float, na_value=np.nan) if col in frames else np.full(len(frames), np.nan)


def skyline_flags(frames: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Per row, (``skyline_above``: the mask's skyline stands more than ``SKYLINE_MARGIN_PX`` above
    the geometric horizon somewhere, a ridge; ``hidden``: it dips more than that below it, sky shown
    where the horizon should be). False where the table has no skyline columns."""
    above = _column(frames, "skyline_above_px") > SKYLINE_MARGIN_PX  # NaN (no skyline) compares False
    return above, _column(frames, "skyline_below_px") > SKYLINE_MARGIN_PX


def passes(frames: pd.DataFrame) -> np.ndarray:
    """Per row: does the frame pass the check? Its horizon seen and its strongest step within
    ``CLEAR_AIR_MAX_OFFSET_PX`` of the label, or, where a ridge stands above the geometric horizon
    (:func:`skyline_flags`), of its skyline (:func:`seen_at_skyline`)."""
    if not len(frames):
        return np.zeros(0, bool)
    seen = frames["horizon_seen"].astype(bool).to_numpy() if "horizon_seen" in frames else np.ones(len(frames), bool)
    at_label = seen & (np.abs(_column(frames, "edge_offset_px")) <= CLEAR_AIR_MAX_OFFSET_PX)
    return np.where(skyline_flags(frames)[0], seen_at_skyline(frames), at_label)


def glare_hidden(frames: pd.DataFrame) -> np.ndarray:
    """Per row: is the horizon hidden by the sun's glare? Its glare at the horizon
    (``horizon_glare``) at least ``GLARE_HIDES`` and the frame failing the check (:func:`passes`).
    False where the table has no glare column or no value in it (a camera without glare)."""
    return (_column(frames, "horizon_glare") >= GLARE_HIDES) & ~passes(frames)  # NaN compares False


def shown(frames: pd.DataFrame) -> np.ndarray:
    """Per row: does the picture show the horizon it is scored against? Its step seen at the label
    (``horizon_seen``; a table without the check counts every row as shown), or, where a ridge
    stands above the geometric horizon, at its skyline; never where the horizon is hidden (by cloud,
    :func:`skyline_flags`, or by the sun's glare, :func:`glare_hidden`). A row the check could not
    measure (fewer than ``MIN_POINTS`` profiles inside the image) counts as shown."""
    if "horizon_seen" not in frames:
        return np.ones(len(frames), bool) & ~skyline_flags(frames)[1]
    seen = frames["horizon_seen"].fillna(True).to_numpy(bool)
    if "horizon_contrast" in frames:
        # A horizon too near the border for the check's profiles is not judged: scored as shown.
        seen = seen | frames["horizon_contrast"].isna().to_numpy()
    above, hidden = skyline_flags(frames)
    return (seen | (above & seen_at_skyline(frames))) & ~hidden & ~glare_hidden(frames)


def seen_at_skyline(frames: pd.DataFrame) -> np.ndarray:
    """Per row: is the step across the skyline clearly above the pixel noise (as ``horizon_seen``
    at the label, in the sense of the label's contrast, ``edge_sign``) and the strongest step within
    ``CLEAR_AIR_MAX_OFFSET_PX`` of the skyline?"""
    step, noise = _column(frames, "skyline_step"), _column(frames, "horizon_noise")
    sign = edge_sign(_column(frames, "horizon_contrast"))
    strong = sign * step >= np.maximum(SEEN_SIGMA * np.nan_to_num(noise, nan=0.0), SEEN_FLOOR)
    return strong & (np.abs(_column(frames, "skyline_offset_px")) <= CLEAR_AIR_MAX_OFFSET_PX)
