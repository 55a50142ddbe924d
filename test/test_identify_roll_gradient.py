"""identify: the roll gradient from quasi-steady low-speed turns (no tyre model, any speed)."""

import math

import numpy as np
import pytest

from roll_predictor.identify import IdentifyConfig, identify
from roll_predictor.learning.roll_adaptation import roll_gradient
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.plant import simulate
from roll_predictor.plant.scenarios import Knots, Manoeuvre, Scenario, constant

LOADED = PRESETS["paper_loaded"]


def low_speed_turns() -> Scenario:
    """Standstill, three tight left turns (R ~8-15 m) at 3.5-5.5 m/s, standstill (40 s)."""
    d = math.radians
    speeds = ([0, 0, 0, 2] + [4.5] * 12 + [5.5] * 10 + [3.5] * 10 + [2, 0, 0, 0])
    steer = ([0] * 6 + [d(9)] + [d(18)] * 6 + [d(9), 0, 0, 0, d(7)] + [d(14)] * 6
             + [d(7), 0, 0, d(13)] + [d(26)] * 6 + [d(13)] + [0] * 5)
    speed, angle = Knots(1.0, speeds), Knots(1.0, steer)

    def build(vehicle, seed=0, config=None):
        return Manoeuvre("low_speed_turns", len(speeds) - 1.0, speed,
                         lambda t, state, v: angle(t)[0], constant(0.0))

    return Scenario("low_speed_turns", "three tight left turns at 3.5-5.5 m/s", build)


@pytest.fixture(scope="module")
def turns():
    return simulate(low_speed_turns(), LOADED, seed=0)


def test_low_speed_turns_fit_the_roll_gradient_into_roll_stiffness(turns):
    base = LOADED.with_values(roll_stiffness=0.6 * LOADED.roll_stiffness)  # guessed 40 % soft
    result = identify([turns], base)
    fit = result.roll_gradient
    assert fit.identifiable, fit.reason
    truth = roll_gradient(LOADED)
    assert fit.value == pytest.approx(truth, rel=0.05)
    assert fit.gyro_value == pytest.approx(truth, rel=0.05)
    assert fit.speeds[1] < 6.0  # nothing above walking-to-parking speeds was used
    est = result.estimate("roll_stiffness")
    assert est.identifiable and est.lower < est.value < est.upper
    assert est.value == pytest.approx(LOADED.roll_stiffness, rel=0.05)
    assert roll_gradient(result.vehicle) == pytest.approx(fit.value, rel=1e-9)
    # what it could not fit is said, with the reason
    for name in ("front_cornering_stiffness", "rear_cornering_stiffness", "roll_damping"):
        assert not result.estimate(name).identifiable
        assert ">= 8 m/s" in result.estimate(name).reason
    table = result.format_table()
    assert "roll gradient from quasi-steady turns" in table and "set roll_stiffness" in table


def test_roll_moment_arm_takes_the_gradient_when_roll_stiffness_is_known(turns):
    base = LOADED.with_values(roll_moment_arm=0.7 * LOADED.roll_moment_arm)
    config = IdentifyConfig(fit=("roll_moment_arm", "roll_damping"))
    result = identify([turns], base, config)
    assert result.roll_gradient.applied_to == "roll_moment_arm"
    assert result.vehicle.roll_moment_arm == pytest.approx(LOADED.roll_moment_arm, rel=0.05)


def test_straight_driving_fits_no_gradient_and_says_why():
    run = simulate("straight", LOADED, seed=0)
    result = identify([run], LOADED)
    assert not result.roll_gradient.identifiable
    assert "too little quasi-steady turning" in result.roll_gradient.reason
    assert result.vehicle.roll_stiffness == LOADED.roll_stiffness
    assert "not fitted" in result.format_table()


def test_a_constant_accelerometer_offset_does_not_bias_the_gradient(turns):
    # the per-recording offset absorbs a constant accelerometer error (here 0.1 m/s² already)
    shifted = dict(turns.imu)
    shifted["acc_y"] = shifted["acc_y"] + 0.4
    run = type(turns)(**{**turns.__dict__, "imu": shifted})
    fit = identify([run], LOADED).roll_gradient
    assert fit.value == pytest.approx(roll_gradient(LOADED), rel=0.05)
    assert np.isfinite(fit.std)


def test_a_bank_that_changes_from_turn_to_turn_widens_the_interval_to_the_truth(turns):
    # +-1.5 deg of bank that steps between the turns (as on ground that is nowhere level): one
    # offset per recording cannot follow it, the spread between the turns shows it
    t = turns.imu["t"]
    bank = np.radians(np.select([t < 18.0, t < 30.0], [-1.5, 1.5], -0.5))
    shifted = dict(turns.imu)
    shifted["acc_y"] = shifted["acc_y"] + 9.80665 * np.sin(bank)
    run = type(turns)(**{**turns.__dict__, "imu": shifted})
    fit = identify([run], LOADED).roll_gradient
    assert fit.turns == 3
    truth = roll_gradient(LOADED)
    level = identify([turns], LOADED).roll_gradient
    assert fit.std > 3.0 * level.std
    assert abs(fit.value - truth) < 1.96 * fit.std
    assert not fit.identifiable and "more turns like these" in fit.reason


def test_a_configured_cab_is_taken_off_the_gradient_the_turns_give(turns):
    from roll_predictor.estimation.measurement import ImuMounting

    cab = ImuMounting(cab_roll_gradient=math.radians(0.5))
    base = LOADED.with_values(roll_stiffness=0.6 * LOADED.roll_stiffness)
    result = identify([turns], base, IdentifyConfig(mounting=cab))
    fit = result.roll_gradient
    assert fit.applied_to == "roll_stiffness"
    assert roll_gradient(result.vehicle) == pytest.approx(cab.frame_gradient(fit.value),
                                                          rel=1e-9)
    assert roll_gradient(cab.roll_model(result.vehicle)) == pytest.approx(fit.value, rel=1e-9)
