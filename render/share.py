"""Images shared between sequences whose pictures are the same.

The AHRS prior is a label, not part of the picture: two sequences of the same spec and seed that
differ only in their AHRS tier show the same images, unless the tier also turns the camera's true
mount (its misalignment), which moves the picture. So a sibling sequence (another directory
beside this one) is a donor when its picture key matches ours: the resolved spec without the
parts that never reach a pixel (``ahrs``, name, description, frame count), the true mount and
intrinsics of every camera, the world and the render settings. Each item is then shared only
where the donor's row has the very same true pose (time, attitude, position), by a hard link
(a copy across file systems) whose checksum must equal the one the donor recorded. A sibling of
the very same spec is no donor: two directories of one sequence are copies someone asked for
(a determinism check, a timing), each rendered on its own.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import pandas as pd
from horizon_bench.core.files import sha256_file, temporary_beside
from horizon_bench.core.tables import VISIBILITY_COLUMNS, frames_path, read_frames
from horizon_bench.render.settings import SETTINGS_KEY

NOT_IN_PICTURE = ("ahrs", "name", "description", "frames")
POSE_COLUMNS = ("t_s", "yaw_deg", "pitch_deg", "roll_deg", "north_m", "east_m", "altitude_m")
FILE_COLUMNS = ("image", "mask")


def picture_key(meta: dict[str, Any]) -> dict[str, Any] | None:
    """What decides a sequence's pictures, apart from each frame's true pose; None where unknown
    (no spec or no render settings: an imported or a labels-only sequence)."""
    spec, settings = meta.get("spec"), meta.get(SETTINGS_KEY)
    cams = meta.get("cameras")
    if not isinstance(spec, dict) or not isinstance(settings, dict) or not isinstance(cams, dict):
        return None
    cameras = {}
    for name, entry in cams.items():
        if not isinstance(entry, dict):
            return None
        true = entry.get("mount_true", entry.get("mount"))
        cameras[name] = {**{k: v for k, v in entry.items() if k not in ("mount", "mount_true")}, "mount_true": true}
    return {
        "spec": {k: v for k, v in spec.items() if k not in NOT_IN_PICTURE},
        "cameras": cameras,
        "world": meta.get("world"),
        "settings": settings,
    }


def _meta(path: Path) -> dict | None:
    try:
        meta = json.loads((path / "sequence.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return meta if isinstance(meta, dict) else None


def donors(root: Path) -> list[Path]:
    """Sibling sequence directories whose pictures are this one's (by :func:`picture_key`)."""
    mine = _meta(root)
    key = picture_key(mine) if mine else None
    if key is None or not root.parent.is_dir():
        return []
    found = []
    for p in sorted(root.parent.iterdir()):
        if p.resolve() == root.resolve() or not (p / "sequence.json").is_file():
            continue
        meta = _meta(p)
        if meta is not None and meta.get("spec") != mine.get("spec") and picture_key(meta) == key:
            found.append(p)
    return found


def _link(src: Path, dst: Path) -> None:
    """``dst`` as a hard link to ``src`` (a copy across file systems), replacing it atomically."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    # The temporaries' own name, so that a killed run's is cleared when the lock is next taken;
    # made free again for the link (under the sequence's lock nobody else takes it meanwhile).
    fd, tmp = temporary_beside(dst)
    os.close(fd)
    os.unlink(tmp)
    try:
        os.link(src, tmp)
    except OSError:
        shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


def _same_pose(a, b) -> bool:
    return all(c in a and c in b and float(a[c]) == float(b[c]) for c in POSE_COLUMNS)


def share_from_siblings(root: Path, frames: pd.DataFrame, todo: list[tuple[int, str]]) -> list[dict]:
    """Result rows (as the worker's records give them) for the items of ``todo`` that a donor
    holds with the same true pose, linked into ``root`` and verified by checksum."""
    want = set(todo)
    if not want:
        return []
    mine = frames.set_index(["frame", "camera"], drop=False)
    results = []
    for donor in donors(root):
        try:
            theirs = read_frames(frames_path(donor))
        except Exception:  # a donor being rewritten or broken: just not a donor
            continue
        if "image_sha256" not in theirs:
            continue
        for row in theirs.itertuples(index=False):
            d = row._asdict()
            item = (int(d["frame"]), str(d["camera"]))
            if item not in want or not all(isinstance(d.get(f"{c}_sha256"), str) for c in FILE_COLUMNS):
                continue
            if item not in mine.index or not _same_pose(mine.loc[item], d):
                continue
            if isinstance(d.get("exr"), str):  # an EXR has no checksum to verify: render it instead
                continue
            ok = True
            for c in FILE_COLUMNS:
                rel = d.get(c)
                src, dst = donor / str(rel), root / str(rel)
                if not isinstance(rel, str) or not src.is_file() or Path(rel).is_absolute() or ".." in Path(rel).parts:
                    ok = False
                    break
                _link(src, dst)
                if sha256_file(dst) != d[f"{c}_sha256"]:
                    dst.unlink(missing_ok=True)
                    ok = False
                    break
            if not ok:
                continue
            out = {"frame": item[0], "camera": item[1], "sky_fraction": float(d["sky_fraction"])}
            for c in FILE_COLUMNS:
                out[c], out[f"{c}_sha256"] = d[c], d[f"{c}_sha256"]
            for c in VISIBILITY_COLUMNS:
                if c in d:
                    out[c] = d[c]
            if isinstance(d.get("exposure_ev"), float) and math.isfinite(d["exposure_ev"]):
                out["exposure_ev"] = d["exposure_ev"]
            results.append(out)
            want.discard(item)
        if not want:
            break
    return results
