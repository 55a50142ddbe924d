"""Tests of the nonlinear truth plant (roll_predictor.plant).

Signs, linear limit, tyres, wheel lift and rollover, lane change, IMU physics, sensor error
statistics, CSV and seeds.
"""

import math

import numpy as np
import pytest

from roll_predictor.model.vehicle import GRAVITY, PRESETS
from roll_predictor.plant import (
    SCENARIOS,
    Manoeuvre,
    Plant,
    PlantConfig,
    Scenario,
    SensorConfig,
    fiala_force,
    fishhook,
    load_dependent_stiffness,
    random_normal_driving,
    read_csv,
    simulate,
    standstill,
    tyre_force,
    write_csv,
)
from roll_predictor.plant.scenarios import constant

IDEAL = SensorConfig(noise=False)
LOADED = PRESETS['paper_loaded']
UNLOADED = PRESETS['paper_unloaded']


def _linear_steady_state(vehicle, speed, delta):
    from roll_predictor.model.yaw_roll import continuous_matrices
    a, b = continuous_matrices(vehicle, speed)
    return -np.linalg.solve(a, b) * delta


def _open_loop(name, duration, speed, steer, bank=0.0):
    def build(vehicle, seed=0, config=PlantConfig()):
        return Manoeuvre(name, duration, constant(speed), steer, constant(bank))
    return Scenario(name, 'test manoeuvre', build)


@pytest.fixture(scope='module')
def loaded_fishhook():
    return simulate('fishhook', LOADED, seed=3)


@pytest.fixture(scope='module')
def loaded_turn():
    return simulate('steady_turn', LOADED, sensors=IDEAL)


def test_registry_names_and_descriptions():
    assert set(SCENARIOS) == {'lane_change_80', 'lane_change_120', 'steady_turn', 'ramp_steer',
                              'fishhook', 'normal_driving', 'straight', 'banked_straight'}
    for name, sc in SCENARIOS.items():
        assert sc.name == name and sc.description and '\n' not in sc.description


def test_steady_left_turn_signs(loaded_turn):
    tr = loaded_turn.truth
    late = tr['t'] > tr['t'][-1] - 5.0
    for key in ('steer', 'yaw_rate', 'ay', 'roll', 'ltr', 'ltr_front', 'ltr_rear'):
        assert np.all(tr[key][late] > 0.0), key
    assert np.all(tr['fz_fr'][late] > tr['fz_fl'][late])
    assert np.all(tr['fz_rr'][late] > tr['fz_rl'][late])
    assert np.all(loaded_turn.imu['acc_y'][late] > 0.0)
    assert np.all(loaded_turn.imu['gyro_z'][late] > 0.0)
    radius = tr['speed'][late] / tr['yaw_rate'][late]
    assert np.all(np.abs(radius - 70.8) < 2.0)


@pytest.mark.parametrize('vehicle', [UNLOADED, LOADED], ids=['unloaded', 'loaded'])
def test_small_amplitude_matches_linear_model(vehicle):
    speed, delta = 20.0, 0.004
    sc = _open_loop('small', 14.0, speed, lambda t, s, v: delta * min(1.0, t / 2.0))
    res = simulate(sc, vehicle, sensors=IDEAL, config=PlantConfig(mu=50.0))
    tr = res.truth
    beta_l, r_l, _, phi_l = _linear_steady_state(vehicle, speed, delta)
    assert tr['beta'][-1] == pytest.approx(beta_l, rel=0.03)
    assert tr['yaw_rate'][-1] == pytest.approx(r_l, rel=0.03)
    assert tr['roll'][-1] == pytest.approx(phi_l, rel=0.03)
    gradient = vehicle.sprung_mass * vehicle.roll_moment_arm / (
        vehicle.roll_stiffness - vehicle.sprung_mass * GRAVITY * vehicle.roll_moment_arm)
    assert tr['roll'][-1] / tr['ay'][-1] == pytest.approx(gradient, rel=0.03)
    # MODEL.md's LTR formula from the plant's own roll state, and from the linear steady state.
    v = vehicle
    formula = 2.0 * (v.roll_stiffness * tr['roll'] + v.roll_damping * tr['roll_rate']
                     + v.sprung_mass * v.roll_center_height * tr['ay']) / (
        v.mass * GRAVITY * v.track_width)
    moving = tr['t'] > 1.0
    np.testing.assert_allclose(tr['ltr'][moving], formula[moving], rtol=0.03, atol=1e-4)
    ltr_l = 2.0 * (v.roll_stiffness * phi_l + v.sprung_mass * v.roll_center_height * speed
                   * r_l) / (v.mass * GRAVITY * v.track_width)
    assert tr['ltr'][-1] == pytest.approx(ltr_l, rel=0.03)


