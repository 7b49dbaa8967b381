"""``robust``: the AHRS prior and the image weighed together, with a confidence and an honest
"no horizon" (docs/design.md, "The robust detector").

1. **Coarse: which split of the image, given the prior.** The image is read sparsely, as the
   paper's search reads it: per cell of a ``cells`` wide grid, the mean and the mean absolute
   deviation (texture) of 3 x 3 pixels spread over the cell; the cell centres carry their
   undistorted normalized coordinates (distortion handled exactly). Every candidate line
   ``sin(t) x + cos(t) y = d`` within ``search_sigmas`` of the prior splits the cells into a sky
   and a ground region (``region_kernels.split_scores``): the sky's brightness a plane in the
   image with slopes shrunk by ``ridge`` (``sky_plane``: a sky's gradient is not an edge), the
   ground's a constant (``ground_plane``), the texture a Gaussian per side (Ettinger's criterion
   as a likelihood, on the samples instead of every pixel). The candidate's log-likelihood,
   tempered by ``temper`` because neighbouring cells are not independent, plus the log-density of
   the AHRS prior (Gaussian in the line's roll and in ``d = tan(pitch)``, with ``roll_sigma_deg``
   and ``pitch_sigma_deg``), is its log posterior. Nothing assumes the sky is the brighter side:
   which side is the sky comes from the prior's orientation.
2. **Fine: where exactly the edge lies.** Along the best line, at ``edges`` base points over its
   visible part, a full-resolution profile across it (bilinear samples every ideal pixel,
   ``window`` cells either way) gives the position of the step of the coarse split's sign; of the
   steps at least ``first_share`` of the strongest, the one nearest the sky (a hazy distant band
   lies between the sky and the near ground). A line fitted to those positions with Tukey weights
   (robust to the points that met a field edge or a tree), each point first weighted by its step
   (capped at ``weight_cap`` times the median step where that is set), replaces the coarse line when it moves
   less than the window and turns less than ``max_turn_deg``. Where fewer than ``min_agree`` of
   the edge points agree with it, the image contradicts itself and the answer is the prior's line.
3. **Answer.** "No horizon" when the prior's odds that the horizon is in view, times
   ``exp(evidence_slope (gain - evidence_gain))`` (``gain``: the best split's log-likelihood gain per
   cell over one region), are below even, or when no candidate within reach crosses the image. If
   the prior's own line is in the frame all the same, the image cannot deny it (a horizon clipping
   a corner gains little): the answer is the prior's line, flagged ``fallback``, with a low
   confidence; otherwise ``valid = False`` (``score`` 0). Otherwise the line, and ``score``: the
   confidence that it is right (within ``base.RIGHT_DEG`` and ``base.RIGHT_HEIGHT_SHARE`` of the
   image height), a logistic function of the posterior share near the answer (``mass``), the share
   of edge points that agree with the fitted line (``agree``) and ``gain``; its coefficients
   (``confidence_*``) were fitted on the presets suite
   (``benchmark.confidence_fit`` refits them). Where the image contradicts itself the posterior
   stays near the prior, and the confidence says so.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Annotated

import numpy as np
from horizon_bench.detector.base import Detection, Detector, FrameInput, Params, raw_image, size_mismatch
from horizon_bench.detector.prior import PixelLine, from_pixels, line_prior
from horizon_bench.detector.region_kernels import cell_features, edge_profiles, fit_line_tukey, split_scores
from horizon_bench.scenes.attitude import Attitude, camera_down
from horizon_bench.scenes.camera import Camera
from horizon_bench.scenes.horizon import flat_horizon_line
from horizon_bench.scenes.lines import HorizonLine
from pydantic import Field


class RobustParams(Params):
    cells: Annotated[int, Field(ge=8, le=512)] = 64
    # The AHRS prior's 1-sigma errors of the line's roll and pitch (degrees).
    roll_sigma_deg: Annotated[float, Field(gt=0.0, le=90.0)] = 5.0
    pitch_sigma_deg: Annotated[float, Field(gt=0.0, le=45.0)] = 7.0
    search_sigmas: Annotated[float, Field(gt=0.0, le=10.0)] = 3.0
    roll_step_deg: Annotated[float, Field(gt=0.0, le=10.0)] = 2.0
    temper: Annotated[float, Field(ge=1.0, le=1000.0)] = 8.0
    min_share: Annotated[float, Field(gt=0.0, lt=0.5)] = 0.01
    # The smallest variance a region may have (full scale squared): a clipped sky is not certainty.
    var_floor: Annotated[float, Field(gt=0.0, le=0.01)] = 1e-4
    # The brightness of a region about a plane in the image (a sky's gradient) or about its mean.
    sky_plane: bool = True
    ground_plane: bool = False
    ridge: Annotated[float, Field(ge=0.0, le=10.0)] = 0.05
    edges: Annotated[int, Field(ge=4, le=1024)] = 48
    window: Annotated[float, Field(gt=0.0, le=10.0)] = 4.0
    side_px: Annotated[int, Field(ge=1, le=32)] = 3
    first_share: Annotated[float, Field(gt=0.0, le=1.0)] = 0.15
    max_turn_deg: Annotated[float, Field(gt=0.0, le=45.0)] = 5.0
    # An edge point's weight in the fit is its step, capped at this multiple of the median step
    # (0: uncapped), so that the most contrasted stretch of a skyline does not tilt the line.
    # Uncapped by default: a cap of 0.5-1 helps the synthetic ridges and snowfields and costs the
    # real footage (docs/design.md, "The robust detector").
    weight_cap: Annotated[float, Field(ge=0.0, le=100.0)] = 0.0
    # Below this share of edge points on the fitted line the answer is the prior itself.
    min_agree: Annotated[float, Field(ge=0.0, le=1.0)] = 0.1
    # The evidence for a horizon in view: its log-odds grow by evidence_slope per unit of the
    # best split's log-likelihood gain per cell above evidence_gain.
    evidence_gain: Annotated[float, Field(ge=0.0, le=10.0)] = 0.25
    evidence_slope: Annotated[float, Field(ge=0.0, le=1000.0)] = 10.0
    # The confidence's logistic coefficients (``benchmark.confidence_fit`` fits them on a suite).
    confidence_bias: Annotated[float, Field(ge=-100.0, le=100.0)] = -4.096
    confidence_mass: Annotated[float, Field(ge=-100.0, le=100.0)] = 4.390
    confidence_agree: Annotated[float, Field(ge=-100.0, le=100.0)] = 3.001
    confidence_gain: Annotated[float, Field(ge=-100.0, le=100.0)] = -0.532


@dataclass(frozen=True)
class CellGrid:
    """The sparse sample grid of one camera: pixel indices of the cell centres, their
    undistorted normalized coordinates, the patch read around each, and the split bins."""

    us: np.ndarray
    vs: np.ndarray
    xs: np.ndarray
    ys: np.ndarray
    half: int
    stride: int
    d_lo: float
    d_step: float
    n_bins: int


@functools.lru_cache(maxsize=16)
def cell_grid(camera: Camera, cells: int) -> CellGrid:
    """The grid of ``cells`` columns over ``camera``'s image (rows in proportion)."""
    nx = min(cells, camera.width)
    ny = max(2, round(camera.height * nx / camera.width))
    cw, ch = camera.width / nx, camera.height / ny
    v, u = np.mgrid[0:ny, 0:nx].astype(float)
    pu, pv = (u + 0.5) * cw - 0.5, (v + 0.5) * ch - 0.5
    x, y = camera.pixel_to_undistorted(pu, pv)
    # Three by three samples spread over the cell: its mean, at nine reads.
    stride = max(1, int(min(cw, ch) // 3))
    spacing = min(cw / camera.fx, ch / camera.fy)
    r = camera.undistorted_corner_radius() + spacing
    step = 0.5 * spacing
    n_bins = math.ceil(2 * r / step)
    return CellGrid(
        us=np.rint(pu).astype(np.int64).ravel(),
        vs=np.rint(pv).astype(np.int64).ravel(),
        xs=x.ravel(),
        ys=y.ravel(),
        half=1,
        stride=stride,
        d_lo=-r,
        d_step=step,
        n_bins=n_bins,
    )


def search_angles(params: RobustParams, prior: HorizonLine | None) -> np.ndarray:
    """The roll angles of the candidate lines (radians): within ``search_sigmas`` of the prior's
    roll in ``roll_step_deg`` steps, or a half turn about level without a prior."""
    step = math.radians(params.roll_step_deg)
    reach = min(params.search_sigmas * math.radians(params.roll_sigma_deg), math.pi / 2)
    theta0, span = (0.0, math.pi / 2) if prior is None else (prior.roll_rad, reach)
    n_rot = max(1, math.floor(span / step + 1e-9))
    return theta0 + np.arange(-n_rot, n_rot + 1) * step


def profile_half_px(params: RobustParams, camera: Camera) -> tuple[float, int]:
    """The refinement's cell width (px) and its profiles' half length (ideal pixels either side)."""
    cell_px = camera.width / min(params.cells, camera.width)
    return cell_px, max(params.side_px + 1, math.ceil(params.window * cell_px))


def _prior_line(frame: FrameInput) -> HorizonLine | None:
    values = (frame.ahrs_yaw_deg, frame.ahrs_pitch_deg, frame.ahrs_roll_deg)
    if not all(math.isfinite(v) for v in values):
        return None
    return flat_horizon_line(camera_down(Attitude(*values), frame.calibration.mount))


def _logsumexp(a: np.ndarray) -> float:
    m = float(np.max(a))
    return m + math.log(float(np.sum(np.exp(a - m)))) if math.isfinite(m) else m


class Robust(Detector):
    """Prior-weighted two-region split on sparse samples, refined on the full image's edge."""

    name = "robust"
    Params = RobustParams
    confidence = True

    def detect(self, image: np.ndarray, frame: FrameInput) -> Detection:
        p = self.params
        cam = frame.calibration.camera
        img, full_scale = raw_image(image)
        if (mismatch := size_mismatch(img, cam)) is not None:
            return mismatch
        grid = cell_grid(cam, p.cells)
        feats = cell_features(img, grid.us, grid.vs, grid.half, grid.stride, full_scale)
        prior = _prior_line(frame)
        if prior is None:
            theta0, d0, sig_t, sig_d = 0.0, 0.0, math.inf, math.inf
        else:
            theta0, d0 = prior.roll_rad, prior.d
            sig_t = math.radians(p.roll_sigma_deg)
            sig_d = (1.0 + d0 * d0) * math.radians(p.pitch_sigma_deg)
        step = math.radians(p.roll_step_deg)
        thetas = search_angles(p, prior)
        min_cells = max(1, int(p.min_share * len(feats)))
        ll, contrast, two, ll_one = split_scores(
            grid.xs,
            grid.ys,
            feats,
            thetas,
            grid.d_lo,
            grid.d_step,
            grid.n_bins,
            p.var_floor,
            min_cells,
            p.sky_plane,
            p.ground_plane,
            p.ridge,
        )
        d = grid.d_lo + np.arange(grid.n_bins + 1) * grid.d_step
        split = two
        prior_log, tail = 0.0, 0.0
        if math.isfinite(sig_t):
            # The prior as a probability per candidate cell of (angle, d), and its mass beyond the
            # grid's d range: lines outside the image.
            root = math.sqrt(2 * math.pi)
            prior_log = -0.5 * ((thetas[:, None] - theta0) / sig_t) ** 2 - 0.5 * ((d[None, :] - d0) / sig_d) ** 2
            prior_log += math.log(step / (root * sig_t)) + math.log(grid.d_step / (root * sig_d))
            tail = _tail(d[0], d0, sig_d) + _tail(-d[-1], -d0, sig_d)
        post = ll / p.temper + prior_log
        # The prior's probability that its line crosses the image (over every two-region line).
        p_view = _p_view(prior_log, split, tail) if math.isfinite(sig_t) else 1.0
        if math.isfinite(sig_d):  # the search's reach in d, as in roll
            split &= np.abs(d - d0)[None, :] <= p.search_sigmas * sig_d
        if not split.any():
            if prior is not None and line_prior(cam, prior).valid:  # too little of a side to split
                return self._answer(cam, prior, math.nan, p_view, 0.0, 0.0, 0.0, True, sign=None)
            return Detection(valid=False, score=0.0, extra={"reason": "no split", "columns": _columns(p_view=p_view)})
        masked = np.where(split, post, -np.inf)
        r, b = np.unravel_index(int(np.argmax(masked)), masked.shape)
        log_split = _logsumexp(masked[split])
        # Is a horizon in view? The prior's odds that its line crosses the image, times the
        # evidence of the best split: how much better two regions explain the cells than one,
        # per cell. A split of all-sky or all-ground frames gains little; a horizon gains much.
        gain = float((ll[r, b] - ll_one) / len(feats))
        z = _logit(p_view) + p.evidence_slope * (gain - p.evidence_gain)
        p_horizon = 1.0 / (1.0 + math.exp(-min(max(z, -700.0), 700.0)))
        if p_horizon < 0.5 and prior is not None and line_prior(cam, prior).valid:
            # The prior's own line is in view and the image cannot tell (a horizon clipping a
            # corner gains little): the prior's line, with the confidence of weak evidence.
            return self._answer(cam, prior, p_horizon, p_view, 0.0, 0.0, gain, True, sign=None)
        if p_horizon < 0.5:
            return Detection(
                valid=False, score=0.0,
                extra={"reason": "no horizon in view", "columns": _columns(p_horizon, p_view=p_view, gain=gain)},
            )  # fmt: skip
        line = HorizonLine(math.sin(thetas[r]), math.cos(thetas[r]), float(d[b]))
        sign = 1.0 if contrast[r, b] > 0 else -1.0
        near = (np.abs(thetas[:, None] - thetas[r]) <= step * 1.01) & (np.abs(d[None, :] - d[b]) <= 2.01 * grid.d_step)
        mass = float(np.exp(_logsumexp(np.where(near & split, post, -np.inf)) - log_split))
        line, agree = self._refine(img, cam, line, sign, grid)
        fallback = prior is not None and agree < p.min_agree and line_prior(cam, prior).valid
        if fallback:
            # The edge does not follow the split: the image contradicts itself, and the prior is
            # the better answer (the confidence says how little the image supports either).
            line = prior
        return self._answer(cam, line, p_horizon, p_view, mass, agree, gain, fallback, sign)

    def _answer(
        self, cam: Camera, line: HorizonLine, p_horizon: float, p_view: float, mass: float, agree: float,
        gain: float, fallback: bool, sign: float | None,
    ) -> Detection:  # fmt: skip
        """The valid detection of ``line`` with its confidence from the evidence."""
        p = self.params
        z = p.confidence_bias + p.confidence_mass * mass + p.confidence_agree * agree + p.confidence_gain * gain
        px = line_prior(cam, line).pixel_line
        return Detection(
            valid=True,
            line=line,
            point_px=px.point,
            normal_px=px.normal,
            score=1.0 / (1.0 + math.exp(-z)),
            extra={
                "sky_brighter": None if sign is None else sign > 0,
                # The confidence's inputs, kept in the detection table so that it can be refitted.
                "columns": _columns(p_horizon, p_view, mass, agree, gain, fallback),
            },
        )

    def _refine(self, img: np.ndarray, cam: Camera, line: HorizonLine, sign: float, grid: CellGrid):
        """The line fitted to the full-resolution edge along ``line``, and the share of edge
        points within 1 % of the image height of it; the coarse line where the fit fails."""
        p = self.params
        pr = line_prior(cam, line)
        if not pr.valid:
            return line, 0.0
        ends = pr.endpoints
        n = pr.pixel_line.normal
        s = np.linspace(0.02, 0.98, p.edges)
        base = ends[0][None, :] + s[:, None] * (ends[1] - ends[0])[None, :]
        cell_px, half = profile_half_px(p, cam)
        pos, strength = edge_profiles(
            img, cam.fx, cam.fy, cam.cx, cam.cy, cam.k1, cam.k2, cam.has_distortion,
            base[:, 0], base[:, 1], n[0], n[1], half, p.side_px, sign, p.first_share,
        )  # fmt: skip
        ok = np.isfinite(pos) & (strength > 0)
        if ok.sum() < 4:
            return line, 0.0
        pts = base[ok] + pos[ok][:, None] * n[None, :]
        weight = strength[ok]
        if p.weight_cap > 0.0:
            weight = np.minimum(weight, p.weight_cap * float(np.median(weight)))
        cu, cv, nu, nv = fit_line_tukey(pts[:, 0], pts[:, 1], weight, n[0], n[1], 1.0, 4)
        c, nn = np.array([cu, cv]), np.array([nu, nv])
        res = (pts - c) @ nn
        tol = 0.01 * cam.height
        agree = float(np.sum(np.abs(res) <= tol)) / p.edges
        # Within the coarse cell and its angle step, or the coarse answer stands.
        moved = abs((c - pr.pixel_line.point) @ n)
        turned = math.degrees(math.acos(min(1.0, abs(float(nn @ n)))))
        if moved > p.window * cell_px or turned > p.max_turn_deg:
            # The coarse answer stands: its agreement is that of its own line.
            agree = float(np.sum(np.abs((pts - pr.pixel_line.point) @ n) <= tol)) / p.edges
            return line, agree
        return from_pixels(cam, PixelLine(c, nn)), agree


def _columns(
    p_horizon: float = math.nan,
    p_view: float = math.nan,
    mass: float = math.nan,
    agree: float = math.nan,
    gain: float = math.nan,
    fallback: bool = False,
) -> dict[str, float | bool]:
    """The detection table's own columns of ``robust`` (the same set on every row, NaN where a
    step was not reached): the confidence's inputs, so that it can be refitted, and the evidence
    of the "no horizon" answer."""
    return {"p_horizon": p_horizon, "p_view": p_view, "mass": mass, "agree": agree, "gain": gain, "fallback": fallback}


def _p_view(prior_log: np.ndarray, split: np.ndarray, tail: float) -> float:
    """The prior's probability that the horizon crosses the image: its mass on the split
    candidates against its whole mass (the one-region candidates and the tails beyond them)."""
    if not split.any():
        return 0.0
    rest = np.concatenate([prior_log[~split], [math.log(tail)] if tail > 0 else []])
    inside = _logsumexp(prior_log[split])
    outside = _logsumexp(rest) if rest.size else -math.inf
    return 1.0 / (1.0 + math.exp(min(outside - inside, 700.0)))


def _logit(p: float) -> float:
    p = min(max(p, 1e-12), 1 - 1e-12)
    return math.log(p / (1 - p))


def _tail(edge: float, mean: float, sigma: float) -> float:
    """P(X < edge) for X ~ N(mean, sigma)."""
    return 0.5 * math.erfc((mean - edge) / (sigma * math.sqrt(2.0)))
