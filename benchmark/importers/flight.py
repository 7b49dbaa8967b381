"""A flight recording as a sequence directory: frames of one or more cameras (video or image
folders) with their times, the AHRS attitude interpolated to each frame time, the calibrated
camera and mount, and optional hand labels as the truth. A labelled recording without a log
(``ahrs`` left out) gets a simulated prior instead (:mod:`benchmark.importers.simulated_ahrs`).

Several cameras are described by a small TOML file (paths relative to it)::

    ahrs = "flight.csv"
    [ahrs_columns]            # optional: names and units the guess would not find
    units = "deg"
    [[cameras]]
    name = "left"
    calib = "left.yaml"       # OpenCV YAML or the project's TOML/JSON form (with a mount)
    video = "left.avi"        # or: images = "left/" with frame_rate_hz or times = "left-times.csv"
    labels = "left-labels.csv"
    time_offset_s = 0.0       # log time of the camera's first frame
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd
from horizon_bench.benchmark.importers.ahrs_log import AhrsColumns, AhrsLog, read_ahrs_log
from horizon_bench.benchmark.importers.common import (
    ImportInputError,
    SequenceWriter,
    frame_row,
    line_from_points,
    sequence_meta,
)
from horizon_bench.benchmark.importers.frames import (
    check_frame_rate,
    folder_images,
    read_image_file,
    regular_times,
    times_from_csv,
    video_frames,
)
from horizon_bench.benchmark.importers.labels import PointLabel, match_labels, read_point_labels
from horizon_bench.benchmark.importers.simulated_ahrs import SimulatedAhrs, with_simulated_prior
from horizon_bench.core.errors import InvalidParameterError, require_finite
from horizon_bench.core.names import check_name
from horizon_bench.scenes.calibration import Calibration, load_calibration
from horizon_bench.scenes.spec import load_toml_model
from pydantic import BaseModel, ConfigDict, Field, field_validator


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CameraSource(_Model):
    """One camera of a recording: its frames, calibration, optional labels and clock offset."""

    name: str | None = None
    calib: Path
    camera: str | None = None  # which camera of a calibration file that holds several
    video: Path | None = None
    images: Path | None = None
    frame_rate_hz: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    times: Path | None = None
    labels: Path | None = None
    time_offset_s: float = Field(default=0.0, allow_inf_nan=False)

    @field_validator("name")
    @classmethod
    def _one_path_component(cls, value: str | None) -> str | None:
        # The name becomes images/NAME/: the project's one rule for names that become folders.
        if value is not None:
            try:
                check_name("name", value)
            except InvalidParameterError as exc:
                raise ValueError(exc.allowed) from None
        return value


class FlightConfig(_Model):
    ahrs: Path | None = None  # none: labelled footage given a simulated prior (--simulated-ahrs)
    ahrs_columns: AhrsColumns = AhrsColumns()
    cameras: list[CameraSource] = Field(min_length=1)


def load_flight_config(path: str | Path) -> tuple[list[CameraSource], Path | None, AhrsColumns]:
    """Read a flight TOML; relative paths are resolved against its folder."""
    p = Path(path)
    cfg = load_toml_model(p, FlightConfig, "flight", ImportInputError)[0]
    base = p.parent

    def rel(x: Path | None) -> Path | None:
        return None if x is None else (x if x.is_absolute() else base / x)

    sources = [
        c.model_copy(update={k: rel(getattr(c, k)) for k in ("calib", "video", "images", "times", "labels")})
        for c in cfg.cameras
    ]
    return sources, rel(cfg.ahrs), cfg.ahrs_columns


def sources_from_options(
    config: Path | None,
    ahrs: Path | None,
    columns: AhrsColumns,
    calib: Path | None = None,
    camera: str | None = None,
    name: str | None = None,
    video: Path | None = None,
    images: Path | None = None,
    frame_rate: float | None = None,
    times: Path | None = None,
    labels: Path | None = None,
    time_offset: float = 0.0,
    simulated: bool = False,
) -> tuple[list[CameraSource], Path | None, AhrsColumns]:
    """What ``import flight`` imports: the cameras, AHRS log and log columns of a flight TOML
    (``config``; ``ahrs`` and any column given override its own), or of the one camera the other
    options name (then ``ahrs`` and ``calib`` are required; ``ahrs`` not where a prior is
    ``simulated``). Mixing the two is refused; each value is checked by the rule of a flight TOML's
    camera table, named by its option."""
    if config is not None:
        if any(v is not None for v in (video, images, calib, labels, times, frame_rate)):
            raise ImportInputError("--config names the cameras; do not combine it with --video/--images/--calib")
        sources, log, cfg_columns = load_flight_config(config)
        given = any(v is not None for v in vars(columns).values())
        return sources, ahrs or log, columns if given else cfg_columns
    if (ahrs is None and not simulated) or calib is None:
        raise ImportInputError("--ahrs LOG.csv and --calib CALIB are required (or --config FLIGHT.toml)")
    if frame_rate is not None:
        check_frame_rate("--frame-rate", frame_rate)
    if name is not None:
        check_name("--name", name)
    require_finite("--time-offset", time_offset)
    src = CameraSource(name=name, calib=calib, camera=camera, video=video, images=images, frame_rate_hz=frame_rate,
                       times=times, labels=labels, time_offset_s=time_offset)  # fmt: skip
    return [src], ahrs, columns


def _frames(src: CameraSource, where: str) -> tuple[list[str], Iterator[tuple[int, np.ndarray]], np.ndarray | None]:
    """Frame names, an iterator of (index, image), and the times if known up front (else None:
    a video's times follow from its frame rate as frames are read)."""
    if (src.video is None) == (src.images is None):
        raise ImportInputError(f"{where}: give exactly one of a video (--video) or an image folder (--images)")
    if src.video is not None:
        if src.times is not None:
            raise ImportInputError(f"{where}: --times is for an image folder; a video's frames are timed by its rate")
        fps, it = video_frames(src.video)
        rate = src.frame_rate_hz or fps
        if not math.isfinite(rate):
            raise ImportInputError(f"{src.video}: the video gives no frame rate; give --frame-rate HZ")
        return [], it, np.array([rate])
    files = folder_images(src.images)
    names = [f.name for f in files]
    if src.times is not None:
        t = times_from_csv(src.times, names)
    elif src.frame_rate_hz is not None:
        t = regular_times(len(files), src.frame_rate_hz, where)
    else:
        raise ImportInputError(f"--images {src.images}: give the frames' times with --times CSV or --frame-rate HZ")
    return names, ((k, read_image_file(f)) for k, f in enumerate(files)), t


def _labels_by_index(src: CameraSource, names: list[str]) -> dict[int, PointLabel]:
    if src.labels is None:
        return {}
    labels = read_point_labels(src.labels)
    if names:  # an image folder: labels name its files
        match_labels(labels, names, src.labels, "image folder")
        index = {n: k for k, n in enumerate(names)}
        return {index[n]: lab for n, lab in labels.items()}
    out = {}
    for name, lab in labels.items():  # a video: labels name frame numbers
        stem = Path(name).stem
        if not stem.isdigit():
            raise ImportInputError(
                f"{src.labels}: label {name!r} does not name a frame of the video; names must be frame numbers"
            )
        out[int(stem)] = lab
    return out


def _import_camera(writer: SequenceWriter, src: CameraSource, cal: Calibration, log: AhrsLog | None) -> list[dict]:
    where = f"camera {cal.name}"
    names, items, times = _frames(src, where)
    labels = _labels_by_index(src, names)
    rate = float(times[0]) if not names else None
    rows = []
    used = set()
    cam = cal.camera
    for k, image in items:
        if image.shape[:2] != (cam.height, cam.width):
            raise ImportInputError(
                f"{src.video or src.images}: frame {k} is {image.shape[1]} x {image.shape[0]} px, the calibration"
                f" {src.calib} is for {cam.width} x {cam.height}"
            )
        t_src = k / rate if rate is not None else float(times[k])
        t_log = t_src + src.time_offset_s
        if log is None:  # labelled footage without a log: its prior is drawn after (simulated_ahrs)
            yaw = pitch = roll = alt = np.full(1, math.nan)
        else:
            yaw, pitch, roll, alt = log.at(np.array([t_log]), [f"frame {k} of camera {cal.name}"])
        truth = None
        if k in labels:
            left, right = labels[k].pixels(cam.width, cam.height, str(src.labels))
            truth = line_from_points(cal, left, right)
            if truth is None:
                raise ImportInputError(f"{src.labels}: the label of frame {k} has equal points or lies off the lens")
            used.add(k)
        row = frame_row(k, cal.name, t_log, "", cal, (yaw[0], pitch[0], roll[0]), truth, float(alt[0]))
        row["image"], row["image_sha256"] = writer.image(cal.name, k, image)
        rows.append(row)
    unused = sorted(set(labels) - used)
    if unused:
        raise ImportInputError(
            f"{src.labels}: {len(unused)} label(s) name frames the video does not have (e.g. frame {unused[0]};"
            f" it has {len(rows)} frames)"
        )
    return rows


def import_flight(
    sources: list[CameraSource],
    ahrs: str | Path | None,
    columns: AhrsColumns,
    out: str | Path,
    simulated: SimulatedAhrs | None = None,
) -> Path:
    """Import a recording with its AHRS log ``ahrs``, or without one (None) and ``simulated``'s prior
    drawn over its labels, all cameras as one clip; returns the sequence directory. Nothing is left
    at ``out`` on an error."""
    if simulated is not None and ahrs is not None:
        raise ImportInputError(
            f"--simulated-ahrs {simulated.tier}: this recording has a measured AHRS log ({ahrs}); a simulated prior"
            " is for labelled footage without one"
        )
    if ahrs is None and simulated is None:
        raise ImportInputError("--ahrs LOG.csv is required (or --simulated-ahrs TIER with --labels)")
    log = None if ahrs is None else read_ahrs_log(ahrs, columns)
    cals: dict[str, Calibration] = {}
    for src in sources:
        cal = load_calibration(src.calib, src.camera)
        name = check_name("camera name (set it with --name)", src.name or src.camera or cal.name)
        if name in cals:
            raise ImportInputError(f"camera name {name!r} is used twice; give each camera its own name")
        cals[name] = Calibration(cal.camera, cal.mount, name)
    with SequenceWriter(out) as writer:
        rows = []
        for src, cal in zip(sources, cals.values(), strict=True):
            rows += _import_camera(writer, src, cal, log)
        frames, prior = with_simulated_prior(pd.DataFrame(rows), cals, simulated, ["recording"] * len(rows))
        labelled = bool(frames["labelled"].any())
        source = {
            "ahrs_log": None if ahrs is None else str(ahrs),
            "cameras": {n: {k: str(v) for k, v in s.model_dump().items() if v is not None}
                        for n, s in zip(cals, sources, strict=True)},
        }  # fmt: skip
        meta = sequence_meta(
            "flight", cals, "hand-labelled" if labelled else "none", source,
            int(frames.frame.max()) + 1, None, has_ahrs=log is not None, simulated_ahrs=prior,
        )  # fmt: skip
        return writer.finish(frames, meta)
