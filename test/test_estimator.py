"""Kalman filter behaviour: consistency on its own model, gating, low speed, covariance health."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from roll_predictor.estimation import measurement
from roll_predictor.estimation.estimator import (
    BANK,
    BIAS_AY,
    BIAS_GX,
    EstimatorConfig,
    FilterNoise,
    RollEstimator,
)
from roll_predictor.estimation.measurement import ImuMounting, Mounting
from roll_predictor.model.vehicle import PRESETS

LOADED = PRESETS["paper_loaded"]
DT = 0.01
SPEED = 20.0
CHANNELS = ("yaw_rate", "roll_rate", "lateral_accel")


def _truth_measurements(est: RollEstimator, x: np.ndarray, delta: float,
                        rng: np.random.Generator) -> dict[str, float]:
    """Channels of the filter's own measurement model at truth ``x`` with its noise."""
    saved = est.x
    est.x = x
    values, _ = est.expected(list(CHANNELS))
    est.x = saved
    noise = est.config.noise
    return {name: float(v + rng.normal(0.0, noise.measurement_std(name)))
            for name, v in zip(CHANNELS, values)}


def _draw(rng: np.random.Generator, cov: np.ndarray) -> np.ndarray:
    """Zero-mean Gaussian sample of ``cov`` (eigen-decomposition: cov mixes N² and rad²)."""
    w, v = np.linalg.eigh(cov)
    return v @ (np.sqrt(np.clip(w, 0.0, None)) * rng.standard_normal(len(w)))