def test_tyre_saturates_and_scales_with_load():
    k0, fz0, mu = 30000.0, 20000.0, 0.9
    assert load_dependent_stiffness(k0, fz0, fz0) == pytest.approx(k0)
    assert load_dependent_stiffness(k0, 0.0, fz0) == 0.0
    assert load_dependent_stiffness(k0, 2 * fz0, fz0) == pytest.approx(1.6 * k0)
    assert tyre_force(0.001, fz0, k0, fz0, mu) == pytest.approx(-k0 * 0.001, rel=0.01)
    for fz in (5000.0, 20000.0, 40000.0):
        assert tyre_force(1.4, fz, k0, fz0, mu) == pytest.approx(-mu * fz)
        assert tyre_force(-1.4, fz, k0, fz0, mu) == pytest.approx(mu * fz)
        forces = [abs(tyre_force(a, fz, k0, fz0, mu)) for a in np.linspace(0.0, 1.2, 200)]
        assert max(forces) <= mu * fz * (1 + 1e-12)
        assert np.all(np.diff(forces) >= -1e-9)
    # Small-slip force grows with load (degressively) and vanishes at zero load.
    small = [abs(tyre_force(0.01, fz, k0, fz0, mu)) for fz in (10000.0, 20000.0, 40000.0)]
    assert small[0] < small[1] < small[2] < 2.0 * small[1]
    assert fiala_force(0.1, 0.0, k0, mu) == 0.0


def test_loaded_fishhook_lifts_wheels(loaded_fishhook):
    tr = loaded_fishhook.truth
    assert tr['wheel_lift'].any()
    assert np.max(np.abs(tr['ltr'])) > 0.9
    assert not loaded_fishhook.rolled_over
    lifted = tr['wheel_lift']
    assert np.all(np.abs(tr['ltr'][lifted]) > 0.8)


def test_strong_fishhook_rolls_the_loaded_truck_over():
    res = simulate(fishhook(math.radians(16.0)), LOADED, sensors=IDEAL)
    assert res.rolled_over
    assert abs(res.truth['tip_angle'][-1]) > math.radians(25.0)
    assert res.truth['t'][-1] < 8.0


def test_unloaded_fishhook_stays_on_its_wheels():
    res = simulate('fishhook', UNLOADED, sensors=IDEAL)
    assert not res.truth['wheel_lift'].any() and not res.rolled_over
    assert np.max(np.abs(res.truth['ltr'])) < 0.9


def test_normal_driving_far_from_rollover():
    res = simulate('normal_driving', LOADED, seed=5)
    tr = res.truth
    assert not tr['wheel_lift'].any() and not res.rolled_over
    assert np.max(np.abs(tr['ltr'])) < 0.6
    assert np.max(np.abs(tr['ay'])) < 2.0
    assert 40 / 3.6 - 0.1 <= tr['speed'].min() and tr['speed'].max() <= 90 / 3.6 + 0.1
    assert np.ptp(tr['speed']) > 2.0
    assert tr['t'][-1] == pytest.approx(60.0)


def test_lane_change_ends_over_after_50_m():
    res = simulate('lane_change_80', UNLOADED, sensors=IDEAL)
    tr, info = res.truth, res.info
    start = info['start_time'] * info['speed']
    i0 = np.searchsorted(tr['distance'], start)
    i50 = np.searchsorted(tr['distance'], start + 50.0)
    assert tr['y'][i50] - tr['y'][i0] == pytest.approx(3.6, abs=0.05)
    assert tr['y'][-1] == pytest.approx(3.6, abs=0.3)  # the driver holds the new lane
    assert math.radians(5.0) < info['amplitude'] < math.radians(30.0)


def test_imu_at_rest_level_and_banked():
    level = simulate(standstill(0.0), LOADED, sensors=IDEAL)
    assert level.imu['acc_z'][-1] == pytest.approx(GRAVITY, abs=1e-6)
    assert abs(level.imu['acc_y'][-1]) < 1e-6 and abs(level.imu['acc_x'][-1]) < 1e-6
    bank = math.radians(4.0)
    res = simulate(standstill(bank), LOADED, sensors=IDEAL)
    tr, imu = res.truth, res.imu
    v = LOADED
    w = v.sprung_mass * GRAVITY * v.roll_moment_arm
    roll = tr['roll'][-1]
    assert v.roll_stiffness * roll == pytest.approx(w * math.sin(roll + bank), rel=1e-6)
    assert roll > 0.0  # the body leans further downhill (right side down)
    assert imu['acc_y'][-1] == pytest.approx(GRAVITY * math.sin(bank + roll), abs=1e-6)
    assert imu['acc_y'][-1] > GRAVITY * math.sin(bank)
    assert tr['ltr'][-1] > 0.0  # right (downhill) wheels loaded


