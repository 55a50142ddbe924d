"""Horizon prediction: projected propagation, LTR, time to rollover, probability, friction."""

import math

import numpy as np
import pytest

from roll_predictor.model.discrete import LowSpeedError
from roll_predictor.model.load_transfer import ltr_output_at
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.model.yaw_roll import steady_state
from roll_predictor.prediction.horizon import (
    PredictionConfig,
    Predictor,
    exceedance_probability,
    first_crossing,
)

LOADED = PRESETS["paper_loaded"]
SPEED = 80 / 3.6
X0 = np.array([0.005, 0.08, 0.02, 0.015])
P0 = np.diag([1e-4, 4e-4, 1e-3, 2e-4]) + 1e-5
X6 = np.r_[X0, -800.0, 300.0]  # with the filter's tyre-force disturbances
P6 = np.diag([1e-4, 4e-4, 1e-3, 2e-4, 1e6, 1e6]) + 1e-5


def _loop(predictor, x, p, speed, inputs):
    """Step-by-step reference: x_k+1 = F x_k + G u_k, P_k+1 = F P_k F' + Q."""
    step = predictor.horizon_model(speed).step
    xs, ps = [np.array(x, dtype=float)], [np.array(p, dtype=float)]
    for u in inputs:
        xs.append(step.F @ xs[-1] + step.G * u)
        ps.append(step.F @ ps[-1] @ step.F.T + step.Q)
    return np.array(xs), np.array(ps)


def _held_inputs(pred):
    """Return the inputs held over each step: the mean of the assumed steer at its ends."""
    return 0.5 * (pred.steer[:-1] + pred.steer[1:])


@pytest.mark.parametrize("steering, disturbance", [
    ("hold", "hold"), ("extrapolate", "hold"), ("hold", "decay"), ("hold", "ignore")])
def test_projected_horizon_equals_loop(steering, disturbance):
    # the linear horizon's machinery (the 'anchored' default shares its spread, not its mean)
    predictor = Predictor(LOADED, PredictionConfig(steering=steering, disturbance=disturbance,
                                                   friction="brush"))
    pred = predictor.predict(X6, P6, SPEED, 0.04, delta_rate=0.1)
    x0, p0 = X6.copy(), P6.copy()
    if disturbance == "ignore":
        x0[4:] = 0.0
        p0[4:, :] = p0[:, 4:] = 0.0
    xs, ps = _loop(predictor, x0, p0, SPEED, _held_inputs(pred))
    out = predictor.horizon_model(SPEED).ltr
    ltr_loop = xs @ out.row + out.feed * pred.steer
    std_loop = np.sqrt([out.variance(pk) for pk in ps])
    np.testing.assert_allclose(pred.ltr_mean, ltr_loop, atol=1e-10)
    np.testing.assert_allclose(pred.ltr_std, std_loop, atol=1e-10)
    np.testing.assert_allclose(pred.roll_mean, xs[:, 3], atol=1e-12)
    np.testing.assert_allclose(pred.roll_std, np.sqrt(ps[:, 3, 3]), rtol=1e-9, atol=1e-12)
    assert pred.ltr_now == pytest.approx(out.value(X6, 0.04))  # disturbances always included
    assert pred.t[0] == 0 and pred.t[-1] == pytest.approx(3.0) and len(pred.t) == 61


def test_extra_bias_states_are_ignored():
    predictor = Predictor(LOADED)
    x7 = np.r_[X6, 0.3, 0.01, 0.02]
    p7 = np.eye(9) * 1e-3
    p7[:6, :6] = P6
    a, b = predictor.predict(x7, p7, SPEED, 0.02), predictor.predict(X6, P6, SPEED, 0.02)
    np.testing.assert_array_equal(a.ltr_mean, b.ltr_mean)


def test_long_horizon_reaches_steady_state():
    predictor = Predictor(LOADED, PredictionConfig(horizon=30.0, step=0.05, friction="none"))
    delta = 0.01
    pred = predictor.predict(np.zeros(4), np.zeros((4, 4)), SPEED, delta)
    model = predictor.horizon_model(SPEED)
    ss = steady_state(LOADED, model.step.speed)
    expected = delta * np.array([ss.sideslip_gain, ss.yaw_rate_gain, 0.0, ss.roll_gain])
    assert pred.roll_mean[-1] == pytest.approx(expected[3], rel=1e-6)
    assert pred.ltr_mean[-1] == pytest.approx(model.ltr.value(np.r_[expected, 0.0, 0.0], delta),
                                              rel=1e-6)
    # The spread converges too (stable model): the last steps barely change.
    assert abs(pred.ltr_std[-1] - pred.ltr_std[-2]) < 1e-9 * pred.ltr_std[-1]
    assert abs(pred.roll_std[-1] - pred.roll_std[-2]) < 1e-9 * pred.roll_std[-1]


def test_time_to_rollover_monotone_in_steer_amplitude():
    predictor = Predictor(LOADED, PredictionConfig(friction="none"))
    ttrs = [predictor.predict(np.zeros(4), P0, SPEED, d).time_to_rollover
            for d in (0.02, 0.06, 0.08, 0.1, 0.12, 0.16, 0.2)]
    assert ttrs[0] is None  # a gentle held steer never reaches LTR 0.9
    crossing = [t for t in ttrs if t is not None]
    assert len(crossing) >= 4
    assert all(a > b for a, b in zip(crossing, crossing[1:]))


