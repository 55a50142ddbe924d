"""The learner's band-passed signals: one band-pass step per sample period on the mean inputs."""

import math

import numpy as np
import pytest

from roll_predictor.learning.gated_signals import (
    BandPass,
    Excitation,
    GatedSignals,
)
from roll_predictor.learning.settings import LoadEstimationConfig

CONFIG = LoadEstimationConfig()


def _signals(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll rate [rad/s], lateral specific force [m/s²] and yaw rate [rad/s] of a slalom.

    0.3 Hz and 0.9 Hz components on constant sensor biases.
    """
    roll_rate = 0.02 * np.sin(2 * math.pi * 0.3 * t) + 0.01 * np.sin(2 * math.pi * 0.9 * t) + 0.004
    accel = 1.5 * np.sin(2 * math.pi * 0.3 * t - 0.4) + 0.5 * np.sin(2 * math.pi * 0.9 * t) + 0.2
    yaw_rate = 0.08 * np.sin(2 * math.pi * 0.3 * t - 0.5)
    return roll_rate, accel, yaw_rate


def _sampled(rate_hz: float, seconds: float = 40.0, config=CONFIG):
    """Band-passed rows at the sample instants and the excitation gate, at an IMU rate."""
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    roll_rate, accel, yaw_rate = _signals(t)
    signals = GatedSignals(config)
    out, excited = [], []
    for i in range(1, len(t)):
        bp = signals.step(config, t[i] - t[i - 1], roll_rate[i], accel[i], yaw_rate[i], 20.0, 0.1)
        if bp is not None:
            out.append(bp.copy())
        excited.append(signals.excited)
    return np.array(out), np.array(excited)


def _per_step(rate_hz: float, seconds: float = 40.0, period: float = CONFIG.sample_period):
    """Band-pass every IMU sample (the reference), read every ``period``."""
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    roll_rate, accel, yaw_rate = _signals(t)
    band = BandPass(CONFIG.band_low, CONFIG.band_high, 4)
    every = round(period * rate_hz)
    out = []
    for i in range(1, len(t)):
        u = np.array([roll_rate[i], accel[i], 1.0, 20.0 * yaw_rate[i]])
        initial = u.copy()
        initial[2] = 0.0
        bp = band.step(t[i] - t[i - 1], u, initial=initial)
        if i % every == 0:
            out.append(bp)
    return np.array(out)


def test_between_sample_instants_there_is_no_band_pass_output():
    config = CONFIG
    signals = GatedSignals(config)
    returned = [signals.step(config, 0.01, 0.01, 1.0, 0.05, 20.0, 0.1) is not None
                for _ in range(50)]
    assert sum(returned) == 5  # every sample_period (0.1 s) of 0.01 s steps
    assert returned[9] and not any(returned[:9])


@pytest.mark.parametrize("rate_hz", [100.0, 1000.0])
def test_one_step_per_sample_period_matches_the_band_pass_of_every_sample(rate_hz):
    """One step per sample period agrees with a step per IMU sample to 0.2 % of the range.

    The band-passed roll angle, rate, acceleration and specific force the learner reads.
    """
    sampled, _ = _sampled(rate_hz)
    reference = _per_step(rate_hz)
    n = min(len(sampled), len(reference))
    late = slice(n // 2, n)  # after the start-up transient
    for row, col in ((1, 0), (2, 0), (3, 0), (2, 1)):
        got, want = sampled[late, row, col], reference[late, row, col]
        assert np.max(np.abs(got - want)) <= 0.002 * np.max(np.abs(want)), (row, col)


def test_a_long_sample_period_is_band_passed_in_steps_of_at_most_one_radian():
    long = LoadEstimationConfig(sample_period=1.0)
    sampled, _ = _sampled(100.0, config=long)
    reference = _per_step(100.0, period=1.0)
    n = min(len(sampled), len(reference))
    late = slice(n // 2, n)
    got, want = sampled[late, 2, 0], reference[late, 2, 0]
    assert np.max(np.abs(got - want)) <= 0.03 * np.max(np.abs(want))


def test_the_excitation_rms_follows_that_of_every_sample():
    """The gate's RMS, updated once per sample period, within 1 % of the RMS of every sample."""
    t = np.arange(0.0, 40.0, 0.001)
    roll_rate, accel, yaw_rate = _signals(t)
    signals = GatedSignals(CONFIG)
    band = BandPass(CONFIG.band_low, CONFIG.band_high, 4)
    excitation = Excitation(CONFIG.excitation_window, 2)
    ratios = []
    for i in range(1, len(t)):
        dt = t[i] - t[i - 1]
        sampled = signals.step(CONFIG, dt, roll_rate[i], accel[i], yaw_rate[i], 20.0, 0.1)
        u = np.array([roll_rate[i], accel[i], 1.0, 20.0 * yaw_rate[i]])
        rms = excitation.step(dt, band.step(dt, u, initial=u * [1, 1, 0, 1])[2, ::3])
        if sampled is not None and t[i] > 10.0:
            ratios.append(np.sqrt(signals.excitation.mean_square) / rms)
    assert np.all(np.abs(np.array(ratios) - 1.0) <= 0.01)
