"""A simulated AHRS prior for labelled footage that has no AHRS: the labels' attitude plus the
errors of a named tier, drawn by the one output-level model of :mod:`scenes.ahrs_model` (bias,
Gauss-Markov drift, white noise, latency and the camera's misalignment), so that prior-based
detectors can be scored on real pictures.

Time is each frame's ``t_s`` as its importer wrote it: the timestamps (``flight --times``), the
frame rate (a video's, ``--frame-rate``, KITTI's 10 Hz), or one second per image where the set
gives none (HLW, Horizon-UAV). Frames of separate clips get independent draws, each from the seed
and the clip's name (``core.seeding.sub_seed(seed, "simulated-ahrs", clip)``); within a clip the
drift is one process on a 10 ms grid from the clip's first frame, shared by its cameras, as one
AHRS on the airframe (frames of one time read one output). The clip is, per importer: each HLW
image; a Horizon-UAV file's name without its trailing ``_N`` (the video segment it was cut from);
an SMD video; a KITTI drive; a flight recording (all its cameras).

The tier's misalignment turns the camera's true mount away from its calibrated one, as in a
rendered flight: the AHRS measures the airframe, whose attitude is the label's through the true
mount, while detectors read the prior through the calibrated one. Latency reads the labels'
attitude ``latency_s`` earlier, linearly between the clip's labelled frames (a clip of one labelled
frame has no known motion, so latency has no effect there). A frame without a label gets the labels'
attitude interpolated to its time, held before the clip's first label and after its last (the
sequence's prior is finite on every row or on none); a clip without any label is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from horizon_bench.benchmark.importers.common import ImportInputError
from horizon_bench.core.errors import InvalidParameterError
from horizon_bench.core.seeding import sub_seed
from horizon_bench.scenes import ahrs_model
from horizon_bench.scenes.calibration import Calibration
from horizon_bench.scenes.flight import Trajectory
from horizon_bench.scenes.horizon import attitude_from_line
from horizon_bench.scenes.spec import AHRS_TIERS, AhrsSpec

DEFAULT_SEED = 0
DRIFT_STEP_S = 0.01  # the drift's grid: 100 Hz, an AHRS output rate; its shortest correlation time is 20 s
PRIOR_COLUMNS = ("ahrs_yaw_deg", "ahrs_pitch_deg", "ahrs_roll_deg")


@dataclass(frozen=True)
class SimulatedAhrs:
    """Which tier's errors to draw (one of ``scenes.spec.AHRS_TIERS``) and from which seed (>= 0)."""

    tier: str
    seed: int = DEFAULT_SEED

    def __post_init__(self) -> None:
        if self.tier not in AHRS_TIERS:
            raise InvalidParameterError("--simulated-ahrs", self.tier, f"must be one of {', '.join(AHRS_TIERS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**63:
            raise InvalidParameterError("--seed", self.seed, "must be a whole number from 0 to 2**63 - 1")

    def meta(self, clips: int) -> dict[str, Any]:
        """The ``spec.ahrs`` entry of sequence.json: the tier, marked simulated, with its seed."""
        return {"tier": self.tier, "simulated": True, "seed": self.seed, "model": "output", "clips": clips}


def prior_source(meta: dict[str, Any]) -> str:
    """How a sequence's AHRS prior came about, for a table: its tier (``recorded`` for a flight log,
    ``none``), or ``simulated (TIER)`` for a prior drawn over an imported sequence's labels."""
    ahrs = meta["spec"]["ahrs"]
    return f"simulated ({ahrs['tier']})" if ahrs.get("simulated") else str(ahrs["tier"])


def _clip_trajectory(grid_t: np.ndarray, t: np.ndarray, ypr_rad: np.ndarray) -> Trajectory:
    """The labels' attitude (radians, at times ``t``) on ``grid_t`` as the trajectory the output
    model reads; it reads only the times and the attitude, so the motion fields are zeros."""
    zeros = np.zeros((len(grid_t), 3))
    yaw, pitch, roll = (np.interp(grid_t, t, a) for a in (np.unwrap(ypr_rad[:, 0]), ypr_rad[:, 1], ypr_rad[:, 2]))
    return Trajectory(grid_t, zeros, zeros, zeros, yaw, pitch, roll, zeros, zeros)


def simulate_prior(
    frames: pd.DataFrame, cals: dict[str, Calibration], sim: SimulatedAhrs, clips: pd.Series | list[str]
) -> pd.DataFrame:
    """``frames`` with the ahrs_* columns (degrees) replaced by the labels' attitude plus ``sim``'s
    errors; ``clips`` names each row's clip (same order as ``frames``). Every clip needs a labelled
    frame: its unlabelled frames get the labels' attitude interpolated in time (held at the ends)."""
    tier = ahrs_model.resolve(AhrsSpec(tier=sim.tier))
    clip = np.asarray(list(clips), dtype=object)
    labelled = frames["labelled"].to_numpy(bool)
    bare = sorted(set(clip) - set(clip[labelled]))
    if bare:
        raise ImportInputError(
            f"--simulated-ahrs {sim.tier}: {len(bare)} clip(s) have no labelled frame (e.g. {bare[0]!r}); the prior"
            " is the labels' attitude, so every clip needs at least one label"
        )
    camera = frames["camera"].to_numpy(object)
    t = frames["t_s"].to_numpy(float)
    # The airframe's attitude: each labelled line seen through its camera's true (misaligned) mount.
    ypr = np.zeros((len(frames), 3))
    ypr[:, 0] = frames["yaw_deg"].to_numpy(float)
    for name in sorted(set(camera[labelled])):
        on = labelled & (camera == name)
        body_from_camera = ahrs_model.true_mount(cals[name].mount, tier.misalignment).body_from_camera()
        gt = [frames[c].to_numpy(float)[on] for c in ("gt_nx", "gt_ny", "gt_d")]
        ypr[on, 1], ypr[on, 2] = attitude_from_line(*gt, body_from_camera)
    ypr = np.radians(ypr)
    prior = np.empty((len(frames), 3))
    for name, members in sorted(pd.Series(clip).groupby(clip, sort=False).indices.items()):
        known = members[labelled[members]]
        # One AHRS on the airframe: its cameras' labels at one time are averaged, their frames at
        # one time read the same output.
        t_known, at = np.unique(t[known], return_inverse=True)
        ypr_known = np.stack([np.bincount(at, ypr[known, k]) / np.bincount(at) for k in range(3)], -1)
        t_out, back = np.unique(t[members], return_inverse=True)
        t0 = float(t_out[0])
        grid_t = t0 + DRIFT_STEP_S * np.arange(max(2, round((float(t_out[-1]) - t0) / DRIFT_STEP_S) + 1))
        traj = _clip_trajectory(grid_t, t_known, ypr_known)
        out = ahrs_model.output_model(traj, tier, t_out, sub_seed(sim.seed, "simulated-ahrs", name))
        prior[members] = np.degrees(out[back])
    result = frames.copy()
    result[list(PRIOR_COLUMNS)] = prior
    return result


def clip_of_name(stem: str) -> str:
    """A Horizon-UAV file stem's clip: the name without its trailing ``_N`` frame index."""
    head, sep, tail = stem.rpartition("_")
    return head if sep and head and tail.isdigit() else stem


def with_simulated_prior(
    frames: pd.DataFrame, cals: dict[str, Calibration], sim: SimulatedAhrs | None, clips: pd.Series | list[str]
) -> tuple[pd.DataFrame, dict[str, Any] | None]:
    """``frames`` with ``sim``'s prior and its sequence.json entry; unchanged and None without ``sim``.
    A simulated prior needs labelled frames: without any it is refused."""
    if sim is None:
        return frames, None
    labelled = frames["labelled"].to_numpy(bool)
    if not labelled.any():
        raise ImportInputError(
            f"--simulated-ahrs {sim.tier}: no frame has a label; the prior is the labels' attitude plus the tier's"
            " errors (give --labels)"
        )
    return simulate_prior(frames, cals, sim, clips), sim.meta(len(set(clips)))


def from_options(tier: str | None, seed: int | None) -> SimulatedAhrs | None:
    """The prior the options ``--simulated-ahrs TIER`` and ``--seed N`` ask for (None without a tier;
    the seed defaults to :data:`DEFAULT_SEED`); a seed without a tier is refused."""
    if tier is None:
        if seed is not None:
            raise InvalidParameterError("--seed", seed, "seeds a simulated prior: give --simulated-ahrs TIER too")
        return None
    return SimulatedAhrs(tier, DEFAULT_SEED if seed is None else seed)
