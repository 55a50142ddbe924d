"""The axle characteristics learned from the filter's tyre forces (brush pair, grid search).

The arithmetic of :mod:`roll_predictor.prediction.axle_tyres` (its docstring has the model):
:func:`pair_force` one axle's force, :func:`learn` both axles' grip, scale and offset from the
estimate. ``geometry`` packs an axle split's constants as (15,) ``[split (2 x 2, rows: front,
rear), l_f, l_r, K_f, K_r, eps_f, eps_r, pitch_f, pitch_r, grip_f, grip_r, k2]`` (``split``
takes ``d_F, d_M`` to the axle forces, ``K`` is an axle's stiffness, ``grip`` its prior grip at
the static load).
"""

from __future__ import annotations

import numpy as np

from .compiler import kernel, on_warm_up


@kernel
def pair_force(alpha, stiffness, grip, ltr, k2, load):
    """Lateral force [N] of an axle of ``stiffness`` and ``grip`` at slip ``alpha`` [rad]."""
    share = min(abs(ltr), 1.0)
    base = stiffness * abs(alpha) / (3.0 * grip)
    total = 0.0
    for x in (load * (1.0 + share), load * (1.0 - share)):
        free = 1.0 - min(base * max(1.0 - k2 * (x - 1.0), 0.0), 1.0)
        total = total + x * (1.0 - free * free * free)
    sign = 1.0 if alpha > 0.0 else (-1.0 if alpha < 0.0 else 0.0)
    return -sign * 0.5 * grip * total


@kernel
def learn(x, p, speed, delta, ltr, geometry, spread, log_grid, grid, slope_step, scale_range):
    """(2, 4) ``[stiffness, grip, scale, offset]`` of the front and rear axle.

    From the estimate ``x`` (>= 6,) ``[beta, r, phi_dot, phi, d_F, d_M]`` and its covariance
    ``p`` at ``speed`` [m/s], steer ``delta`` [rad] and load transfer ratio ``ltr``: the grip
    minimising the squared force error over its variance plus the log-normal prior
    (``spread``) on the grid ``grid = exp(log_grid)`` times the prior grip (first minimum),
    then the scale (clipped to ``scale_range``) and the offset through the measured force.
    """
    split = geometry[:4]
    lf, lr = geometry[4], geometry[5]
    stiffness = (geometry[6], geometry[7])
    roll_steer = (geometry[8], geometry[9])
    prior = (geometry[12], geometry[13])
    k2 = geometry[14]
    a_x = -x[1] * x[0] * speed
    loads = (1.0 - geometry[10] * a_x, 1.0 + geometry[11] * a_x)
    slips = (x[0] + lf * x[1] / speed - delta - roll_steer[0] * x[3],
             x[0] - lr * x[1] / speed - roll_steer[1] * x[3])
    disturbance = (split[0] * x[4] + split[1] * x[5], split[2] * x[4] + split[3] * x[5])
    arms = (lf / speed, -lr / speed)
    out = np.empty((2, 4))
    row = np.zeros(6)
    for i in range(2):
        alpha, k, load = slips[i], stiffness[i], loads[i]
        slope = (pair_force(alpha + slope_step, k, prior[i], ltr, k2, load)
                 - pair_force(alpha - slope_step, k, prior[i], ltr, k2, load)) / (2.0 * slope_step)
        gain = -(k + slope)
        row[0], row[1], row[2], row[3] = gain * 1.0, gain * arms[i], gain * 0.0, \
            gain * -roll_steer[i]
        row[4], row[5] = split[2 * i], split[2 * i + 1]
        var = 0.0
        for c in range(6):
            column = 0.0
            for a in range(6):
                column += row[a] * p[a, c]
            var += column * row[c]
        var = max(var, 1.0)
        measured = -k * alpha + disturbance[i]
        best, best_cost, model = 0, np.inf, 0.0
        for j in range(grid.shape[0]):
            force = pair_force(alpha, k, prior[i] * grid[j], ltr, k2, load)
            cost = (force - measured) ** 2 / var + (log_grid[j] / spread) ** 2
            if cost < best_cost:
                best, best_cost, model = j, cost, force
        scale = min(max(1.0 + (measured - model) * model / (model * model + var),
                        scale_range[0]), scale_range[1])
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = k, prior[i] * grid[best], scale, \
            measured - scale * model
    return out


@on_warm_up
def _examples() -> None:
    grid = np.linspace(-1.0, 0.2, 41)
    learn(np.full(11, 0.01), np.eye(11), 20.0, 0.01, 0.1, np.ones(15), 0.3, grid, np.exp(grid),
          1e-4, np.array([0.5, 2.0]))
