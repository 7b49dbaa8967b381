"""How often the fixed-point detector picks the floating-point detector's candidate.

Per frame and camera both detectors run on the same image and prior; a pair agrees when both are
invalid or both pick the same (rotation, shift) candidate, is a neighbour when the picks differ
by at most one step in each, and otherwise differs. Images come from a sequence's files, or,
for a labels-only sequence, from the analytic truth (``benchmark.synthetic``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from horizon_bench.detector.base import Detection, FrameInput, make_detector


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


def compare_pair(float_det, fxp_det, image: np.ndarray, frame: FrameInput, out: Agreement) -> None:
    """Run both detectors on one image and tally the outcome into ``out``."""
    tally(float_det.detect(image, frame), fxp_det.detect(image, frame), float_det.params, out)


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


def compare_sequence(root: Path, formats: str = "generous", params: dict | None = None) -> Agreement:
    """Agreement over every frame and camera of a sequence (analytic images if it has none)."""
    from horizon_bench.benchmark.synthetic import horizon_image
    from horizon_bench.detector.runner import read_image
    from horizon_bench.scenes.attitude import Attitude
    from horizon_bench.scenes.sequence import read_sequence

    seq = read_sequence(root)
    params = params or {}
    float_det = make_detector("gradient-sampling", params)
    fxp_det = make_detector("gradient-sampling-fxp", {**params, "formats": formats})
    out = Agreement()
    for row in seq.frames.itertuples(index=False):
        cal = seq.calibration(row.camera)
        if isinstance(row.image, str):
            img = read_image(seq, row.image)
        else:
            att = Attitude(row.yaw_deg, row.pitch_deg, row.roll_deg)
            img = horizon_image(cal.camera, att, seq.true_mount(row.camera), seed=int(row.frame))
        compare_pair(float_det, fxp_det, img, FrameInput(cal, row.ahrs_yaw_deg, row.ahrs_pitch_deg, row.ahrs_roll_deg),
                     out)  # fmt: skip
    return out
