"""After a renderer's render, everything else about a frame (renderer-independent).

Warp to the camera's k1/k2 image (unless the render is in the camera's geometry already), the
camera (``render.sensor``: exposure, noise, colour, tone curve, encoder, the sun's glare), the
16-bit monochrome or RGB image and 8-bit sky mask as PNG, their checksums, the optional EXR and the
picture check of ``render.visibility`` (on the luminance of a colour image, ``core.images.grey``,
as every reader sees it): one definition, so images from every renderer are made the same way.

With an exposure lag (``SensorSpec.exposure_lag_s``) an item's EV depends on the previous frame's,
which a worker does not have: :func:`write_frame` then writes the mask (and EXR) and stages the
camera-geometry light (``SEQ/.work/linear/CAMERA/FRAME.npz``: the radiance as rendered, lossless
in its own dtype, the mask, the geometry of the picture check and the item's record), and
:func:`develop_staged` later exposes it, in the dataset writer, with the same code as every other
frame: the bytes do not depend on where or when the staged file was made.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
from horizon_bench.core.files import atomic_write_bytes, sha256_file
from horizon_bench.core.images import LUMA, grey, write_png
from horizon_bench.render import visibility
from horizon_bench.render.chunk import STAGED_DIR
from horizon_bench.render.exr import write_exr
from horizon_bench.render.glare import sun_in_camera
from horizon_bench.render.protocol import ItemRecord
from horizon_bench.render.sensor import expose_with_ev
from horizon_bench.render.warp import Overscan, warp
from horizon_bench.scenes.attitude import world_from_body
from horizon_bench.scenes.sequence import Sequence
from horizon_bench.scenes.spec import SensorSpec, SequenceSpec


def is_lagged(sensor: SensorSpec) -> bool:
    """True when the sensor's EV follows the meter with a lag across frames (items are staged)."""
    return sensor.exposure == "auto" and sensor.exposure_lag_s > 0.0


def staged_path(frame: int, camera_name: str) -> Path:
    """Where an item's staged light lives, relative to the sequence."""
    return Path(STAGED_DIR) / camera_name / f"{frame:06d}.npz"


def write_frame(
    seq: Sequence,
    spec: SequenceSpec,
    frame: int,
    camera_name: str,
    over: Overscan | None,
    rgb: np.ndarray,
    sky: np.ndarray,
    depth: np.ndarray,
    g_cam: np.ndarray,
    dip_rad: float,
    exr: bool = False,
) -> ItemRecord:
    """Write one rendered item and return its record (paths, checksums, EV, sky fraction, visibility),
    or, with an exposure lag, stage it and return the staged record (see the module's docstring).

    ``rgb`` (H, W, 3 linear), ``sky`` (H, W bool, True where a ray hit nothing) and ``depth``
    (H, W) are the pinhole render of size ``over``; the mask and depth are warped nearest, so no
    label is blended. ``over`` None: they are the camera's image already (no warp).
    """
    cal = seq.calibration(camera_name)
    if over is None:
        shape = (cal.camera.height, cal.camera.width)
        if rgb.shape[:2] != shape or sky.shape != shape or depth.shape != shape:
            raise ValueError(f"an in-camera render is {rgb.shape[:2]}, expected {shape}")
        rgb_cam, sky_cam, depth_cam = rgb, np.asarray(sky, bool), depth
    else:
        rgb_cam = warp(rgb, over)
        sky_cam = warp(sky.astype(np.uint8), over, nearest=True) > 0
        depth_cam = warp(depth, over, nearest=True)
    rel_mask = Path("masks") / camera_name / f"{frame:06d}.png"
    write_png(seq.root / rel_mask, np.where(sky_cam, 255, 0).astype(np.uint8))
    rel_exr = None
    if exr:
        rel_exr = Path("exr") / camera_name / f"{frame:06d}.exr"
        lum = rgb_cam @ LUMA.astype(np.float32)
        write_exr(
            seq.root / rel_exr,
            {"R": rgb_cam[..., 0], "G": rgb_cam[..., 1], "B": rgb_cam[..., 2], "Y": lum,
             "mask": sky_cam.astype(np.float32), "depth": np.where(sky_cam, np.inf, depth_cam)},
        )  # fmt: skip
    staged = ItemRecord(
        frame=int(frame),
        camera=str(camera_name),
        image=None,
        mask=rel_mask.as_posix(),
        image_sha256=None,
        mask_sha256=sha256_file(seq.root / rel_mask),
        sky_fraction=float(sky_cam.mean()),
        visibility={},
        exr=None if rel_exr is None else rel_exr.as_posix(),
    )
    if is_lagged(spec.rig.sensor):
        return _stage(seq.root, staged, rgb_cam, sky_cam, g_cam, dip_rad)
    return _develop(seq, spec, staged, rgb_cam, sky_cam, g_cam, dip_rad, None)