def test_none_when_no_crossing_and_zero_when_already_over():
    predictor = Predictor(LOADED)
    calm = predictor.predict(np.zeros(4), P0, SPEED, 0.0)
    assert calm.time_to_rollover is None
    assert calm.ltr_peak == pytest.approx(0.0, abs=1e-12)
    ss = steady_state(LOADED, SPEED)
    delta = 0.1
    x = delta * np.array([ss.sideslip_gain, ss.yaw_rate_gain, 0.0, ss.roll_gain])
    assert ltr_output_at(LOADED, SPEED).value(x, delta) > 0.9
    assert predictor.predict(x, P0, SPEED, delta).time_to_rollover == 0.0


def test_peak_is_signed_and_timed():
    predictor = Predictor(LOADED)
    right = predictor.predict(np.zeros(4), P0, SPEED, -0.03)
    assert right.ltr_peak < 0
    k = int(np.argmax(np.abs(right.ltr_mean)))
    assert right.t_peak == pytest.approx(right.t[k])
    assert abs(right.ltr_peak) == pytest.approx(np.max(np.abs(right.ltr_mean)))


def test_probability_bounds_and_half_at_touching_limit():
    base = Predictor(LOADED).predict(X0, P0, SPEED, 0.03)
    peak = abs(base.ltr_peak)
    touching = Predictor(LOADED, PredictionConfig(ltr_limit=peak)).predict(X0, P0, SPEED, 0.03)
    assert touching.exceedance_probability == pytest.approx(0.5, abs=1e-3)
    assert touching.time_to_rollover is not None
    for limit in (0.1, 0.5, 0.9, 1.5, 2.0):
        pred = Predictor(LOADED, PredictionConfig(ltr_limit=limit)).predict(X0, P0, SPEED, 0.03)
        assert 0.0 <= pred.exceedance_probability <= 1.0
    below = Predictor(LOADED, PredictionConfig(ltr_limit=peak + 0.3))
    assert below.predict(X0, P0, SPEED, 0.03).exceedance_probability < 0.5


def test_probability_grows_with_uncertainty():
    predictor = Predictor(LOADED)
    small = predictor.predict(X0, P0, SPEED, 0.03).exceedance_probability
    large = predictor.predict(X0, 100 * P0, SPEED, 0.03).exceedance_probability
    assert large > small


def test_exceedance_probability_function():
    assert exceedance_probability(np.array([0.9]), np.array([0.1]), 0.9) == pytest.approx(0.5)
    assert exceedance_probability(np.array([-0.9]), np.array([0.1]), 0.9) == pytest.approx(0.5)
    assert exceedance_probability(np.array([0.0]), np.array([0.0]), 0.9) == 0.0
    assert exceedance_probability(np.array([1.0]), np.array([0.0]), 0.9) == 1.0
    # Two-sided: a wide Gaussian at 0 exceeds on both sides.
    p = exceedance_probability(np.array([0.0]), np.array([0.9]), 0.9)
    assert p == pytest.approx(2 * 0.15865525, rel=1e-6)


def test_first_crossing_interpolates():
    t = np.array([0.0, 1.0, 2.0])
    assert first_crossing(t, np.array([0.0, 0.5, 1.0]), 0.75) == pytest.approx(1.5)
    assert first_crossing(t, np.array([0.0, 0.5, 0.6]), 0.75) is None
    assert first_crossing(t, np.array([0.8, 0.5, 0.6]), 0.75) == 0.0


def test_extrapolate_differs_from_hold_in_the_expected_direction():
    hold = Predictor(LOADED, PredictionConfig(steering="hold", friction="none"))
    extra = Predictor(LOADED, PredictionConfig(steering="extrapolate", friction="none",
                                               steer_rate_time_constant=0.3))
    args = (np.zeros(4), P0, SPEED, 0.03)
    h, e = hold.predict(*args, delta_rate=0.1), extra.predict(*args, delta_rate=0.1)
    assert e.ltr_peak > h.ltr_peak > 0  # steering further left: more LTR
    assert e.steer[-1] == pytest.approx(0.03 + 0.1 * 0.3, rel=1e-4)
    np.testing.assert_allclose(h.steer, 0.03)
    unwinding = extra.predict(*args, delta_rate=-0.1)
    assert unwinding.ltr_peak < h.ltr_peak
    # A zero rate makes both assumptions equal.
    np.testing.assert_allclose(extra.predict(*args).ltr_mean, hold.predict(*args).ltr_mean)
    ttr_h = hold.predict(np.zeros(4), P0, SPEED, 0.09, 0.2).time_to_rollover
    ttr_e = extra.predict(np.zeros(4), P0, SPEED, 0.09, 0.2).time_to_rollover
    assert ttr_e < ttr_h