def test_imu_specific_force_in_a_turn(loaded_turn):
    tr, imu = loaded_turn.truth, loaded_turn.imu
    h = IDEAL.imu_height_above_roll_axis
    expected = (tr['ay'] * np.cos(tr['roll']) - h * tr['roll_accel']
                + GRAVITY * np.sin(tr['roll']))
    np.testing.assert_allclose(imu['acc_y'], expected, atol=0.02)
    np.testing.assert_allclose(imu['gyro_x'], tr['roll_rate'], atol=1e-12)
    np.testing.assert_allclose(imu['gyro_z'], tr['yaw_rate'] * np.cos(tr['roll']), atol=1e-12)


def test_sensor_errors_match_configuration():
    sc = _open_loop('straight20', 20.0, 20.0, lambda t, s, v: 0.0)
    cfg = SensorConfig(gyro_bias_walk=0.0, acc_bias_walk=0.0, acc_y_bias=0.1,
                       gyro_z_bias=0.002, gyro_x_bias=-0.003)
    ideal = simulate(sc, LOADED, seed=11, sensors=IDEAL)
    noisy = simulate(sc, LOADED, seed=11, sensors=cfg)
    n = len(noisy.imu['t'])
    assert n == 2001 and np.all(np.diff(noisy.imu['t']) == pytest.approx(0.01))
    for name, bias, std in (('acc_y', 0.1, 0.05), ('gyro_z', 0.002, 0.002),
                            ('gyro_x', -0.003, 0.002), ('acc_z', 0.0, 0.05)):
        err = noisy.imu[name] - ideal.imu[name]
        assert err.mean() == pytest.approx(bias, abs=4 * std / math.sqrt(n))
        assert err.std() == pytest.approx(std, rel=0.08)
        np.testing.assert_allclose(noisy.biases[name], bias)
    steer_err = noisy.steering['angle'] - ideal.steering['angle']
    assert steer_err.mean() == pytest.approx(0.002, abs=1e-4)
    assert steer_err.std() == pytest.approx(0.0005, rel=0.1)
    assert noisy.steering['t'][0] == pytest.approx(0.004)
    assert np.diff(noisy.steering['t']) == pytest.approx(0.02)
    speed_err = noisy.speed_sensor['speed'] - ideal.speed_sensor['speed']
    assert speed_err.std() == pytest.approx(0.05, rel=0.1)
    # Random-walk drift: increments of the applied bias have the configured spread.
    drift = simulate(sc, LOADED, seed=11, sensors=SensorConfig(acc_bias_walk=0.01))
    steps = np.diff(drift.biases['acc_y'])
    assert steps.std() == pytest.approx(0.01 * math.sqrt(0.01), rel=0.1)


def test_csv_round_trip(loaded_fishhook, tmp_path):
    paths = write_csv(loaded_fishhook, tmp_path / 'run')
    header = paths['truth'].read_text().splitlines()[0].split(',')
    assert header[:22] == ['t', 'beta', 'yaw_rate', 'roll_rate', 'roll', 'roll_accel', 'ay',
                           'speed', 'steer', 'bank', 'x', 'y', 'heading', 'ltr', 'ltr_front',
                           'ltr_rear', 'fz_fl', 'fz_fr', 'fz_rl', 'fz_rr', 'wheel_lift',
                           'tip_angle']
    back = read_csv(tmp_path / 'run')
    for group in ('truth', 'imu', 'steering', 'speed_sensor', 'biases'):
        original = getattr(loaded_fishhook, group)
        assert set(back[group]) == set(original)
        for key, values in original.items():
            if values.dtype == bool:
                np.testing.assert_array_equal(back[group][key], values)
            else:
                np.testing.assert_allclose(back[group][key], values, rtol=1e-10, atol=1e-12)
    assert back['meta']['scenario'] == 'fishhook' and back['meta']['seed'] == 3


def test_seeds_reproducible():
    sc = random_normal_driving(8.0)
    a = simulate(sc, LOADED, seed=1)
    b = simulate(sc, LOADED, seed=1)
    c = simulate(sc, LOADED, seed=2)
    for key in ('steer', 'speed', 'roll'):
        np.testing.assert_array_equal(a.truth[key], b.truth[key])
    np.testing.assert_array_equal(a.imu['acc_y'], b.imu['acc_y'])
    assert not np.allclose(a.truth['steer'], c.truth['steer'])
    assert not np.allclose(a.imu['acc_y'], c.imu['acc_y'])


def test_configs_validated():
    with pytest.raises(ValueError, match='plant.mu'):
        PlantConfig(mu=-1.0)
    with pytest.raises(ValueError, match='plant.front_roll_stiffness_share'):
        PlantConfig(front_roll_stiffness_share=1.5)
    with pytest.raises(ValueError, match='sensors.imu_rate_hz'):
        SensorConfig(imu_rate_hz=0.0)
    with pytest.raises(ValueError, match='sensors.imu_rate_hz'):
        simulate('straight', LOADED, sensors=SensorConfig(imu_rate_hz=30.0))
    with pytest.raises(ValueError, match='unknown'):
        simulate('no_such_scenario', LOADED)
    assert Plant(LOADED).static_roll(0.0) == 0.0
