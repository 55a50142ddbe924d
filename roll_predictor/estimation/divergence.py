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
* **NIS**: a channel the innovation gate re-admits after ``filter.max_consecutive_rejections``
  rejections in a row (its measurement and the filter have disagreed by more than the gate for
  that long: one of them is broken, and updating with it, what the re-admission alone would
  do, makes the filter follow a broken roll gyro into a 20 deg roll), or an update whose joint
  NIS per accepted channel exceeds :data:`NIS_LIMIT` (the gate disabled). Clean runs of seven
  manoeuvres on plants mismatched with the configuration (the other load case, friction 0.4
  and 0.6, IMU 1.5 m above the roll axis or 3 m ahead of the CG, 0.5 m/s² and 0.02 rad/s
  biases) never re-admit a channel and stay below NIS 7 per channel.

``LinAlgError`` from the filter's matrix algebra is the fourth cause (the pipeline catches it).

The reset (:meth:`roll_predictor.estimator.RollEstimator.restart`) restarts the dynamic states
and keeps what the filter learnt over minutes, the road bank and the sensor biases, unless
they are implicated: a bank or bias state or its variance out of bounds is forgotten at once;
the bias of a re-admitted channel is forgotten once that channel has kept diverging for
:data:`BIAS_PERSISTENCE` (divergences less than :data:`BIAS_RESET_WINDOW` apart): a
persistent offset, such as an IMU knocked askew, is then learnt afresh instead of the channel
being rejected for ever. A shorter fault leaves the biases alone: the lateral accelerometer
bias in particular is told apart from the roll angle and the bank only over minutes of
driving, so forgetting it would leave a roll error for minutes, more than the fault did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.vehicle import GRAVITY, VehicleParams
from .estimator import (
    BANK,
    BANK_RATE,
    BIAS_AY,
    BIAS_GX,
    BIAS_GZ,
    BIAS_OF,
    DIST_F,
    DIST_M,
    UpdateReport,
)
from .plausibility import PlausibilityConfig

#: NIS per accepted channel above which an update is a divergence (see the module docstring).
NIS_LIMIT = 100.0
#: A channel diverging for this long [s] has its sensor bias forgotten ...
BIAS_PERSISTENCE = 5.0
#: ... counting divergences of the channel less than this [s] apart as one episode.
BIAS_RESET_WINDOW = 10.0
#: First of the slow states (bank, biases) the reset keeps unless they are out of bounds.
_FIRST_SLOW = BANK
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


@dataclass(frozen=True)
class Divergence:
    """A sign of divergence.

    Its ``kind`` (state, covariance, NIS, linear algebra), what was seen (``detail``), the bank
    and bias states to ``forget`` at once, those under ``suspect`` (forgotten when it
    persists) and, for a re-admission, the ``channels`` that disagree with the filter.
    """

    kind: str
    detail: str
    forget: tuple[int, ...] = ()
    suspect: tuple[int, ...] = ()
    channels: tuple[str, ...] = ()


class DivergenceGuard:
    """Checks a filter against :func:`state_bounds` and :data:`NIS_LIMIT`."""

    def __init__(self, vehicle: VehicleParams, limits: PlausibilityConfig, n: int) -> None:
        self.bounds = state_bounds(vehicle, limits, n)
        self.variance_bounds = np.square(self.bounds)

    def check(self, x: np.ndarray, p: np.ndarray, report: UpdateReport) -> Divergence | None:
        """Return the first sign of divergence, None if there is none.

        ``x`` and ``p`` are the filter's full state and covariance after the update ``report``.
        """
        var = p.diagonal()
        if not ((np.abs(x) <= self.bounds).all() and math.isfinite(p.sum())
                and ((var >= 0.0) & (var <= self.variance_bounds)).all()):
            fault = self._bounds_fault(x, p)  # the usual step: three reductions, no more
            if fault is not None:
                return fault
        if report.readmitted:
            names = tuple(name for name, _ in report.readmitted)
            detail = ", ".join(f"{name} (NIS {nis:.3g})" for name, nis in report.readmitted)
            return Divergence("NIS", f"{detail} rejected by the gate too often in a row",
                              suspect=tuple(BIAS_OF[name] for name in names), channels=names)
        if report.dof and not report.nis <= NIS_LIMIT * report.dof:
            return Divergence("NIS", f"NIS {report.nis:.3g} over {report.dof} channel(s) "
                              f"(limit {NIS_LIMIT:g} per channel)")
        return None

    def _bounds_fault(self, x: np.ndarray, p: np.ndarray) -> Divergence | None:
        """Return the fault of the state or covariance out of its bounds (NaN is): the first."""
        bad = ~(np.abs(x) <= self.bounds)  # NaN fails the comparison too
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            return Divergence("state", f"{_NAMES[i]} {x[i]:.3g} outside ±{self.bounds[i]:.3g}",
                              forget=_slow(bad))
        var = p.diagonal()
        bad = ~((var >= 0.0) & (var <= self.variance_bounds)) | ~np.isfinite(p).all(axis=0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            return Divergence("covariance", f"{_NAMES[i]} variance {var[i]:.3g} (std bound "
                              f"{self.bounds[i]:.3g})", forget=_slow(bad))
        return None


def _slow(bad: np.ndarray) -> tuple[int, ...]:
    """Return the indices of the slow states (bank, biases) flagged in ``bad``."""
    return tuple(int(i) for i in np.flatnonzero(bad) if i >= _FIRST_SLOW)
