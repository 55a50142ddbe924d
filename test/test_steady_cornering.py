"""Steady cornering on brush tyres: linear limit, saturation, equivalent steer."""

import math

import numpy as np
import pytest

from roll_predictor.model.steady_cornering import cornering_table, equivalent_steer
from roll_predictor.model.vehicle import GRAVITY, PRESETS
from roll_predictor.model.yaw_roll import steady_state


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_small_steer_matches_the_linear_model(name):
    vehicle, speed = PRESETS[name], 20.0
    table = cornering_table(vehicle, speed, mu=50.0)  # friction so high the tyres stay linear
    gain = steady_state(vehicle, speed).lateral_acceleration_gain
    delta = math.radians(1.0)
    assert table.steady_ay(np.array([delta]))[0] == pytest.approx(gain * delta, rel=2e-3)
    assert table.linear_gain == pytest.approx(gain)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_saturation_below_mu_g_and_monotone(name):
    vehicle = PRESETS[name]
    table = cornering_table(vehicle, 25.0, mu=0.9)
    assert table.max_ay <= 0.9 * GRAVITY
    assert np.all(np.diff(table.delta) >= 0.0)
    big = table.steady_ay(np.array([math.radians(60.0)]))[0]
    assert big == pytest.approx(table.max_ay)
    # Saturating tyres need more steer than linear ones for the same a_y.
    assert np.all(table.delta[1:] >= table.ay[1:] / table.linear_gain - 1e-12)


def test_loaded_truck_ends_at_wheel_lift_not_friction():
    table = cornering_table(PRESETS["paper_loaded"], 25.0, mu=0.9)
    assert table.ltr[-1] == pytest.approx(1.0, abs=0.01)
    assert table.max_ay < 0.6 * GRAVITY


def test_equivalent_steer_is_odd_and_smaller():
    table = cornering_table(PRESETS["paper_unloaded"], 25.0, mu=0.9)
    delta = np.radians([-20.0, -5.0, 0.0, 5.0, 20.0])
    eq = equivalent_steer(table, delta)
    np.testing.assert_allclose(eq, -eq[::-1])
    assert np.all(np.abs(eq) <= np.abs(delta) + 1e-12)
    assert abs(eq[-1]) * table.linear_gain == pytest.approx(table.max_ay)
