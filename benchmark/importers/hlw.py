"""Horizon Lines in the Wild (Workman, Zhai, Jacobs, BMVC 2016) as a sequence directory.

The dataset's folder holds ``images/`` (sub-folders by model), ``split/{train,val,test,...}.txt``
(image paths relative to ``images/``, one per line; a path that leads out of ``images/``, through
``..`` or a symbolic link, is refused) and ``metadata.csv`` (per image: name, then the
left and right horizon points in pixels relative to the image centre, y up; see
:mod:`benchmark.importers.labels`). HLW has no camera model and no AHRS: each image size becomes
one camera (``hlw-WxH``) with square pixels, the principal point at the centre and a nominal
horizontal field of view (``--hfov-deg``); the horizon error HLW scores (border gaps over the
image height) does not depend on that choice, the pitch angles do.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import pandas as pd
from horizon_bench.benchmark.importers.common import (
    ImportInputError,
    SequenceWriter,
    frame_row,
    line_from_points,
    read_text,
    sequence_meta,
)
from horizon_bench.benchmark.importers.labels import read_point_labels
from horizon_bench.benchmark.importers.simulated_ahrs import SimulatedAhrs, with_simulated_prior
from horizon_bench.core.names import check_name
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.camera import Camera


def split_names(root: Path, split: str | None, labels: dict) -> list[str]:
    """Image names of a split (all labelled images without one), in the split file's order."""
    if split is None:
        return list(labels)
    path = root / "split" / f"{check_name('--split', split)}.txt"
    if not path.is_file():
        have = sorted(p.stem for p in (root / "split").glob("*.txt")) if (root / "split").is_dir() else []
        raise ImportInputError(f"--split {split!r}: no {path} (splits here: {', '.join(have) or 'none'})")
    names = [line.strip() for line in read_text(path, "--split").splitlines() if line.strip()]
    missing = [n for n in names if n not in labels]
    if missing:
        raise ImportInputError(
            f"{root / 'metadata.csv'}: {len(missing)} image(s) of split {split!r} have no label (e.g. {missing[0]!r});"
            " the split and the metadata must name the same images"
        )
    return names


def inside_images(root: Path, names: list[str], listed_in: Path) -> None:
    """Refuse (one line naming ``listed_in``) an image name that leads out of ``root/images`` once
    ``..`` and symbolic links are followed: a dataset's list must not import other files."""
    images = (root / "images").resolve()
    for name in names:
        if not (images / name).resolve().is_relative_to(images):
            raise ImportInputError(
                f"{listed_in}: image {name!r} lies outside {root / 'images'} (after '..' and symbolic links);"
                " HLW names images by their path inside images/"
            )


def import_hlw(
    root: str | Path,
    out: str | Path,
    split: str | None = "test",
    hfov_deg: float = 60.0,
    limit: int | None = None,
    simulated: SimulatedAhrs | None = None,
) -> Path:
    """Import HLW images of ``split`` (or all labelled ones) from ``root``, with ``simulated``'s prior
    drawn for each image on its own; returns the sequence directory."""
    r = Path(root)
    labels = read_point_labels(r / "metadata.csv")
    names = split_names(r, split, labels)[:limit]
    inside_images(r, names, r / "split" / f"{split}.txt" if split else r / "metadata.csv")
    missing = [n for n in names if not (r / "images" / n).is_file()]
    if missing:
        raise ImportInputError(f"{r / 'images'}: {len(missing)} labelled image(s) are missing, e.g. {missing[0]!r}")
    cals: dict[str, Calibration] = {}
    rows = []
    with SequenceWriter(out) as writer:
        for k, name in enumerate(names):
            image = cv2.imread(str(r / "images" / name), cv2.IMREAD_UNCHANGED)
            if image is None:
                raise ImportInputError(f"{r / 'images' / name}: cannot be read as an image")
            h, w = image.shape[:2]
            cam_name = f"hlw-{w}x{h}"
            if cam_name not in cals:
                cals[cam_name] = Calibration(Camera.from_fov(w, h, hfov_deg), name=cam_name)
            cal = cals[cam_name]
            left, right = labels[name].pixels(w, h, str(r / "metadata.csv"))
            truth = line_from_points(cal, left, right)
            if truth is None:
                raise ImportInputError(f"{r / 'metadata.csv'}: the label of {name!r} has two equal points")
            row = frame_row(k, cam_name, float(k), "", cal, truth=truth)
            row["image"], row["image_sha256"] = writer.image(cam_name, k, image)
            row["source_image"] = name
            rows.append(row)
        source = {"dataset": "HLW", "root": str(r), "split": split, "hfov_deg": hfov_deg}
        frames, prior = with_simulated_prior(pd.DataFrame(rows), cals, simulated, [r["source_image"] for r in rows])
        meta = sequence_meta("hlw", cals, "dataset", source, len(rows), None, has_ahrs=False, simulated_ahrs=prior)
        return writer.finish(frames, meta)
