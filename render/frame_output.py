"""After a renderer's render, everything else about a frame (renderer-independent).

Warp to the camera's k1/k2 image (unless the render is in the camera's geometry already), the
camera (``render.sensor``: exposure, noise, colour, tone curve, encoder, the sun's glare), the
16-bit monochrome or RGB image and 8-bit sky mask as PNG, their checksums, the optional EXR and the
picture check of ``render.visibility`` (on the luminance of a colour image, ``core.images.grey``,
as every reader sees it): one definition, so images from every renderer are made the same way.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from horizon_bench.core.files import sha256_file
from horizon_bench.core.images import LUMA, grey, write_png
from horizon_bench.render import visibility
from horizon_bench.render.exr import write_exr
from horizon_bench.render.glare import sun_in_camera
from horizon_bench.render.protocol import ItemRecord
from horizon_bench.render.sensor import expose
from horizon_bench.render.warp import Overscan, warp
from horizon_bench.scenes.attitude import world_from_body
from horizon_bench.scenes.sequence import Sequence
from horizon_bench.scenes.spec import SequenceSpec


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
    """Write one rendered item and return its record (paths, checksums, sky fraction, visibility).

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
    sensor = spec.rig.sensor
    sun = _sun(seq, spec, frame, camera_name) if sensor.bloom + sensor.glare > 0.0 else None
    image = expose(rgb_cam, cal.camera, sensor, spec.seed, frame, camera_name, sun, sky_cam)
    seen = visibility.measure(grey(image) if image.ndim == 3 else image, cal.camera, g_cam, dip_rad)
    rel_img = Path("images") / camera_name / f"{frame:06d}.png"
    rel_mask = Path("masks") / camera_name / f"{frame:06d}.png"
    write_png(seq.root / rel_img, image, rgb=True)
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
    return ItemRecord(
        frame=int(frame),
        camera=str(camera_name),
        image=rel_img.as_posix(),
        mask=rel_mask.as_posix(),
        image_sha256=sha256_file(seq.root / rel_img),
        mask_sha256=sha256_file(seq.root / rel_mask),
        sky_fraction=float(sky_cam.mean()),
        visibility=seen.to_row(),
        exr=None if rel_exr is None else rel_exr.as_posix(),
    )


def _sun(seq: Sequence, spec: SequenceSpec, frame: int, camera_name: str) -> np.ndarray | None:
    """The direction to the sun in this item's camera frame (true attitude and mount), or None."""
    rows = seq.frames[(seq.frames["frame"] == frame) & (seq.frames["camera"] == camera_name)]
    r_wb = world_from_body(*(math.radians(float(rows.iloc[0][c])) for c in ("yaw_deg", "pitch_deg", "roll_deg")))
    return sun_in_camera(spec.sky, r_wb, seq.true_mount(camera_name).body_from_camera())
