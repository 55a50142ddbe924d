"""Statistics of fit residuals shared by the fits of :mod:`roll_predictor.identify`."""

from __future__ import annotations

import numpy as np


def autocorrelation_time(residuals: np.ndarray, max_lag: int) -> float:
    """Integrated autocorrelation time ``1 + 2 sum rho_k`` of a residual series (>= 1).

    The sum stops at the first non-positive autocorrelation or at ``max_lag`` samples.
    """
    x = residuals - np.mean(residuals)
    var = float(np.dot(x, x))
    if var <= 0.0:
        return 1.0
    tau = 1.0
    for k in range(1, min(max_lag, len(x) - 1) + 1):
        rho = float(np.dot(x[:-k], x[k:])) / var
        if rho <= 0.0:
            break
        tau += 2.0 * rho
    return tau
