"""The horizon's arithmetic: the nonlinear ('anchored') loop and the spread of its outputs.

The model is :mod:`roll_predictor.prediction.horizon`'s (its docstring); here only the
arithmetic, on arrays:

* :func:`anchored_loop`: the single-track-with-roll model at a double step with the learned
  axle forces entering as the disturbances (exponential Euler) and the model residual with its
  share, interpolated to every step.
* :func:`spread`: standard deviations of projected outputs ``sqrt(g P0 g' + Q_k + moment)``.
"""

from __future__ import annotations

import numpy as np

from .compiler import COMPILED, kernel, on_warm_up


@kernel
def anchored_loop(rows, tyres, x0, steer, inputs, residual, specific, floor, ltr, ltr_feed):
    """(N+1,) LTR state part and roll angle [rad] along the horizon (steer feed not added).

    ``rows`` (34,): ``F^2[:4, :6]`` with the axle force columns, ``(F + I) G[:4]``, the LTR
    row (``HorizonModel.rows``); ``tyres`` (15,): ``[K_f, K_r, k2, l_f / V, l_r / V, eps_f,
    eps_r, pitch_f V, pitch_r V, h_f, q_f, c_f, h_r, q_r, c_r]`` with ``h = scale grip / 2``,
    ``q = K / (3 grip)``, ``c`` the offset of each axle; ``x0`` (>= 4,) the start;
    ``steer`` (N+1,) at the horizon times, ``inputs`` (N,) held over each step; ``residual``
    (4,) the residual's double-step response; ``specific`` (7,) the row of ``a_y + g phi``;
    ``floor`` ``E0²``; ``ltr`` the LTR now and ``ltr_feed`` its steer feed-through.
    """
    kf, kr, k2, lfv, lrv, ef, er = tyres[0], tyres[1], tyres[2], tyres[3], tyres[4], tyres[5], \
        tyres[6]
    pitch_f, pitch_r, hf, qf, cf, hr, qr, cr = tyres[7], tyres[8], tyres[9], tyres[10], \
        tyres[11], tyres[12], tyres[13], tyres[14]
    g0, g1, g2, g3 = rows[24], rows[25], rows[26], rows[27]
    w0, w1, w2, w3, wf, wr = rows[28], rows[29], rows[30], rows[31], rows[32], rows[33]
    e0, e1, e2, e3, ef_, er_, ed = specific[0], specific[1], specific[2], specific[3], \
        specific[4], specific[5], specific[6]
    u0, u1, u2, u3 = residual[0], residual[1], residual[2], residual[3]
    b, r, pd, ph = x0[0], x0[1], x0[2], x0[3]
    n_steps = len(inputs)
    last = (n_steps + 1) // 2
    states = np.empty(last + 1)
    rolls = np.empty(last + 1)
    now = 0.0
    for k in range(last + 1):
        d = steer[min(2 * k, n_steps)]
        share = ltr if ltr >= 0.0 else -ltr
        if share > 1.0:
            share = 1.0
        rb = r * b
        # a_x = -r beta V unloads the front axle by pitch_f a_x, loads the rear one
        df = axle_deficit(b + lfv * r - d - ef * ph, 1.0 + pitch_f * rb, share, k2, kf, hf, qf,
                          cf)
        dr = axle_deficit(b - lrv * r - er * ph, 1.0 - pitch_r * rb, share, k2, kr, hr, qr, cr)
        state = w0 * b + w1 * r + w2 * pd + w3 * ph + wf * df + wr * dr
        states[k] = state
        rolls[k] = ph
        ltr = state + ltr_feed * d
        if k == last:
            break
        pair_input = 0.5 * (inputs[2 * k] + inputs[min(2 * k + 1, n_steps - 1)])
        # the residual's share: 1 while the horizon turns as the truck does now, fading as
        # its turn fades and none once it turns the other way
        e = e0 * b + e1 * r + e2 * pd + e3 * ph + ef_ * df + er_ * dr + ed * d
        if k == 0:
            now = e
        w = (e * now + floor) / (now * now + floor)
        w = 0.0 if w <= 0.0 else (1.0 if w >= 1.0 else w)
        b, r, pd, ph = (
            rows[0] * b + rows[1] * r + rows[2] * pd + rows[3] * ph + rows[4] * df
            + rows[5] * dr + pair_input * g0 + u0 * w,
            rows[6] * b + rows[7] * r + rows[8] * pd + rows[9] * ph + rows[10] * df
            + rows[11] * dr + pair_input * g1 + u1 * w,
            rows[12] * b + rows[13] * r + rows[14] * pd + rows[15] * ph + rows[16] * df
            + rows[17] * dr + pair_input * g2 + u2 * w,
            rows[18] * b + rows[19] * r + rows[20] * pd + rows[21] * ph + rows[22] * df
            + rows[23] * dr + pair_input * g3 + u3 * w)
    return interpolated(states, n_steps), interpolated(rolls, n_steps)


