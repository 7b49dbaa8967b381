"""How often the fixed-point detector picks the floating-point detector's candidate.

Per frame and camera both detectors run on the same image and prior; a pair agrees when both are
invalid or both pick the same (rotation, shift) candidate, is a neighbour when the picks differ
by at most one step in each, and otherwise differs. Images come from a sequence's files, or,
for a labels-only sequence, from the analytic truth (``scenes.synthetic``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from horizon_bench.detector.base import Detection, make_detector
from horizon_bench.detector.frames import detect_frames
from horizon_bench.detector.runner import read_image
from horizon_bench.scenes.attitude import Attitude
from horizon_bench.scenes.sequence import Sequence, read_sequence
from horizon_bench.scenes.synthetic import horizon_image


@dataclass
class Agreement:
    pairs: int = 0
    same: int = 0
    neighbour: int = 0
    other: int = 0
    validity: int = 0  # one valid, the other not
    overflow_frames: int = 0  # pairs where the fixed-point datapath counted any overflow

    @property
    def same_pct(self) -> float:
        return 100.0 * self.same / self.pairs if self.pairs else float("nan")

    def to_dict(self) -> dict:
        return {**asdict(self), "same_pct": self.same_pct}


def _index(det, step_deg: float) -> tuple[int, int]:
    return round(det.extra["rotation_deg"] / step_deg), int(det.extra["shift_index"])


def tally(a: Detection, b: Detection, p, out: Agreement) -> None:
    """Tally one pair of detections (float ``a``, fixed point ``b``; ``p`` the search's parameters,
    for its steps) into ``out``; the sweep calls it on detections it has already made."""
    out.pairs += 1
    out.overflow_frames += int(b.extra.get("columns", {}).get("ovf_total", 0) > 0)
    if a.valid != b.valid:
        out.validity += 1
        return
    if not a.valid:
        out.same += 1
        return
    ka, kb = _index(a, p.deg_step), _index(b, p.deg_step)
    if ka == kb:
        out.same += 1
    elif abs(ka[0] - kb[0]) <= 1 and abs(ka[1] - kb[1]) <= 1:
        out.neighbour += 1
    else:
        out.other += 1


def frame_image(seq: Sequence, row, analytic: bool) -> np.ndarray | None:
    """The image of frame row ``row`` of ``seq``: the analytic image from the exact truth
    (``analytic``; ``scenes.synthetic``, with the row's horizon dip where it has one),
    else its file as stored; None where it has no file (a frame without an image is a miss)."""
    if analytic:
        dip = getattr(row, "dip_deg", 0.0)
        dip = math.radians(dip) if math.isfinite(dip) else 0.0  # an imported frame's may be missing
        return horizon_image(seq.calibration(row.camera).camera, Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg),
                             seq.true_mount(row.camera), dip_rad=dip, seed=int(row.frame))  # fmt: skip
    return read_image(seq, row.image) if isinstance(row.image, str) else None


def compare_sequence(root: Path, formats: str = "generous", params: dict | None = None,
                     fixed_params: dict | None = None) -> Agreement:  # fmt: skip
    """Agreement over every frame and camera of a sequence (analytic images where it has none):
    the search with ``params`` against the datapath with ``formats`` and the same ``params``, plus
    ``fixed_params`` of its own (``model``, say). Each image is read once for both detectors, which
    step through the frames side by side, so a long full-size sequence is never held in memory."""
    seq = read_sequence(root)
    params = params or {}
    float_det = make_detector("gradient-sampling", params)
    fxp_det = make_detector("gradient-sampling-fxp", {**params, **(fixed_params or {}), "formats": formats})
    rows = list(seq.frames.reset_index(drop=True).itertuples())
    cals = {c: seq.calibration(c) for c in seq.camera_names}
    out = Agreement()

    @lru_cache(maxsize=2)
    def image_at(index: int) -> np.ndarray | None:
        row = rows[index]
        return frame_image(seq, row, not isinstance(row.image, str))

    def image(row):
        return image_at(row.Index)

    pairs = zip(detect_frames(float_det, rows, image, cals), detect_frames(fxp_det, rows, image, cals), strict=True)
    for (_, a), (_, b) in pairs:
        tally(a, b, float_det.params, out)
    return out
