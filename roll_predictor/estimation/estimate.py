"""The filter's estimate of one step, as the pipeline gives it to the learner and the outputs.

Plain data (SI units, radians, seconds); no rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

#: One recorded filter step: ``(dt [s], speed [m/s], steer [rad], channels, channel stds)``.
Step = tuple[float, float, float, dict, Mapping[str, float] | None]


@dataclass
class Estimate:
    """The filter part of one step (SI units, radians, seconds): :meth:`RollPipeline.estimate`.

    A record, not to be changed once made (not frozen: a frozen dataclass costs several times
    more to make, and one is made per filter step).

    ``state`` is ``[beta, r, phi_dot, phi]``; estimates are NaN while ``active`` is False.
    ``accel_bias`` [m/s²] is the filter's lateral accelerometer bias state and ``model_blend``
    the share of the 3-DOF model in the step's model (1 above ``filter.min_speed``, 0 in the
    kinematic low-speed model; both NaN while inactive). ``bank`` [rad] is the road bank state
    (> 0 left side up, the same sense as the roll), ``bank_var`` its variance and
    ``roll_bank_cov`` its covariance with the roll ``state[3]`` [rad²]: ``state[3]`` is the body
    roll on the suspension relative to the road, :attr:`roll_gravity` the attitude's roll
    relative to the gravity-aligned frame (body roll plus bank: what an INS shows).
    ``record`` is the step's filter input ``(dt, speed, steer, channels, channel stds)`` that
    :meth:`RollPipeline.finish` gives to the learner. ``inactive_reason`` says why an inactive
    step has no estimate (empty when active).
    """

    t: float
    active: bool
    state: np.ndarray
    covariance: np.ndarray
    ay: float
    ay_var: float
    nis: float
    accepted: tuple[str, ...]
    rejected: tuple[str, ...]
    speed: float
    steer: float
    accel_bias: float = math.nan
    model_blend: float = math.nan
    bank: float = math.nan
    bank_var: float = math.nan
    roll_bank_cov: float = math.nan
    record: Step = field(default=(math.nan, math.nan, math.nan, {}, None), repr=False,
                         compare=False)
    inactive_reason: str = ""

    @property
    def roll_gravity(self) -> float:
        """Roll [rad] relative to the gravity-aligned frame: body roll plus road bank."""
        return float(self.state[3]) + self.bank

    @property
    def roll_gravity_var(self) -> float:
        """Variance [rad²] of :attr:`roll_gravity` (with the roll-bank covariance)."""
        return float(self.covariance[3, 3]) + self.bank_var + 2.0 * self.roll_bank_cov
