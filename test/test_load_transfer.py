"""Load transfer ratio as a linear output of the 3-DOF model."""

import numpy as np
import pytest

from roll_predictor.model.load_transfer import ltr_output, ltr_output_at, roll_output, static_ltr
from roll_predictor.model.vehicle import GRAVITY, PRESETS
from roll_predictor.model.yaw_roll import (
    continuous_matrices,
    lateral_acceleration_row,
    steady_state,
)

SPEED = 80 / 3.6


@pytest.fixture(params=sorted(PRESETS))
def vehicle(request):
    return PRESETS[request.param]


def test_formula_term_by_term(vehicle):
    """LTR = 2 (K_phi phi + C_phi phi_dot + m_s h_R a_y) / (m g T) with a_y from the model."""
    out = ltr_output_at(vehicle, SPEED)
    x = np.array([0.01, 0.12, -0.03, 0.04])
    delta = 0.05
    row, feed = lateral_acceleration_row(vehicle, SPEED)
    ay = row @ x + feed * delta
    expected = 2 * (vehicle.roll_stiffness * x[3] + vehicle.roll_damping * x[2]
                    + vehicle.sprung_mass * vehicle.roll_center_height * ay) / (
        vehicle.mass * GRAVITY * vehicle.track_width)
    assert out.value(x, delta) == pytest.approx(expected, rel=1e-12)
    a, b = continuous_matrices(vehicle, SPEED)
    same = ltr_output(vehicle, a, b, SPEED)
    np.testing.assert_allclose(same.row, out.row, rtol=1e-14)
    assert same.feed == pytest.approx(out.feed, rel=1e-14)


def test_positive_in_a_left_turn(vehicle):
    ss = steady_state(vehicle, SPEED)
    delta = 0.02  # left
    x = delta * np.array([ss.sideslip_gain, ss.yaw_rate_gain, 0.0, ss.roll_gain])
    assert x[1] > 0 and x[3] > 0
    assert ltr_output_at(vehicle, SPEED).value(x, delta) > 0
    assert ltr_output_at(vehicle, SPEED).value(-x, -delta) < 0


def test_steady_state_matches_static_formula(vehicle):
    ss = steady_state(vehicle, SPEED)
    delta = 0.03
    x = delta * np.array([ss.sideslip_gain, ss.yaw_rate_gain, 0.0, ss.roll_gain])
    ay = delta * ss.lateral_acceleration_gain
    value = ltr_output_at(vehicle, SPEED).value(x, delta)
    assert value == pytest.approx(static_ltr(vehicle, ay, x[3]), rel=1e-9)


def test_static_formula_rigid_limit():
    """Without roll the static LTR is the textbook 2 h a_y / (g T) with h = h_R + h_s."""
    v = PRESETS["paper_loaded"]
    h = v.roll_center_height + v.roll_moment_arm
    assert static_ltr(v, 3.0, 0.0) == pytest.approx(2 * h * 3.0 / (GRAVITY * v.track_width))


def test_variance_and_std(vehicle):
    out = ltr_output_at(vehicle, SPEED)
    rng = np.random.default_rng(1)
    m = rng.normal(size=(4, 4))
    cov = m @ m.T * 1e-4
    assert out.variance(cov) == pytest.approx(out.row @ cov @ out.row, rel=1e-12)
    samples = rng.multivariate_normal(np.zeros(4), cov, size=200000) @ out.row
    assert np.std(samples) == pytest.approx(np.sqrt(out.variance(cov)), rel=0.01)
    value, std = out.value_and_std(np.zeros(4), cov, 0.0)
    assert value == 0.0 and std == pytest.approx(np.sqrt(out.variance(cov)))
    assert out.variance(np.zeros((4, 4))) == 0.0


def test_roll_output():
    out = roll_output()
    assert out.value(np.array([1.0, 2.0, 3.0, 0.07]), 0.5) == pytest.approx(0.07)
