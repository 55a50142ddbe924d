"""The learner's band-passed regression signals and their excitation gate.

Both sides of the roll equation (:mod:`.roll_adaptation`) are filtered by the same band-pass
``G(s) = w_l^2 s^2 / ((s + w_h)^2 (s + w_l)^2)`` (a state-variable filter, exact per step;
``w_h``: ``band_low``, ``w_l``: ``band_high``): the ``s^2`` removes gyro and accelerometer
biases and a constant road bank, the low-pass the sensor noise, and the pass-band gain is one,
so ``a_bp`` is the band-passed lateral specific force [m/s²] and ``phi_bp``, ``phi_dot_bp``,
``phi_ddot_bp`` the band-passed roll angle [rad], rate [rad/s] and acceleration [rad/s²], all
from the roll-rate gyro alone (the main filter's model-dependent roll estimate is not used).

Excitation gating: the learner learns nothing (no update, no forgetting) unless the
exponentially weighted RMS (time constant ``excitation_window``) of the band-passed kinematic
lateral acceleration ``V r`` (speed times the yaw gyro) exceeds ``min_lateral_excitation`` and
that of ``phi_dot_bp`` exceeds ``min_roll_rate_excitation``. The gate takes ``V r``, not the
specific force ``acc_y``: a road bank entered on a straight changes ``acc_y`` by
``g sin(bank)`` and rolls the body with it, which the regression would read as a suspension
that rolls without lateral acceleration (a soft one), while ``V r`` stays zero; also below
``min_speed`` and when the filter's ``|LTR|`` exceeds ``max_ltr`` (near wheel lift the roll
equation no longer holds).

Plain Python/numpy, no rclpy.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
from scipy.linalg import expm

from .settings import LoadEstimationConfig


class BandPass:
    """State-variable band-pass ``s^k w_l^2 / ((s + w_h)^2 (s + w_l)^2)``, k = 0..3.

    Filters several input columns at once; outputs per column the band-passed integral,
    value, derivative and second derivative of the input (pass-band gain one for k = 1).
    Exact discretisation per step of an input that is constant or linear over the step (a
    first-order-hold ramp), cached by step.
    """

    def __init__(self, low_hz: float, high_hz: float, columns: int) -> None:
        wh, wl = 2 * math.pi * low_hz, 2 * math.pi * high_hz
        d = np.polymul(np.polymul([1.0, wh], [1.0, wh]), np.polymul([1.0, wl], [1.0, wl]))
        self.gain = wl * wl
        self.a = np.zeros((4, 4))
        self.a[:3, 1:] = np.eye(3)
        self.a[3] = -d[:0:-1]
        self.d0 = float(d[-1])
        self.z = np.zeros((4, columns))
        self.started = False
        self._cache: OrderedDict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = OrderedDict()

    def _discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(F, g0, g1)``: ``z(dt) = F z(0) + g0 u + g1 slope`` for the input ``u + slope s``."""
        key = round(dt * 1e7)
        if key not in self._cache:
            m = np.zeros((6, 6))  # states z, then the input and its slope
            m[:4, :4], m[3, 4], m[4, 5] = self.a * dt, dt, dt
            e = expm(m)
            self._cache[key] = (e[:4, :4], e[:4, 4], e[:4, 5])
            if len(self._cache) > 64:
                self._cache.popitem(last=False)
        return self._cache[key]

    def restart(self) -> None:
        """Forget the history; the next input starts the filter in its steady state."""
        self.started = False

    def step(self, dt: float, u: np.ndarray, initial: np.ndarray | None = None,
             slope: np.ndarray | None = None) -> np.ndarray:
        """Advance by ``dt`` [s] with input ``u`` (one value per column); returns (4, columns).

        The input over the step is ``u + slope s`` for ``s`` in ``[0, dt]`` [s] (``slope`` per
        column [1/s], default none: held). Row k is the band-passed k-th derivative of the
        integral, i.e. row 0 is the integral, row 1 the value, row 2 the derivative and row 3
        the second derivative. On the first step after a restart the filter starts in the
        steady state of the constant input ``initial`` (default ``u``).
        """
        if not self.started:
            self.z[:] = 0.0
            self.z[0] = (u if initial is None else initial) / self.d0
            self.started = True
        else:
            f, g0, g1 = self._discrete(dt)
            self.z = f @ self.z + np.outer(g0, u)
            if slope is not None:
                self.z += np.outer(g1, slope)
        return self.gain * self.z