def _monte_carlo(runs: int, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """NEES (runs x steps) and NIS (runs x steps) on data from the filter's own model."""
    rng = np.random.default_rng(seed)
    nees = np.zeros((runs, steps))
    nis = np.zeros((runs, steps))
    for run in range(runs):
        est = RollEstimator(LOADED)
        est.predict(DT, SPEED, 0.0)  # activate; x, P at their initial values
        x = est.x + _draw(rng, est.P)
        delta = 0.0
        for k in range(steps):
            if k % 50 == 0:
                delta = rng.normal(0.0, 0.03)
            model = est._models.get(SPEED, DT)
            x = model.F @ x + model.G * delta + _draw(rng, model.Q)
            est.predict(DT, SPEED, delta)
            report = est.update(_truth_measurements(est, x, delta, rng))
            err = x - est.x
            nees[run, k] = err @ np.linalg.solve(est.P, err)
            nis[run, k] = report.nis
    return nees, nis


def test_nees_and_nis_inside_95_percent_bounds_on_the_linear_model() -> None:
    runs, steps = 24, 250
    nees, nis = _monte_carlo(runs, steps, seed=3)
    n, m = RollEstimator(LOADED).n, 3
    lo_e, hi_e = chi2.ppf([0.025, 0.975], runs * n) / runs
    lo_i, hi_i = chi2.ppf([0.025, 0.975], runs * m) / runs
    mean_nees, mean_nis = nees.mean(axis=0), nis.mean(axis=0)
    assert np.mean((mean_nees > lo_e) & (mean_nees < hi_e)) >= 0.9
    assert np.mean((mean_nis > lo_i) & (mean_nis < hi_i)) >= 0.9
    # Averaged over everything the statistics must match their dimensions (the NEES of slowly
    # observable bias states is correlated over a run, hence the wider tolerance).
    assert abs(nees.mean() - n) < 0.15 * n
    assert abs(nis.mean() - m) < 0.05 * m


def test_filter_with_inflated_noise_is_flagged_by_nis() -> None:
    """The consistency test can fail: a filter told 4x too little measurement noise."""
    rng = np.random.default_rng(5)
    tight = FilterNoise(yaw_rate_std=0.00075, roll_rate_std=0.00075, lateral_accel_std=0.02)
    truth_est = RollEstimator(LOADED)
    est = RollEstimator(LOADED, EstimatorConfig(noise=tight, gate_threshold=0.0))
    truth_est.predict(DT, SPEED, 0.0)
    est.predict(DT, SPEED, 0.0)
    x = truth_est.x.copy()
    nis = []
    for _ in range(400):
        model = truth_est._models.get(SPEED, DT)
        x = model.F @ x + _draw(rng, model.Q)
        truth_est.predict(DT, SPEED, 0.0)
        est.predict(DT, SPEED, 0.0)
        nis.append(est.update(_truth_measurements(truth_est, x, 0.0, rng)).nis)
    assert np.mean(nis) > chi2.ppf(0.999, 400 * 3) / 400


def _run_steady(est: RollEstimator, steps: int, z: dict[str, float], delta: float = 0.0) -> None:
    for _ in range(steps):
        est.predict(DT, SPEED, delta)
        est.update(z)


def test_spike_is_gated_without_losing_track() -> None:
    est = RollEstimator(LOADED)
    z = {"yaw_rate": 0.0, "roll_rate": 0.0, "lateral_accel": 0.0}
    _run_steady(est, 300, z)
    before = est.x.copy()
    est.predict(DT, SPEED, 0.0)
    report = est.update({**z, "lateral_accel": 30.0})
    assert "lateral_accel" in report.rejected
    assert set(report.accepted) == {"yaw_rate", "roll_rate"}
    assert abs(math.degrees(est.x[3] - before[3])) < 0.01
    _run_steady(est, 50, z)
    assert abs(math.degrees(est.x[3])) < 0.01


def test_persistent_change_is_followed_after_consecutive_rejections() -> None:
    cfg = EstimatorConfig(max_consecutive_rejections=5)
    est = RollEstimator(LOADED, cfg)
    _run_steady(est, 300, {"yaw_rate": 0.0, "lateral_accel": 0.0, "roll_rate": 0.0})
    reports = []
    for _ in range(400):
        est.predict(DT, SPEED, 0.0)
        reports.append(est.update({"yaw_rate": 0.0, "roll_rate": 0.0, "lateral_accel": 12.0}))
    assert "lateral_accel" in reports[0].rejected
    assert "lateral_accel" in reports[5].accepted
    predicted, _ = est.expected(["lateral_accel"])
    assert predicted[0] == pytest.approx(12.0, abs=0.1)


def test_constant_accelerometer_offset_goes_to_the_bias_not_the_roll() -> None:
    """An offset of 0.51 m/s² there from the start, never seen by the roll gyro, is bias.

    No steering holds the truck against a bank either: a real 3 degree bank would lean the
    loaded truck's body by 0.94 degrees.
    """
    est = RollEstimator(LOADED)
    offset = 9.81 * math.sin(math.radians(3.0))
    _run_steady(est, 1500, {"yaw_rate": 0.0, "roll_rate": 0.0, "lateral_accel": offset})
    assert abs(math.degrees(est.x[3])) < 0.2
    assert abs(math.degrees(est.x[BANK])) < 0.6
    assert est.x[BIAS_AY] > 0.7 * offset


def test_low_speed_limits_and_clean_reentry() -> None:
    est = RollEstimator(LOADED)
    z = {"yaw_rate": 0.02, "roll_rate": 0.0, "lateral_accel": 0.5}
    _run_steady(est, 200, z, delta=0.01)
    bias = est.x[BIAS_AY]
    assert est.predict(DT, 2.0, 0.01)  # the 3-DOF filter runs down to half of min_speed
    assert not est.predict(DT, 1.0, 0.01)
    assert not est.active
    assert est.update(z).dof == 0
    kinematic = RollEstimator(LOADED, kinematic=True)
    assert kinematic.predict(DT, 1.0, 0.01)  # walking pace: the kinematic filter runs
    assert not kinematic.predict(DT, 0.1, 0.01)  # standstill
    assert not kinematic.predict(DT, 0.25, 0.01)  # inside the hysteresis band
    assert not est.predict(DT, 1.55, 0.01)  # inside the hysteresis band
    slow = est.x[BANK:].copy()  # road bank and biases: kept across the re-entry
    assert est.predict(DT, 4.0, 0.01)
    assert est.active
    assert est.x[BIAS_AY] == bias  # learned bias kept
    # one step from straight ahead on the kept road bank
    assert np.allclose(est.x[:4], est.model.F[:4, BANK:] @ slow + est.model.G[:4] * 0.01)


def test_covariance_stays_symmetric_positive_definite() -> None:
    rng = np.random.default_rng(7)
    est = RollEstimator(LOADED)
    for k in range(3000):
        speed = 5.0 + 30.0 * (0.5 + 0.5 * math.sin(k / 200))
        est.predict(DT, speed, 0.1 * math.sin(k / 30))
        z = {name: rng.normal(0.0, 2.0) for name in CHANNELS}
        if k % 3:
            z.pop("roll_rate")  # channels at different rates
        est.update(z)
        assert np.allclose(est.P, est.P.T)
    assert np.all(np.linalg.eigvalsh(est.P) > 0.0)
    assert np.all(np.isfinite(est.x))


def test_channels_at_different_rates_are_handled() -> None:
    est = RollEstimator(LOADED)
    est.predict(DT, SPEED, 0.0)
    report = est.update({"yaw_rate": 0.01})
    assert report.accepted == ("yaw_rate",) and report.dof == 1


def test_chassis_mounting_has_no_roll_rate() -> None:
    with pytest.raises(ValueError, match="use_roll_rate"):
        EstimatorConfig(mounting=ImuMounting(Mounting.CHASSIS))
    est = RollEstimator(LOADED, EstimatorConfig(mounting=ImuMounting(Mounting.CHASSIS),
                                                use_roll_rate=False))
    assert est.n == BIAS_GX
    est.predict(DT, SPEED, 0.0)
    assert est.update({"yaw_rate": 0.0, "roll_rate": 0.1, "lateral_accel": 0.0}).dof == 2


def test_measurement_jacobian_matches_finite_differences() -> None:
    est = RollEstimator(LOADED)
    est.predict(DT, SPEED, 0.05)
    rows = est._output_rows()
    x = np.r_[0.01, 0.1, 0.05, 0.08, 500.0, -300.0, 0.06, 0.01, np.zeros(est.n - 8)]
    for kind, bank in ((kind, bank) for kind in Mounting for bank in (None, BANK)):
        mounting = ImuMounting(kind, lever_arm=0.4)
        names = [n for n in CHANNELS if n != "roll_rate" or mounting.has_roll_rate]
        _, jac = measurement.channels(names, mounting, x, 0.05, rows, bank)
        for j in range(est.n):
            step = np.zeros(est.n)
            step[j] = 1e-6
            hi, _ = measurement.channels(names, mounting, x + step, 0.05, rows, bank)
            lo, _ = measurement.channels(names, mounting, x - step, 0.05, rows, bank)
            assert np.allclose((hi - lo) / 2e-6, jac[:, j], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("kwargs, name", [
    ({"lateral_accel_std": 0.0}, "filter.lateral_accel_std"),
    ({"yaw_moment_psd": math.nan}, "filter.yaw_moment_psd"),
    ({"accel_bias_psd": -1.0}, "filter.accel_bias_psd"),
])
def test_noise_validation_names_the_parameter(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        FilterNoise(**kwargs)


@pytest.mark.parametrize("kwargs, name", [
    ({"min_speed": 0.0}, "filter.min_speed"),
    ({"gate_threshold": -1.0}, "filter.gate_threshold"),
    ({"initial_std": (0.0, 1.0, 1.0, 1.0)}, "filter.initial_std"),
])
def test_config_validation_names_the_parameter(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        EstimatorConfig(**kwargs)


def test_predict_rejects_non_finite_input() -> None:
    est = RollEstimator(LOADED)
    with pytest.raises(ValueError):
        est.predict(DT, math.nan, 0.0)
    with pytest.raises(ValueError):
        est.predict(0.0, SPEED, 0.0)