@kernel
def axle_deficit(alpha, load, share, k2, stiffness, half_grip, q_slip, offset):
    """Return an axle's force minus its linear tyres' [N] at slip ``alpha`` [rad] (its ``dF``).

    ``load``: the axle's load over the static one; ``share``: |LTR| (<= 1); ``half_grip`` =
    ``scale grip / 2``, ``q_slip`` = ``K / (3 grip)``, ``offset`` [N] (``anchored_loop``).
    """
    x1, x2 = load * (1.0 + share), load * (1.0 - share)
    q = (alpha if alpha >= 0.0 else -alpha) * q_slip
    s1, s2 = 1.0 - k2 * (x1 - 1.0), 1.0 - k2 * (x2 - 1.0)
    q1 = 1.0 if s1 <= 0.0 else (0.0 if q * s1 >= 1.0 else 1.0 - q * s1)
    q2 = 1.0 if s2 <= 0.0 else (0.0 if q * s2 >= 1.0 else 1.0 - q * s2)
    pair = half_grip * (x1 * (1.0 - q1 * q1 * q1) + x2 * (1.0 - q2 * q2 * q2))
    return (stiffness * alpha - pair if alpha > 0.0 else stiffness * alpha + pair) + offset


@kernel
def interpolated(coarse, n_steps):
    """(n_steps+1,) values at every step from ``coarse`` at every other one (linear)."""
    fine = np.empty(2 * coarse.shape[0] - 1)
    fine[0::2] = coarse
    fine[1::2] = 0.5 * (coarse[:-1] + coarse[1:])
    return fine[:n_steps + 1]


@kernel
def spread(gains, p0, noise, moment, moment_psd):
    """(m, N+1) standard deviations of ``m`` outputs projected on the horizon.

    ``gains`` (m, N+1, n) ``row F^k``, ``p0`` (n, n), ``noise`` (m, N+1) ``row Q_k row'``;
    ``moment`` (m, N) and ``moment_psd`` (N,) or (0,): extra white roll-moment noise.
    """
    m = gains.shape[0]
    var = np.empty(noise.shape)
    steps = moment_psd.shape[0]
    for i in range(m):
        g = gains[i]
        var[i] = ((g @ p0) * g).sum(axis=1) + noise[i]
        if steps:
            var[i, 1:] += causal_convolution(moment_psd, moment[i])
    return np.sqrt(np.maximum(var, 0.0))


@kernel
def _causal_loop(a, b):
    """``c_k = sum_{j <= k} a_j b_{k-j}`` for ``k < len(a)`` (numba: a loop, not np.convolve)."""
    out = np.zeros(a.shape[0])
    for k in range(a.shape[0]):
        total = 0.0
        for j in range(k + 1):
            total += a[j] * b[k - j]
        out[k] = total
    return out


def _causal_numpy(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`_causal_loop` in numpy (the pure-Python path: the loop would be slow there)."""
    return np.convolve(a, b)[:a.shape[0]]


#: The first ``len(a)`` terms of the convolution of ``a`` and ``b``.
causal_convolution = _causal_loop if COMPILED else _causal_numpy


@on_warm_up
def _examples() -> None:
    steer, inputs = np.zeros(61), np.zeros(60)
    anchored_loop(np.ones(34), np.ones(15), np.zeros(6), steer, inputs, np.zeros(4), np.ones(7),
                  0.25, 0.0, 0.0)
    for psd in (np.zeros(0), np.ones(60)):
        spread(np.ones((2, 61, 6)), np.eye(6), np.ones((2, 61)), np.ones((2, 60)), psd)