def test_roll_limit_alternative():
    cfg = PredictionConfig(limit="roll", roll_limit=math.radians(3.0), friction="none")
    pred = Predictor(LOADED, cfg).predict(np.zeros(4), P0, SPEED, 0.05)
    assert pred.limit == "roll"
    expected = first_crossing(pred.t, np.abs(pred.roll_mean), math.radians(3.0))
    assert expected is not None and pred.time_to_rollover == pytest.approx(expected)
    tighter = Predictor(LOADED, PredictionConfig(limit="roll", roll_limit=math.radians(2.0)))
    assert tighter.predict(np.zeros(4), P0, SPEED, 0.05).time_to_rollover < expected
    loose = Predictor(LOADED, PredictionConfig(limit="roll", roll_limit=math.radians(30.0)))
    calm = loose.predict(np.zeros(4), P0, SPEED, 0.03)
    assert calm.time_to_rollover is None and calm.exceedance_probability < 1e-6
    assert pred.roll_std[0] == pytest.approx(math.sqrt(P0[3, 3]))


def test_brush_friction_reduces_predicted_peak_and_respects_mu_g():
    vehicle = PRESETS["paper_unloaded"]
    linear = Predictor(vehicle, PredictionConfig(friction="none"))
    brush = Predictor(vehicle, PredictionConfig(friction="brush", mu=0.9))
    speed = 60 / 3.6
    model = brush.horizon_model(speed)
    gain = steady_state(vehicle, model.step.speed).lateral_acceleration_gain
    big = 2.0 * 0.9 * 9.81 / gain  # linear steady state at twice mu g
    lin, sat = (p.predict(np.zeros(4), P0, speed, big) for p in (linear, brush))
    assert abs(sat.ltr_peak) < abs(lin.ltr_peak)
    # The held steer is replaced by one whose linear steady a_y is the saturated one (< mu g).
    assert np.all(np.abs(sat.steer) * gain <= 0.9 * 9.81 + 1e-9)
    # Small steer: brush tyres are nearly linear (within their cubic term).
    small = 0.05 * big
    a = linear.predict(X0, P0, speed, small).ltr_mean
    b = brush.predict(X0, P0, speed, small).ltr_mean
    assert np.max(np.abs(a - b)) < 0.02 * np.max(np.abs(a))


def test_low_speed_raises():
    with pytest.raises(LowSpeedError):
        Predictor(LOADED).predict(X0, P0, 1.0, 0.0)


def test_cache_reuses_speed_bins():
    predictor = Predictor(LOADED)
    m1 = predictor.horizon_model(SPEED)
    assert predictor.horizon_model(SPEED + 0.01) is m1
    assert predictor.horizon_model(SPEED + 1.0) is not m1


@pytest.mark.parametrize("field, value", [
    ("horizon", 0.0), ("horizon", math.nan), ("step", -0.1), ("steering", "linear"),
    ("steer_rate_time_constant", 0.0), ("limit", "phi"), ("ltr_limit", 0.0),
    ("roll_limit", 2.0), ("friction", "fiala"), ("mu", 0.0), ("mu", True),
    ("speed_resolution", 0.0), ("min_speed", 0.1),
])
def test_config_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=f"prediction.{field}"):
        PredictionConfig(**{field: value})


def test_config_step_and_horizon_consistency():
    with pytest.raises(ValueError, match="prediction.step"):
        PredictionConfig(horizon=0.1, step=0.5)
    with pytest.raises(ValueError, match="steps"):
        PredictionConfig(horizon=20.0, step=0.005)
    assert PredictionConfig().n_steps == 60


def test_roll_moment_uncertainty_equals_the_loop_with_extra_noise():
    from roll_predictor.estimation.estimator import roll_forcing, roll_moment_noise_psd
    from roll_predictor.model.discrete import van_loan
    from roll_predictor.model.vehicle import GRAVITY
    from roll_predictor.model.yaw_roll import ay_row
    # the linear horizon's spread, checked on its own mean ('brush')
    predictor, std, delta = Predictor(LOADED, PredictionConfig(friction="brush")), 800.0, 0.04
    pred = predictor.predict(X6, P6, SPEED, delta, moment_std=std)
    xs, _ = _loop(predictor, X6, P6, SPEED, _held_inputs(pred))
    step = predictor.horizon_model(SPEED).step
    g = np.r_[roll_forcing(LOADED, step.speed), 0.0, 0.0]
    unit = van_loan(step.A, np.outer(g, g), step.dt)
    row, feed = ay_row(step.A, step.B, step.speed)
    force = xs @ row + GRAVITY * xs[:, 3] + feed * pred.steer
    psd = roll_moment_noise_psd(LOADED, std, 1.0) * 0.5 * (force[:-1] ** 2 + force[1:] ** 2)
    p, ps = P6.copy(), [P6.copy()]
    for q in psd:
        p = step.F @ p @ step.F.T + step.Q + q * unit
        ps.append(p)
    out = predictor.horizon_model(SPEED).ltr
    np.testing.assert_allclose(pred.ltr_std, np.sqrt([out.variance(pk) for pk in ps]),
                               rtol=1e-9)
    np.testing.assert_allclose(pred.roll_std, np.sqrt([pk[3, 3] for pk in ps]), rtol=1e-9)
