"""Divergence guard: a filter state, covariance or innovation no driving truck can produce.

:func:`check` looks at the Kalman filter after each step and names the first sign of a
diverged filter; :class:`roll_predictor.pipeline.RollPipeline` then resets it (and counts and
names the reset in ``/diagnostics``) instead of publishing or propagating the estimate. Three
kinds of sign (units SI, radians):

* **state** out of bounds: ``|beta| > 1 rad``, ``|phi| > 0.5 rad`` (wheel lift is at 5-10 deg
  of sprung-mass roll, a body rolled 29 deg on its suspension is over), yaw and roll rate beyond
  twice the plausibility limits of their gyros, tyre-force disturbances beyond twice the
  vehicle's weight (resp. that times its wheelbase), a road bank beyond 0.35 rad (20 deg) or its
  rate beyond 1 rad/s, a lateral accelerometer bias beyond 10 m/s² (an IMU tilted by 90 deg
  shows 9.8) or a gyro bias beyond 0.5 rad/s; or any state not finite;
* **covariance**: not finite, a negative variance, or a standard deviation beyond the same
  bound (the filter no longer knows anything the bounds do not);
* **NIS**: an accepted update whose normalised innovation squared per channel exceeds
  :data:`NIS_LIMIT`. The innovation gate (``filter.gate_threshold``, 30 by default) keeps every
  accepted channel below its threshold except when it re-admits a channel after
  ``filter.max_consecutive_rejections``; clean runs on plants mismatched with the
  configuration (wrong load, friction 0.6, IMU 1.5 m above the roll axis, 0.5 m/s² and
  0.02 rad/s biases) stay below NIS 7 per channel, so a re-admission at 100 means the
  measurement and the filter disagree by ten standard deviations: one of them is broken.

``LinAlgError`` from the filter's matrix algebra is the fourth cause (the pipeline catches it).

Biases: a reset keeps the learned sensor biases unless they are implicated, i.e. a bias state
or its covariance is what is out of bounds, or the filter diverged again within
:data:`BIAS_RESET_WINDOW` of message time after a reset that kept them (then what the biases
learnt during the fault is the likely cause).
"""

from __future__ import annotations

import numpy as np

from .estimator import BANK, BANK_RATE, BIAS_AY, BIAS_GX, BIAS_GZ, DIST_F, DIST_M
from .plausibility import PlausibilityConfig
from .vehicle import GRAVITY, VehicleParams

#: NIS per accepted channel above which an update is a divergence (see the module docstring).
NIS_LIMIT = 100.0
#: A second divergence within this time [s] after one also resets the sensor biases.
BIAS_RESET_WINDOW = 10.0
#: First index of the bias states (bounds beyond it implicate the biases).
_FIRST_BIAS = BIAS_AY
_NAMES = ("side slip", "yaw rate", "roll rate", "roll angle", "lateral force disturbance",
          "yaw moment disturbance", "road bank", "road bank rate", "lateral accelerometer bias",
          "yaw gyro bias", "roll gyro bias")


def state_bounds(vehicle: VehicleParams, limits: PlausibilityConfig, n: int) -> np.ndarray:
    """Largest plausible magnitude of each of the ``n`` filter states (module docstring)."""
    weight = vehicle.mass * GRAVITY
    bounds = np.empty(BIAS_GX + 1)
    bounds[:4] = (1.0, 2.0 * limits.max_yaw_rate, 2.0 * limits.max_roll_rate, 0.5)
    bounds[DIST_F] = 2.0 * weight
    bounds[DIST_M] = 2.0 * weight * (vehicle.cg_to_front_axle + vehicle.cg_to_rear_axle)
    bounds[BANK], bounds[BANK_RATE] = 0.35, 1.0
    bounds[BIAS_AY], bounds[BIAS_GZ], bounds[BIAS_GX] = 10.0, 0.5, 0.5
    return bounds[:n]


class DivergenceGuard:
    """Checks a filter against :func:`state_bounds` and :data:`NIS_LIMIT`."""

    def __init__(self, vehicle: VehicleParams, limits: PlausibilityConfig, n: int) -> None:
        self.bounds = state_bounds(vehicle, limits, n)
        self.variance_bounds = np.square(self.bounds)

    def check(self, x: np.ndarray, p: np.ndarray, nis: float, dof: int
              ) -> tuple[str, str, bool]:
        """``(kind, detail, biases implicated)`` of the first sign of divergence, or ``('', '',
        False)``.

        ``x``, ``p``: the filter's full state and covariance; ``nis`` and ``dof`` of the last
        update (``dof = 0``: no update).
        """
        bad = ~(np.abs(x) <= self.bounds)  # NaN fails the comparison too
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            return ("state", f"{_NAMES[i]} {x[i]:.3g} outside ±{self.bounds[i]:.3g}",
                    i >= _FIRST_BIAS)
        var = p.diagonal()
        bad = ~((var >= 0.0) & (var <= self.variance_bounds))
        if bad.any() or not np.isfinite(p).all():
            i = int(np.flatnonzero(bad)[0]) if bad.any() else 0
            return ("covariance", f"{_NAMES[i]} variance {var[i]:.3g} (std bound "
                    f"{self.bounds[i]:.3g})", i >= _FIRST_BIAS)
        if dof and not nis <= NIS_LIMIT * dof:
            return ("NIS", f"NIS {nis:.3g} over {dof} channel(s) (limit {NIS_LIMIT:g} per "
                    f"channel)", False)
        return "", "", False

