"""Steady-state cornering with saturating brush tyres and lateral load transfer.

The linear 3-DOF model keeps building lateral force with steer; a real truck's tyres saturate,
and lateral load transfer unloads the inner tyres, which then saturate first. This module
computes, for one forward speed, the steady-state turn of the same vehicle with

* brush (Fiala) tyres of friction coefficient ``mu``: per tyre
  ``F = mu F_z (1 - (1 - q)^3)``, ``q = min(1, K |tan alpha| / (3 mu F_z))``, with the cornering
  stiffness proportional to the tyre's normal load (``K = K0 F_z / F_z0``, so the axle's
  small-slip stiffness is the model's ``2 K0`` whatever the load transfer);
* normal loads ``F_z0 (1 +- LTR)`` on each axle, with the LTR of MODEL.md at the steady roll
  angle ``phi = (roll gradient) a_y``; with load-proportional stiffness the transfer does not
  change the axle force of a brush pair, but it ends the table at wheel lift (|LTR| = 1);
* the model's roll steer and steady yaw balance ``l_f F_f = l_r F_r``.

Given a lateral acceleration ``a_y`` every quantity follows in closed form except the slip
angle of an axle whose two tyres carry different loads, found by bisection; so the table
``delta(a_y)`` is built once per speed on a grid up to the largest ``a_y`` both axles can
sustain, and inverted by interpolation. :func:`equivalent_steer` turns a held road-wheel angle
into the angle that makes the *linear* model settle where the saturating tyres would, which is
how :mod:`roll_predictor.prediction` respects the friction limit along its horizon.
Units SI, angles in rad, ``delta > 0`` left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .load_transfer import static_ltr
from .vehicle import GRAVITY, VehicleParams
from .yaw_roll import steady_roll_gradient, steady_state

_GRID = 400


@dataclass(frozen=True)
class CorneringTable:
    """Steady-state turn of the saturating-tyre vehicle at one speed.

    Attributes:
        speed: forward speed [m/s].
        ay: (n,) lateral accelerations [m/s²] from 0 to the sustainable maximum.
        delta: (n,) road-wheel angle [rad] that holds each ``ay``.
        ltr: (n,) load transfer ratio at each ``ay``.
        linear_gain: steady ``a_y / delta`` of the linear model [m/s² per rad].
    """

    speed: float
    ay: np.ndarray
    delta: np.ndarray
    ltr: np.ndarray
    linear_gain: float

    @property
    def max_ay(self) -> float:
        """Largest sustainable steady lateral acceleration [m/s²]."""
        return float(self.ay[-1])

    def steady_ay(self, delta: np.ndarray) -> np.ndarray:
        """Steady lateral acceleration [m/s²] for held road-wheel angles ``delta`` [rad]."""
        magnitude = np.interp(np.abs(delta), self.delta, self.ay)
        return np.sign(delta) * magnitude


def _axle_slip(k0: float, fz0: float, mu: float, force: np.ndarray) -> np.ndarray:
    """``|tan alpha|`` at which an axle's two brush tyres give ``force`` [N] (closed form).

    With the stiffness proportional to load both tyres have the same ``q``, so the axle force
    is ``2 mu F_z0 (1 - (1 - q)^3)`` whatever the load transfer (as long as no wheel lifts).
    """
    ratio = np.clip(force / (2.0 * mu * fz0), 0.0, 1.0)
    return 3.0 * mu * fz0 / k0 * (1.0 - np.cbrt(1.0 - ratio))


def cornering_table(vehicle: VehicleParams, speed: float, mu: float) -> CorneringTable:
    """Tabulate the saturating-tyre steady turn at ``speed`` [m/s] with friction ``mu``."""
    p = vehicle
    big_l = p.wheelbase
    fz0_f = p.mass * GRAVITY * p.cg_to_rear_axle / (2.0 * big_l)
    fz0_r = p.mass * GRAVITY * p.cg_to_front_axle / (2.0 * big_l)
    gradient = steady_roll_gradient(p)
    ay_top = mu * GRAVITY
    ay = np.linspace(0.0, ay_top, _GRID)
    phi = gradient * ay
    ltr = np.clip(static_ltr(p, ay, phi), -1.0, 1.0)
    f_front = p.mass * ay * p.cg_to_rear_axle / big_l
    f_rear = p.mass * ay * p.cg_to_front_axle / big_l
    ok = (f_front < 0.999 * 2.0 * mu * fz0_f) & (f_rear < 0.999 * 2.0 * mu * fz0_r) & (
        np.abs(ltr) < 1.0)
    last = max(int(np.flatnonzero(ok)[-1]) if ok.any() else 1, 1)
    ay, phi, ltr = ay[:last + 1], phi[:last + 1], ltr[:last + 1]
    f_front, f_rear = f_front[:last + 1], f_rear[:last + 1]
    slip_f = np.arctan(_axle_slip(p.front_cornering_stiffness, fz0_f, mu, f_front))
    slip_r = np.arctan(_axle_slip(p.rear_cornering_stiffness, fz0_r, mu, f_rear))
    r = ay / speed
    # Forces to the left need negative slip: alpha = -slip. From the rear axle,
    # alpha_r = beta - l_r r / V - eps_r phi, then delta from the front axle.
    beta = -slip_r + p.cg_to_rear_axle * r / speed + p.rear_roll_steer * phi
    delta = beta + p.cg_to_front_axle * r / speed - p.front_roll_steer * phi + slip_f
    delta = np.maximum.accumulate(delta)  # monotone for inversion (flat where saturated)
    gain = steady_state(p, speed).lateral_acceleration_gain
    return CorneringTable(float(speed), ay, delta, ltr, float(gain))


def equivalent_steer(table: CorneringTable, delta: np.ndarray) -> np.ndarray:
    """Road-wheel angles [rad] whose *linear* steady state is the saturating-tyre one."""
    return table.steady_ay(np.asarray(delta, dtype=float)) / table.linear_gain