def _stage(root: Path, staged: ItemRecord, rgb_cam: np.ndarray, sky_cam: np.ndarray, g_cam: np.ndarray,
           dip_rad: float) -> ItemRecord:  # fmt: skip
    """Write an item's staged light (one file, atomically, after its mask) and return its record."""
    rel = staged_path(staged.frame, staged.camera)
    record = {k: v for k, v in asdict(staged).items() if k not in ("version", "linear")}
    buf = io.BytesIO()
    np.savez(buf, radiance=rgb_cam, sky=np.asarray(sky_cam, bool), g_cam=np.asarray(g_cam, np.float64),
             dip_rad=np.float64(dip_rad), record=np.array(json.dumps(record)))  # fmt: skip
    atomic_write_bytes(root / rel, buf.getvalue())
    return replace(staged, linear=rel.as_posix())


def read_staged(path: Path) -> ItemRecord:
    """The record a staged file holds (``linear`` naming it, relative to its sequence)."""
    with np.load(path, allow_pickle=False) as z:
        record = json.loads(str(z["record"]))
    return ItemRecord(**record, linear=staged_path(int(record["frame"]), str(record["camera"])).as_posix())


def develop_staged(seq: Sequence, spec: SequenceSpec, staged: ItemRecord,
                   follow: Callable[[float], float]) -> ItemRecord:  # fmt: skip
    """Expose a staged item (``follow``: its metered EV to the EV used) and return its full record."""
    with np.load(seq.root / str(staged.linear), allow_pickle=False) as z:
        rgb_cam, sky_cam, g_cam, dip_rad = z["radiance"], z["sky"], z["g_cam"], float(z["dip_rad"])
    return _develop(seq, spec, replace(staged, linear=None), rgb_cam, sky_cam, g_cam, dip_rad, follow)


def _develop(
    seq: Sequence,
    spec: SequenceSpec,
    staged: ItemRecord,
    rgb_cam: np.ndarray,
    sky_cam: np.ndarray,
    g_cam: np.ndarray,
    dip_rad: float,
    follow: Callable[[float], float] | None,
) -> ItemRecord:
    """The camera on an item's light in camera geometry: the image, its check and its record."""
    frame, camera_name = staged.frame, staged.camera
    cal = seq.calibration(camera_name)
    sensor = spec.rig.sensor
    sun = _sun(seq, spec, frame, camera_name) if sensor.spreads_sun else None
    image, ev = expose_with_ev(rgb_cam, cal.camera, sensor, spec.seed, frame, camera_name, sun, sky_cam, follow)
    rel_img = Path("images") / camera_name / f"{frame:06d}.png"
    # The PNG's encoder (zlib, outside the GIL) runs beside the picture check: neither reads what
    # the other writes, so the bytes and the record are those of one after the other, in less time.
    with ThreadPoolExecutor(max_workers=1) as pool:
        written = pool.submit(_write_image, seq.root / rel_img, image)
        grey_image = grey(image) if image.ndim == 3 else image
        glare_of = sensor if sensor.spreads_sun else None  # the glare on the horizon, as check measures it
        seen = visibility.measure(
            grey_image, cal.camera, g_cam, dip_rad, sky_cam, sensor.response, sensor.gamma, glare_of, sun
        )
        image_sha256 = written.result()
    return replace(staged, image=rel_img.as_posix(), image_sha256=image_sha256,
                   visibility=seen.to_row(), exposure_ev=float(ev))  # fmt: skip


def _write_image(path: Path, image: np.ndarray) -> str:
    """Write an item's image (PNG, R, G, B or monochrome) and return its file's SHA-256."""
    write_png(path, image, rgb=True)
    return sha256_file(path)


def _sun(seq: Sequence, spec: SequenceSpec, frame: int, camera_name: str) -> np.ndarray | None:
    """The direction to the sun in this item's camera frame (true attitude and mount), or None."""
    rows = seq.frames[(seq.frames["frame"] == frame) & (seq.frames["camera"] == camera_name)]
    r_wb = world_from_body(*(math.radians(float(rows.iloc[0][c])) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
    return sun_in_camera(spec.sky, r_wb, seq.true_mount(camera_name).body_from_camera())