class Excitation:
    """Exponentially weighted RMS of band-passed signals over a time constant [s]."""

    def __init__(self, window: float, size: int) -> None:
        self.window = window
        self.mean_square = np.zeros(size)

    def step(self, dt: float, values: np.ndarray, previous: np.ndarray | None = None
             ) -> np.ndarray:
        """Add the signals over ``dt`` [s]; returns the current RMS per signal.

        Over the step the signals are ``values`` held, or, with ``previous``, the straight line
        from ``previous`` to ``values`` (its mean square: ``(a² + a b + b²) / 3``).
        """
        alpha = 1.0 - math.exp(-dt / self.window)
        square = (np.square(values) if previous is None
                  else (previous * previous + previous * values + values * values) / 3.0)
        self.mean_square += alpha * (square - self.mean_square)
        return np.sqrt(self.mean_square)

    def reset(self) -> None:
        """Forget the history (no excitation)."""
        self.mean_square[:] = 0.0


class GatedSignals:
    """The band-passed regression signals of the learner and their excitation gate.

    :meth:`step` is called on every filter step; it accumulates the inputs and, every
    ``sample_period`` (the learner's sample instants), band-passes
    ``[gyro_x, acc_y, unit step, V r]`` (the third column: the response to a unit step at the
    restart, the start-up transient; the fourth: the kinematic lateral acceleration, speed times
    yaw rate) over the period in one exact step, and updates the excitation RMS
    (:class:`Excitation`, the band-passed signals taken as linear between two such steps). The
    learner reads the band-passed signals only at these instants, so a filter step pays a few
    additions. The input of that step is the straight line fitted (least squares) to the
    period's inputs, i.e. with their mean and first moment: the band-pass output then equals
    that of stepping it on every sample (each held over its step) to 0.1 % of its range on
    truck roll (``test_gated_signals.py``); the plain mean would be 9 % off in the roll
    acceleration. Nothing is aliased: the line keeps the period's integral of the input, and
    the band-pass cuts off far below the sample rate. A ``sample_period`` longer than
    ``1 / (2 pi band_high)`` is band-passed in steps of at most that length
    (:meth:`band_step`).

    :attr:`excited`: the RMS of the band-passed kinematic lateral acceleration and roll rate at
    the latest sample instant reach ``min_lateral_excitation`` / ``min_roll_rate_excitation``,
    and, on this step, speed >= ``min_speed`` and the filter's ``|LTR| <= max_ltr`` (a NaN LTR,
    none computed below ``prediction.min_speed``, does not block: at such speeds the roll
    equation holds and wheel lift is far).
    """

    def __init__(self, config: LoadEstimationConfig) -> None:
        self.band = BandPass(config.band_low, config.band_high, 4)
        self.excitation = Excitation(config.excitation_window, 2)
        self.excited = False
        #: Speed and LTR allow learning (:attr:`excited` without the RMS thresholds).
        self.eligible = False
        self._rms_met = False  # the RMS thresholds at the latest band-pass step
        self._since_sample = 0.0  # [s] since the latest sample instant
        self._span = 0.0  # [s] of input accumulated since the latest band-pass step
        #: Integrals over the span of gyro_x, acc_y, V r (u ds) and of their first moments
        #: (u s ds, s from the span's start)
        self._sums = [0.0] * 6
        self._bp = np.zeros((4, 4))  # band-pass output at the latest band-pass step
        self._speed = self._ltr = math.nan  # [m/s], [-] of the latest step (:meth:`holding`)

    @staticmethod
    def band_step(config: LoadEstimationConfig) -> float:
        """Longest band-pass step [s]: ``1 / (2 pi band_high)``, one radian of its corner."""
        return 1.0 / (2.0 * math.pi * config.band_high)

    def restart(self) -> None:
        """Signal break: restart the band-pass and the excitation RMS."""
        self.band.restart()
        self.excitation.reset()
        self.excited = self.eligible = self._rms_met = False

    def step(self, config: LoadEstimationConfig, dt: float, roll_rate: float,
             lateral_accel: float, yaw_rate: float, speed: float, ltr: float
             ) -> np.ndarray | None:
        """Advance by ``dt`` [s]; at a sample instant return the band-passed rows (4, 4).

        Rows as :meth:`BandPass.step`, columns the four inputs; None between sample instants.
        Inputs: gyro_x [rad/s], acc_y [m/s²], gyro_z [rad/s], speed [m/s] and the filter's LTR.
        """
        turn = speed * yaw_rate
        if not self.band.started:  # starts in the steady state of this step's inputs
            self._bp = self.band.step(0.0, np.array([roll_rate, lateral_accel, 1.0, turn]),
                                      initial=np.array([roll_rate, lateral_accel, 0.0, turn]))
            self._span, self._sums = 0.0, [0.0] * 6
            self._rms_met = self._met(config, np.sqrt(self.excitation.mean_square))
        else:
            sums, mid = self._sums, self._span + 0.5 * dt  # the step's own moment arm
            sums[0] += roll_rate * dt
            sums[1] += lateral_accel * dt
            sums[2] += turn * dt
            sums[3] += roll_rate * dt * mid
            sums[4] += lateral_accel * dt * mid
            sums[5] += turn * dt * mid
            self._span += dt
        self._since_sample += dt
        sample = self._since_sample + 1e-9 >= config.sample_period
        if sample:
            self._since_sample = 0.0
        if self._span > 0.0 and (sample or self._span + 1e-9 >= self.band_step(config)):
            self._band_pass(config)
        self._speed, self._ltr = speed, ltr
        self.eligible = bool(speed >= config.min_speed and not abs(ltr) > config.max_ltr)
        self.excited = self.eligible and self._rms_met
        return self._bp if sample else None

    def _band_pass(self, config: LoadEstimationConfig) -> None:
        """One band-pass step over the accumulated span, input the fitted line; update the RMS.

        The line ``c0 + c1 s`` over ``[0, T]`` with the inputs' integral ``S0`` and first moment
        ``S1``: ``c1 = 12 (S1 - T S0 / 2) / T^3``, ``c0 = S0 / T - c1 T / 2``.
        """
        span, sums = self._span, self._sums
        integral = np.array([sums[0], sums[1], span, sums[2]])  # columns as the band-pass
        moment = np.array([sums[3], sums[4], 0.5 * span * span, sums[5]])
        slope = 12.0 * (moment - 0.5 * span * integral) / span ** 3
        previous = self._bp[2, ::3]
        self._bp = bp = self.band.step(span, integral / span - 0.5 * span * slope, slope=slope)
        self._rms_met = self._met(config, self.excitation.step(span, bp[2, ::3], previous))
        self._span, self._sums = 0.0, [0.0] * 6

    def holding(self, config: LoadEstimationConfig) -> str:
        """Why the latest step taught nothing, naming the setting and the driving that would.

        Empty when it was excited. The first of: no samples yet, speed, ``|LTR|``, the lateral
        and the roll-rate excitation (the band-pass passes changes, not a steady turn).
        """
        if self.excited:
            return ""
        if not self.band.started:
            return "no samples yet"
        if not self._speed >= config.min_speed:
            return (f"speed {self._speed:.1f} m/s below load_estimation.min_speed "
                    f"({config.min_speed:g} m/s)")
        if abs(self._ltr) > config.max_ltr:
            return (f"|LTR| {abs(self._ltr):.2f} above load_estimation.max_ltr "
                    f"({config.max_ltr:g}): near wheel lift the roll equation does not hold")
        rms = np.sqrt(self.excitation.mean_square)
        if rms[1] < config.min_lateral_excitation:
            return (f"band-passed V r RMS {rms[1]:.2f} m/s^2 below "
                    f"load_estimation.min_lateral_excitation ({config.min_lateral_excitation:g}"
                    f" m/s^2): a steady speed and curve teach nothing; turn entries and exits, "
                    f"lane changes or weaving would")
        return (f"band-passed roll-rate RMS {math.degrees(rms[0]):.3f} deg/s below "
                f"load_estimation.min_roll_rate_excitation "
                f"({math.degrees(config.min_roll_rate_excitation):.3f} deg/s): firmer turn "
                f"entries would (no roll-rate gyro on the body?)")

    @staticmethod
    def _met(config: LoadEstimationConfig, rms: np.ndarray) -> bool:
        """Whether the RMS ``[roll rate, V r]`` reach the excitation thresholds."""
        return bool(rms[1] >= config.min_lateral_excitation
                    and rms[0] >= config.min_roll_rate_excitation)
