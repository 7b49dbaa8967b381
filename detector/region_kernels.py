"""Compiled inner loops of the ``robust`` detector (numba): sparse cell sampling, the two-region
split over every candidate line, and the edge profiles of the refinement. Each has a plain
reference in ``tests/detector/test_robust.py`` that the tests compare it to.

They keep the GIL (no ``nogil``): each runs well under a millisecond, and a detection calls several,
so releasing and taking back the GIL around each would wait on any other busy thread (the runner's
image reader, a progress bar) up to the interpreter's switch interval every time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def cell_features(img, us, vs, half, stride, scale):
    """Per cell, from the pixels at ``(u + i * stride, v + j * stride)`` for ``|i|, |j| <= half``
    around its centre ``(us[c], vs[c])`` (integer pixel indices, clipped to the image): their mean
    and their mean absolute deviation from it (the cell's texture), both divided by ``scale``.
    Returns an array (cells, 2)."""
    h, w = img.shape
    m = 2 * half + 1
    buf = np.empty(m * m)
    out = np.empty((us.shape[0], 2))
    for c in range(us.shape[0]):
        n = 0
        total = 0.0
        for j in range(-half, half + 1):
            v = min(max(vs[c] + j * stride, 0), h - 1)
            for i in range(-half, half + 1):
                u = min(max(us[c] + i * stride, 0), w - 1)
                buf[n] = img[v, u]
                total += buf[n]
                n += 1
        mean = total / n
        dev = 0.0
        for k in range(n):
            dev += abs(buf[k] - mean)
        out[c, 0] = mean / scale
        out[c, 1] = dev / n / scale
    return out


@njit(cache=True)
def _region_log_var(acc, var_floor, plane, ridge):
    """``log var`` of a region's brightness about its best plane ``a + b x + c y`` plus ``log var``
    of its texture, from the sums ``acc`` = (n, x, y, xx, xy, yy, f, ff, xf, yf, t, tt); about its
    mean instead of a plane unless ``plane``."""
    n = acc[0]
    sx, sy, sxy = acc[1], acc[2], acc[4]
    # A ridge on the slopes: a gentle gradient is the sky's, a steep one is an edge.
    sxx = acc[3] + ridge * n
    syy = acc[5] + ridge * n
    sf, sff, sxf, syf = acc[6], acc[7], acc[8], acc[9]
    # Normal equations of the plane fit, solved by the adjugate of the symmetric 3 x 3 matrix.
    c00 = sxx * syy - sxy * sxy
    c01 = sy * sxy - sx * syy
    c02 = sx * sxy - sy * sxx
    c11 = n * syy - sy * sy
    c12 = sx * sy - n * sxy
    c22 = n * sxx - sx * sx
    det = n * c00 + sx * c01 + sy * c02
    mean = sf / n
    rss = sff - sf * mean  # a constant when the plane is degenerate (cells on a line)
    if plane and det > 1e-12 * n * n * n:
        b0 = (c00 * sf + c01 * sxf + c02 * syf) / det
        b1 = (c01 * sf + c11 * sxf + c12 * syf) / det
        b2 = (c02 * sf + c12 * sxf + c22 * syf) / det
        rss = min(rss, sff - (b0 * sf + b1 * sxf + b2 * syf))
    tm = acc[10] / n
    return math.log(max(rss / n, var_floor)) + math.log(max(acc[11] / n - tm * tm, var_floor))


@njit(cache=True)
def split_scores(xs, ys, feats, thetas, d_lo, d_step, n_bins, var_floor, min_cells, sky_plane, ground_plane, ridge):
    """Two-region log-likelihood of every candidate line ``sin(t) x + cos(t) y = d``.

    For each angle in ``thetas`` the cells (undistorted normalized ``xs``, ``ys`` with the two
    features ``feats``, (cells, 2): brightness and texture) are binned by ``sin(t) x + cos(t) y``
    into ``n_bins`` bins of ``d_step`` from ``d_lo``; the split after bin ``b`` puts the cells
    below it on the sky side. In each region the brightness is a plane in ``x, y`` (``sky_plane``,
    ``ground_plane``; else a constant; ``ridge`` shrinks its slopes) plus Gaussian residuals (a sky
    darkens away from the sun and the horizon: a gradient is not an edge) and the texture a
    Gaussian, each variance at least ``var_floor``; the score is the maximised
    log-likelihood ``-(n_s L_s + n_g L_g) / 2`` with ``L`` the sum of a region's log-variances,
    and the one-region likelihood where a side holds fewer than ``min_cells`` cells. Returns the
    scores (angles, n_bins + 1), the signed brightness contrast (sky mean minus ground mean; 0
    where there is no split), whether each candidate splits (both sides hold ``min_cells``) and the
    one-region log-likelihood.
    """
    n_t = thetas.shape[0]
    scores = np.empty((n_t, n_bins + 1))
    contrast = np.zeros((n_t, n_bins + 1))
    two = np.zeros((n_t, n_bins + 1), dtype=np.bool_)
    acc = np.empty((n_bins, 12))
    n = feats.shape[0]
    tot = np.zeros(12)
    sums = np.empty((n, 12))  # each cell's products, once for every angle
    sky = np.empty(12)
    ground = np.empty(12)
    for c in range(n):
        _cell_sums(xs[c], ys[c], feats[c, 0], feats[c, 1], sums[c])
        tot += sums[c]
    inv_step = 1.0 / d_step
    ll_one = -0.5 * n * _region_log_var(tot, var_floor, sky_plane, ridge)
    for r in range(n_t):
        st = math.sin(thetas[r])
        ct = math.cos(thetas[r])
        acc[:, :] = 0.0
        for c in range(n):
            b = math.floor((st * xs[c] + ct * ys[c] - d_lo) * inv_step)
            b = min(max(b, 0), n_bins - 1)
            for k in range(12):
                acc[b, k] += sums[c, k]
        sky[:] = 0.0
        for b in range(n_bins + 1):
            if b > 0:
                for k in range(12):
                    sky[k] += acc[b - 1, k]
            ns = sky[0]
            ng = n - ns
            if ns < min_cells or ng < min_cells:
                scores[r, b] = ll_one
                continue
            for k in range(12):
                ground[k] = tot[k] - sky[k]
            lv_s = _region_log_var(sky, var_floor, sky_plane, ridge)
            lv_g = _region_log_var(ground, var_floor, ground_plane, ridge)
            scores[r, b] = -0.5 * (ns * lv_s + ng * lv_g)
            contrast[r, b] = sky[6] / ns - ground[6] / ng
            two[r, b] = True
    return scores, contrast, two, ll_one


@njit(cache=True)
def _cell_sums(x, y, f, t, out):
    out[0] = 1.0
    out[1] = x
    out[2] = y
    out[3] = x * x
    out[4] = x * y
    out[5] = y * y
    out[6] = f
    out[7] = f * f
    out[8] = x * f
    out[9] = y * f
    out[10] = t
    out[11] = t * t


@njit(cache=True)
def edge_profiles(
    img, fx, fy, cx, cy, k1, k2, distort,
    base_u, base_v, n_u, n_v, half_window, side_px, sign, first_share,
):  # fmt: skip
    """Where the step across a line lies, at each base point (ideal pixels) along its normal.

    Along ``base + t n`` for integer ``t`` in ``[-half_window, half_window]`` (ideal pixels,
    distorted to the image when ``distort``), bilinear samples; the step at ``t`` is
    ``sign * (mean of the side_px samples before t - mean of the side_px samples after t)``
    (``sign`` +1 when the sky, on the side of ``-n``, is the brighter). Returns per base point the
    sub-pixel ``t`` of the largest step (parabola through the peak; NaN when the profile leaves the
    image) and that step in the image's units. Of the steps at least ``first_share`` of the
    largest, the one nearest the sky side is taken.
    """
    h, w = img.shape
    m = base_u.shape[0]
    n_s = 2 * half_window + 1
    prof = np.empty(n_s)
    pos = np.full(m, np.nan)
    strength = np.full(m, np.nan)
    ifx = 1.0 / fx
    ify = 1.0 / fy
    for i in range(m):
        inside = True
        for j in range(n_s):
            t = j - half_window
            pu = base_u[i] + t * n_u
            pv = base_v[i] + t * n_v
            if distort:
                x = (pu - cx) * ifx
                y = (pv - cy) * ify
                r2 = x * x + y * y
                f = 1.0 + r2 * (k1 + k2 * r2)
                pu = x * f * fx + cx
                pv = y * f * fy + cy
            if pu < 0.0 or pv < 0.0 or pu > w - 1.0 or pv > h - 1.0:
                inside = False
                break
            u0 = min(int(pu), w - 2)
            v0 = min(int(pv), h - 2)
            a = pu - u0
            b = pv - v0
            prof[j] = (
                (1 - a) * (1 - b) * img[v0, u0] + a * (1 - b) * img[v0, u0 + 1]
                + (1 - a) * b * img[v0 + 1, u0] + a * b * img[v0 + 1, u0 + 1]
            )  # fmt: skip
        if not inside:
            continue
        best = -np.inf
        best_j = -1
        steps = np.empty(n_s)
        steps[:] = -np.inf
        for j in range(side_px, n_s - side_px + 1):
            before = 0.0
            after = 0.0
            for k in range(side_px):
                before += prof[j - 1 - k]
                after += prof[j + k]
            s = sign * (before - after) / side_px
            steps[j] = s
            if s > best:
                best = s
                best_j = j
        if best_j < 0:
            continue
        # The skyline is the first step met from the sky: a hazy distant band between the sky
        # and the near ground makes a weaker step above the strongest one.
        for j in range(side_px + 1, best_j):
            if steps[j] >= first_share * best and steps[j] >= steps[j - 1] and steps[j] >= steps[j + 1]:
                best_j = j
                best = steps[j]
                break
        off = 0.0
        if best_j > side_px and best_j < n_s - side_px:
            y0, y1, y2 = steps[best_j - 1], steps[best_j], steps[best_j + 1]
            den = y0 - 2.0 * y1 + y2
            if den < 0.0:
                off = min(max(0.5 * (y0 - y2) / den, -0.5), 0.5)
        # The step at j lies between samples j - 1 and j.
        pos[i] = best_j - 0.5 + off - half_window
        strength[i] = best
    return pos, strength


@njit(cache=True)
def fit_line_tukey(pu, pv, weights, n_u, n_v, scale, iterations):
    """A line through the points ``(pu, pv)`` (ideal pixels) by weighted total least squares with
    Tukey's biweight on the residuals (cut-off 4.685 times the larger of ``scale`` and the
    residuals' MAD-based sigma), repeated ``iterations`` times. Returns the centroid (u, v) and the
    unit normal (oriented like ``(n_u, n_v)``)."""
    m = pu.shape[0]
    w = weights.copy()
    res = np.empty(m)
    cu = 0.0
    cv = 0.0
    nu = n_u
    nv = n_v
    for _ in range(iterations):
        sw = 0.0
        su = 0.0
        sv = 0.0
        for i in range(m):
            sw += w[i]
            su += w[i] * pu[i]
            sv += w[i] * pv[i]
        if sw <= 0.0:
            break
        cu = su / sw
        cv = sv / sw
        a = 0.0
        b = 0.0
        c = 0.0
        for i in range(m):
            du = pu[i] - cu
            dv = pv[i] - cv
            a += w[i] * du * du
            b += w[i] * du * dv
            c += w[i] * dv * dv
        # The normal is the eigenvector of the smaller eigenvalue of [[a, b], [b, c]].
        ang = 0.5 * math.atan2(2.0 * b, a - c)  # direction of the larger one
        nu = -math.sin(ang)
        nv = math.cos(ang)
        if nu * n_u + nv * n_v < 0.0:
            nu = -nu
            nv = -nv
        for i in range(m):
            res[i] = abs((pu[i] - cu) * nu + (pv[i] - cv) * nv)
        sigma = 1.4826 * np.median(res)
        cut = 4.685 * max(sigma, scale)
        for i in range(m):
            q = res[i] / cut
            w[i] = weights[i] * (1.0 - q * q) ** 2 if q < 1.0 else 0.0
    return cu, cv, nu, nv
