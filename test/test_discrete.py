"""Exact ZOH and Van Loan discretisation, and the (speed, dt) model cache."""

import math

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm

from roll_predictor.model.discrete import (
    DiscreteModelCache,
    LowSpeedError,
    discretize,
    van_loan,
    zoh,
)
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.model.yaw_roll import continuous_matrices

LOADED = PRESETS['paper_loaded']
A, B = continuous_matrices(LOADED, 25.0)
QC = np.diag([1e-4, 4e-4, 1e-2, 1e-6])
QC[0, 1] = QC[1, 0] = 5e-5  # a correlated term, so the test sees the full matrix


def rk4(a, b, x0, u, dt, steps):
    """Classic RK4 of x' = A x + B u with constant u over ``steps`` substeps of ``dt / steps``."""
    h = dt / steps
    x = np.array(x0, dtype=float)

    def f(y):
        return a @ y + b * u

    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize('dt', [0.01, 0.1, 0.5])
def test_zoh_matches_fine_rk4(dt):
    f, g = zoh(A, B, dt)
    x0 = np.array([0.01, -0.05, 0.2, 0.03])
    for u in (0.0, 0.1):
        exact = f @ x0 + g * u
        np.testing.assert_allclose(exact, rk4(A, B, x0, u, dt, 2000), rtol=0, atol=1e-8)
    # G alone is the response from rest to a unit held input
    np.testing.assert_allclose(g, rk4(A, B, np.zeros(4), 1.0, dt, 2000), atol=1e-8)


@pytest.mark.parametrize('dt', [0.01, 0.2])
def test_van_loan_matches_quadrature(dt):
    def integrand(s):
        e = expm(A * s)
        return e @ QC @ e.T

    reference, _ = quad_vec(integrand, 0.0, dt, epsabs=1e-14, epsrel=1e-11)
    q = van_loan(A, QC, dt)
    np.testing.assert_allclose(q, reference, rtol=1e-8, atol=1e-14)
    np.testing.assert_array_equal(q, q.T)
    assert np.all(np.linalg.eigvalsh(q) > 0.0)


def test_small_dt_limits():
    dt = 1e-6
    model = discretize(A, B, QC, dt, speed=25.0)
    np.testing.assert_allclose(model.F, np.eye(4) + A * dt, rtol=0, atol=1e-10)
    np.testing.assert_allclose(model.G, B * dt, rtol=1e-5, atol=10 * dt**2)  # O(dt^2) terms
    second_order = np.abs(A).max() * np.abs(QC).max() * dt**2
    np.testing.assert_allclose(model.Q, QC * dt, rtol=1e-5, atol=second_order)
    # and the next term of the series: Q = Qc dt + (A Qc + Qc A') dt^2 / 2 + O(dt^3)
    np.testing.assert_allclose(model.Q, QC * dt + (A @ QC + QC @ A.T) * dt**2 / 2,
                               rtol=1e-6, atol=1e-3 * second_order)
    assert model.speed == 25.0 and model.dt == dt
    assert model.A is A and model.B is B


def _continuous(calls):
    def model(speed):
        calls.append(speed)
        a, b = continuous_matrices(LOADED, speed)
        return a, b, QC

    return model


def test_cache_repeated_key_costs_no_exponential():
    calls = []
    cache = DiscreteModelCache(_continuous(calls), speed_resolution=0.05)
    first = cache.get(20.01, 0.01)
    assert cache.misses == 1 and len(cache) == 1
    again = cache.get(20.01, 0.01)
    same_bin = cache.get(20.04, 0.01 + 2e-6)  # same speed bin, dt within resolution
    assert again is first and same_bin is first
    assert cache.misses == 1 and calls == [pytest.approx(20.025)]
    cache.get(20.01, 0.02)  # a new dt is a new entry
    cache.get(20.06, 0.01)  # a new speed bin too
    assert cache.misses == 3 and len(cache) == 3


def test_cache_bin_centre_determinism():
    a_cache = DiscreteModelCache(_continuous([]), speed_resolution=0.5)
    b_cache = DiscreteModelCache(_continuous([]), speed_resolution=0.5)
    a = a_cache.get(20.01, 0.01)  # first sample low in the bin ...
    b = b_cache.get(20.49, 0.01)  # ... or high: the same model, evaluated at the centre
    assert a.speed == b.speed == pytest.approx(20.25)
    np.testing.assert_array_equal(a.F, b.F)
    ref, _ = zoh(*continuous_matrices(LOADED, 20.25), 0.01)
    np.testing.assert_allclose(a.F, ref, rtol=1e-12)


def test_cache_is_lru_bounded():
    cache = DiscreteModelCache(_continuous([]), speed_resolution=1.0, max_entries=3)
    for speed in (10.0, 11.0, 12.0):
        cache.get(speed, 0.01)
    cache.get(10.0, 0.01)  # touch 10: 11 is now the least recently used
    cache.get(13.0, 0.01)
    assert len(cache) == 3 and cache.misses == 4
    cache.get(10.0, 0.01)
    assert cache.misses == 4  # still cached
    cache.get(11.0, 0.01)
    assert cache.misses == 5  # was evicted
    cache.clear()
    assert len(cache) == 0


@pytest.mark.parametrize('speed', [2.99, 0.0, -5.0, math.nan])
def test_low_speed_error(speed):
    cache = DiscreteModelCache(_continuous([]), min_speed=3.0)
    with pytest.raises(LowSpeedError, match='below the model'):
        cache.get(speed, 0.01)
    assert cache.misses == 0


@pytest.mark.parametrize('dt', [0.0, -0.01, math.nan, math.inf])
def test_bad_dt(dt):
    cache = DiscreteModelCache(_continuous([]))
    with pytest.raises(ValueError, match='dt = .* must be finite and > 0'):
        cache.get(20.0, dt)


def test_low_speed_error_is_a_value_error():
    assert issubclass(LowSpeedError, ValueError)


@pytest.mark.parametrize('kwargs', [{'min_speed': 0.0}, {'speed_resolution': math.nan},
                                    {'dt_resolution': -1.0}, {'max_entries': 0}])
def test_cache_rejects_bad_settings(kwargs):
    with pytest.raises(ValueError):
        DiscreteModelCache(_continuous([]), **kwargs)
