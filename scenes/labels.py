"""Labels without pixels: the frame table of a sequence from its spec alone.

For every frame and camera: time, true attitude and position, the AHRS attitude, the true
horizon line (computed with the true mount), its roll and pitch, visibility and the true sky
fraction of the analytic mask. Image and mask paths stay empty until a renderer fills them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd
from horizon_bench.scenes import ahrs_model
from horizon_bench.scenes.attitude import Mount, world_down_in_camera, world_from_body
from horizon_bench.scenes.flight import Trajectory, fly
from horizon_bench.scenes.horizon import sky_fractions, true_horizons
from horizon_bench.scenes.rig import Rig
from horizon_bench.scenes.sequence import SCHEMA, camera_entry
from horizon_bench.scenes.spec import SequenceSpec

# Flight before the first frame, so that filters settle and latency has a past to look at.
LEAD_S = 30.0
# Frames of one camera whose horizons are searched together (progress is reported between chunks).
LABEL_CHUNK_FRAMES = 64


@dataclass(frozen=True)
class Labels:
    """Everything :func:`make_labels` derives from a spec."""

    spec: SequenceSpec
    rig: Rig
    true_mounts: dict[str, Mount]
    trajectory: Trajectory
    frames: pd.DataFrame


def frame_times(spec: SequenceSpec) -> np.ndarray:
    """Frame times in seconds, the first frame at t = 0."""
    return np.arange(spec.frames) / spec.frame_rate_hz


def make_labels(spec: SequenceSpec, progress: Callable[[int], None] | None = None) -> Labels:
    """The labelled frame table for ``spec``; deterministic in the spec (and its seed).

    ``progress`` is called with the number of frame-camera rows finished since the last call.
    """
    rig = spec.rig.model()
    tier = ahrs_model.resolve(spec.ahrs)
    true_mounts = {c.name: ahrs_model.true_mount(c.mount, tier.misalignment) for c in rig.cameras}
    t = frame_times(spec)
    traj = fly(spec.flight, spec.duration_s, spec.seed, lead_s=LEAD_S)
    idx = traj.index_of(t)
    ahrs = np.degrees(ahrs_model.ahrs_attitude(traj, spec.ahrs, t, spec.seed))
    yaw, pitch, roll = traj.yaw_rad[idx], traj.pitch_rad[idx], traj.roll_rad[idx]
    r_wb = world_from_body(yaw, pitch, roll)
    altitude = traj.altitude_m[idx]
    earth = spec.world.model()
    dips = np.array([earth.dip_rad(h) for h in altitude])
    rows = []
    for cal in rig.cameras:
        g_all = world_down_in_camera(r_wb, true_mounts[cal.name].body_from_camera())
        # Frames in chunks: searched together, and progress reported between chunks.
        for k0 in range(0, spec.frames, LABEL_CHUNK_FRAMES):
            chunk = slice(k0, k0 + LABEL_CHUNK_FRAMES)
            truths = true_horizons(cal.camera, g_all[chunk], dips[chunk])
            skies = sky_fractions(cal.camera, g_all[chunk], dips[chunk])
            for k, truth, sky in zip(range(k0, k0 + len(truths)), truths, skies.tolist(), strict=True):
                line = truth.line
                rows.append(
                    {
                        "frame": k,
                        "camera": cal.name,
                        "t_s": float(t[k]),
                        "image": None,
                        "mask": None,
                        "yaw_deg": math.degrees(yaw[k]),
                        "pitch_deg": math.degrees(pitch[k]),
                        "roll_deg": math.degrees(roll[k]),
                        "ahrs_yaw_deg": float(ahrs[k, 0]),
                        "ahrs_pitch_deg": float(ahrs[k, 1]),
                        "ahrs_roll_deg": float(ahrs[k, 2]),
                        "altitude_m": float(altitude[k]),
                        "visible": truth.visible,
                        "gt_nx": line.nx if line else math.nan,
                        "gt_ny": line.ny if line else math.nan,
                        "gt_d": line.d if line else math.nan,
                        "gt_roll_deg": line.roll_deg if line else math.nan,
                        "gt_pitch_deg": line.pitch_deg if line else math.nan,
                        "sky_fraction": sky,
                        "north_m": float(traj.position_m[idx[k], 0]),
                        "east_m": float(traj.position_m[idx[k], 1]),
                        "speed_mps": float(np.linalg.norm(traj.velocity_mps[idx[k]])),
                        "dip_deg": math.degrees(dips[k]),
                    }
                )
                if progress is not None:
                    progress(1)
    frames = pd.DataFrame(rows)
    frames["image"] = frames["image"].astype("string")
    frames["mask"] = frames["mask"].astype("string")
    frames = frames.sort_values(["frame", "camera"], kind="stable").reset_index(drop=True)
    return Labels(spec, rig, true_mounts, traj, frames)


def sequence_meta(labels: Labels, renderer: dict[str, str]) -> dict:
    """The content of sequence.json for these labels and a renderer's name and version."""
    spec = labels.spec
    return {
        "schema": SCHEMA,
        "seed": spec.seed,
        "spec": spec.resolved(),
        "renderer": renderer,
        "cameras": {c.name: camera_entry(c, labels.true_mounts[c.name]) for c in labels.rig.cameras},
        "world": spec.world.model().to_dict(),
        "frame_rate_hz": spec.frame_rate_hz,
        "frames": spec.frames,
    }
