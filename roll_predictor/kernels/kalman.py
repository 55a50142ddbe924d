"""The filter's arithmetic: filterpy's predict and a gated Joseph-form update (any n, m).

:func:`predict` is ``filterpy.kalman.predict`` (``alpha = 1``); :func:`gated_update` is
filterpy's ``KalmanFilter.update`` in Joseph form,
``P = (I - K H) P (I - K H)' + K R K'``, with ``R = diag(var)``, preceded by a per-channel
chi-square gate on the normalised innovation squared ``y_i² / S_ii`` that reuses ``P H'`` and
``S`` (one small inverse per step). Shapes: state ``x`` (n,), covariance ``P`` (n, n),
Jacobian ``h`` (m, n), innovation ``y`` (m,), measurement variances ``var`` (m,).
"""

from __future__ import annotations

import numpy as np

from .compiler import kernel, on_warm_up


@kernel
def predict(x, P, F, Q, G, u):
    """``(F x + G u, F P F' + Q)``: the prior over one step with input ``u`` held."""
    return F @ x + G * u, (F @ P) @ np.ascontiguousarray(F.T) + Q


@kernel
def gated_update(x, P, h, y, var, threshold, max_rejections, rejections, hold_from):
    """Gate each channel, then update with the kept ones in Joseph form.

    ``threshold``: the gate on ``y_i² / S_ii`` (<= 0: no gate); a channel over it is rejected
    unless ``rejections[i]`` (its rejections in a row, updated in place) has reached
    ``max_rejections``, when it is readmitted. States from ``hold_from`` on get no gain
    (considered, Schmidt-Kalman: ``P`` stays exact in Joseph form); ``hold_from = n`` holds
    none. Returns ``(x, P, status, channel_nis, nis)``: ``status[i]`` 0 rejected, 1 accepted,
    2 readmitted; ``channel_nis`` each channel's ``y_i² / S_ii``; ``nis`` the accepted
    channels' joint ``y' S^-1 y`` (nan when none: ``x``, ``P`` then unchanged).
    """
    m = y.shape[0]
    pht = P @ np.ascontiguousarray(h.T)
    s = h @ pht
    status = np.ones(m, dtype=np.int64)
    channel_nis = np.empty(m)
    kept = 0
    for i in range(m):
        s[i, i] += var[i]
        channel_nis[i] = y[i] * y[i] / s[i, i]
        if threshold > 0.0:
            if channel_nis[i] <= threshold:
                rejections[i] = 0
            elif rejections[i] < max_rejections:
                rejections[i] += 1
                status[i] = 0
            else:
                rejections[i] = 0
                status[i] = 2
        if status[i] != 0:
            kept += 1
    if kept == 0:
        return x, P, status, channel_nis, np.nan
    if kept < m:
        rows = np.flatnonzero(status)
        h, y, var, pht = h[rows], y[rows], var[rows], np.ascontiguousarray(pht[:, rows])
        sub = np.empty((kept, kept))
        for i in range(kept):
            for j in range(kept):
                sub[i, j] = s[rows[i], rows[j]]
        s = sub
    si = np.linalg.inv(s)
    k = pht @ si
    k[hold_from:] = 0.0
    x = x + k @ y
    i_kh = np.eye(x.shape[0]) - k @ h
    p = (i_kh @ P) @ np.ascontiguousarray(i_kh.T) + (k * var) @ np.ascontiguousarray(k.T)
    return x, 0.5 * (p + p.T), status, channel_nis, float(y @ si @ y)


@on_warm_up
def _examples() -> None:
    for n, m in ((11, 3), (10, 2)):
        x, P, h = np.zeros(n), np.eye(n), np.ones((m, n))
        predict(x, P, np.eye(n), np.eye(n), np.zeros(n), 0.0)
        gated_update(x, P, h, np.ones(m), np.ones(m), 30.0, 25, np.zeros(m, dtype=np.int64),
                     n)
