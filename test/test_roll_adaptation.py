"""Adapting the configured truck's roll parameters online (load_estimation.enabled)."""

import copy
import functools
import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import ESTIMATE_ONLY
from plant_runs import simulation

from roll_predictor.estimation.measurement import ImuMounting
from roll_predictor.learning.adaptation import relative_change
from roll_predictor.learning.roll_adaptation import (
    RollAdaptation,
    make_learner,
    moved,
    roll_gradient,
)
from roll_predictor.learning.settings import LoadEstimationConfig
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import run_core
from roll_predictor.plant import simulate
from roll_predictor.plant.accuracy import rmse_deg
from roll_predictor.plant.mismatch import CAB_CASES, off_nominal
from roll_predictor.plant.scenarios import LOW_SPEED_TIMES, low_speed_turns, random_normal_driving

LOADED, UNLOADED = PRESETS["paper_loaded"], PRESETS["paper_unloaded"]
ON = LoadEstimationConfig(enabled=True)
OFF = LoadEstimationConfig(enabled=False)
SOFT = off_nominal(LOADED, "roll_stiffness", 0.6)  # roll gradient 2.1x the configured one


@functools.lru_cache(maxsize=None)
def _sim(scenario, plant, cab=None):
    return simulate(scenario, plant, seed=0, cab=cab)


def _learn(result, configured, config=ON):
    """Feed the IMU of ``result`` to a learner; return it and its gradient history [rad/(m/s²)].

    The learned vehicle is a function of ``significant_p`` (:meth:`RollAdaptation.vehicle`):
    it is built again (a validated VehicleParams, most of the cost) only when that changes.
    """
    learner = RollAdaptation(config, configured)
    imu = result.imu
    speed = np.interp(imu["t"], result.speed_sensor["t"], result.speed_sensor["speed"])
    history = np.full(imu["t"].size, math.nan)
    used, gradient = None, math.nan
    for i in range(1, imu["t"].size):
        learner.update(imu["t"][i] - imu["t"][i - 1], imu["gyro_x"][i], imu["acc_y"][i],
                       imu["gyro_z"][i], speed[i])
        if used is None or not np.array_equal(learner.significant_p, used):
            used, gradient = learner.significant_p.copy(), roll_gradient(learner.vehicle())
        history[i] = gradient
    return learner, history


@pytest.fixture(scope="module")
def soft_learned():
    """Learn on the soft truck's normal driving with the loaded truck configured (shared).

    Shared by the tests that read it; one that changes it takes a deep copy.
    """
    return _learn(_sim("normal_driving", SOFT), LOADED)


def test_default_is_on_and_disabled_is_no_learner():
    assert LoadEstimationConfig().enabled
    assert make_learner(OFF, LOADED) is None
    assert isinstance(make_learner(ON, LOADED), RollAdaptation)
    with pytest.raises(ValueError, match="roll-rate"):
        make_learner(ON, LOADED, ImuMounting("chassis"))


def test_learns_a_roll_gradient_twice_the_configured_one_within_15_s(soft_learned):
    result = _sim("normal_driving", SOFT)
    learner, history = soft_learned
    truth = roll_gradient(SOFT)
    late = result.imu["t"] >= 15.0
    assert np.all(np.abs(history[late] / truth - 1.0) < 0.05), history[late].min() / truth
    assert learner.log_gradient_std < 0.05  # and knows it
    assert learner.settled
    # the roll-mode frequency sends most of the correction into the stiffness, where it is
    assert abs(learner.roll_stiffness / SOFT.roll_stiffness - 1.0) < 0.2
    assert abs(learner.roll_moment_arm / LOADED.roll_moment_arm - 1.0) < 0.2


def test_absorbs_a_cab_and_frame_gradient_outside_the_presets():
    name, cab = CAB_CASES[-1]  # the softest cab: 1.15 deg/(m/s²) on top of the frame's 1.82
    result = _sim("normal_driving", LOADED, cab)
    truth = result.truth
    body = truth["roll"] + truth["cab_roll"]
    turning = np.abs(truth["ay"]) > 0.5
    effective = float(np.polyfit(truth["ay"][turning], body[turning], 1)[0])
    assert math.degrees(effective) > 1.15 * math.degrees(roll_gradient(LOADED)), name
    learner, history = _learn(result, LOADED)
    assert history[-1] == pytest.approx(effective, rel=0.15)


def test_a_configured_roll_moment_arm_beyond_the_bounds_is_kept_where_the_data_agree():
    # a truck configured with its own h_s above max_roll_moment_arm: the bound must not move
    # the learned h_s away from the configured one before the data say anything
    high = off_nominal(LOADED, "roll_moment_arm", 1.4)  # 1.33 m
    config = replace(ON, max_roll_moment_arm=1.2)
    learner, history = _learn(_sim("normal_driving", high), high, config)
    assert learner.updates > 300
    assert high.roll_moment_arm * math.exp(learner.p[0]) > 1.25  # the posterior's h_s
    assert np.all(np.abs(history[1:] / roll_gradient(high) - 1.0) < 0.03)


def test_nothing_changes_without_excitation():
    result = simulation("long_straight_60", "paper_loaded")
    learner, history = _learn(result, UNLOADED)
    assert learner.updates == 0
    np.testing.assert_array_equal(learner.p, np.zeros(3))
    np.testing.assert_array_equal(learner.P, np.diag(1.0 / learner._prior_info))
    assert np.all(history[1:] == roll_gradient(UNLOADED))


def test_holding_says_why_and_what_driving_would_teach():
    learner = RollAdaptation(ON, LOADED)
    assert learner.holding == "no samples yet"
    for _ in range(400):  # 2 s of a steady straight at speed
        learner.update(0.005, 0.0, 0.0, 0.0, 20.0)
    assert "load_estimation.min_lateral_excitation" in learner.holding
    assert "lane changes" in learner.holding
    learner.update(0.005, 0.0, 0.0, 0.0, 0.5)  # creeping
    assert learner.holding.startswith("speed 0.5 m/s below load_estimation.min_speed")
    learner.update(0.005, 0.0, 0.0, 0.0, 20.0, ltr=0.8)  # near wheel lift
    assert "load_estimation.max_ltr" in learner.holding


def test_restart_keeps_what_was_learned(soft_learned):
    learner = copy.deepcopy(soft_learned[0])
    before, std = roll_gradient(learner.vehicle()), learner.log_gradient_std
    learner.restart()
    assert roll_gradient(learner.vehicle()) == pytest.approx(before, rel=1e-6)
    assert learner.log_gradient_std == pytest.approx(std, rel=1e-6)


def test_configured_vehicle_and_no_uncertainty_feed_until_the_data_reject_it(soft_learned):
    fresh = RollAdaptation(ON, LOADED)
    moment = LOADED.sprung_mass * LOADED.roll_moment_arm
    assert not fresh.rejected and fresh.roll_moment_std == 0.0  # used as configured
    assert fresh.log_gradient_std > 0.5  # the priors: the gradient is a guess
    learned, _ = soft_learned
    assert learned.rejected and 0.0 < learned.roll_moment_std < 0.05 * moment
    assert learned.vehicle().roll_stiffness < 0.8 * LOADED.roll_stiffness  # fed back


def test_pipeline_with_a_soft_guess_ends_near_the_correct_filter():
    result = _sim("normal_driving", SOFT)
    late = lambda run: run["t"] >= 30.0  # noqa: E731
    runs = {name: run_core(result, vehicle, prediction_config=ESTIMATE_ONLY,
                           load_estimation_config=config) for name, vehicle, config in
            (("off", LOADED, OFF), ("on", LOADED, ON), ("correct", SOFT, OFF))}
    rmse = {k: rmse_deg(r["phi"][late(r)], r["truth_roll"][late(r)]) for k, r in runs.items()}
    assert rmse["on"] <= 1.5 * rmse["correct"], rmse
    assert rmse["on"] < 0.5 * rmse["off"], rmse


@pytest.mark.parametrize("preset", ["paper_loaded", "paper_unloaded"])
def test_a_bank_entered_on_a_straight_does_not_reject_the_right_gradient(preset):
    # the bank rolls the body and turns acc_y by g sin(bank) without any lateral acceleration;
    # read as a turn it looks like a suspension that rolls at zero a_y (a soft one)
    vehicle = PRESETS[preset]
    result = simulation("banked_straight", preset)
    learner, history = _learn(result, vehicle)
    assert not learner.rejected
    assert np.all(history[1:] == roll_gradient(vehicle))


def _turn_from_rest():
    """Issue 14's recording in short: cab IMU, one 90 deg left turn at 5 m/s on R 13 m."""
    cab = CAB_CASES[0][1]
    return _sim(low_speed_turns(5.0, 13.0, turns=1), LOADED, cab)


#: When the steering of :func:`_turn_from_rest` starts [s], and when it is fully in [s].
TURN_ONSET = LOW_SPEED_TIMES["rest"] + LOW_SPEED_TIMES["ramp"] + LOW_SPEED_TIMES["straight"]
TURN_IN = TURN_ONSET + LOW_SPEED_TIMES["steer_ramp"]
TOO_STIFF = off_nominal(LOADED, "roll_stiffness", 2.2)  # gradient 0.39 x the frame's alone


def test_learns_from_the_turn_entry_and_rejects_a_wrong_gradient_before_the_turn_is_in():
    # the excitation RMS lags the turn entry; the samples of its window are learned from too
    result = _turn_from_rest()
    learner, history = _learn(result, TOO_STIFF)
    t = result.imu["t"]
    rejected_at = t[np.argmax(history > 2.0 * roll_gradient(TOO_STIFF))]
    assert TURN_ONSET < rejected_at < TURN_IN + 0.5, rejected_at


def test_the_first_turn_of_a_drive_with_a_wrong_gradient_is_estimated_within_a_degree():
    result = _turn_from_rest()
    body = lambda run: np.interp(run["t"], result.truth["t"],  # noqa: E731
                                 result.truth["roll"] + result.truth["cab_roll"])
    rmse = {}
    for name, config in (("off", OFF), ("on", ON)):
        run = run_core(result, TOO_STIFF, prediction_config=ESTIMATE_ONLY,
                       load_estimation_config=config)
        turn = (run["t"] >= TURN_ONSET) & (run["t"] < TURN_ONSET + 10.0) & run["active"]
        rmse[name] = rmse_deg(run["phi"][turn], body(run)[turn])
    assert rmse["on"] < 1.0 and rmse["on"] < 0.4 * rmse["off"], rmse


def _vehicle_changes(result, vehicle, config=ON):
    """Feed a learner; return the times [s] its vehicle changed as :class:`Adaptation` swaps.

    A change counts where a field moved by more than ``min_relative_change`` from the vehicle
    last counted (the feedback's test, without its ``update_period``).
    """
    learner = RollAdaptation(config, vehicle)
    imu = result.imu
    speed = np.interp(imu["t"], result.speed_sensor["t"], result.speed_sensor["speed"])
    fed, used, times = vehicle, learner.significant_p.copy(), []
    for i in range(1, imu["t"].size):
        learner.update(imu["t"][i] - imu["t"][i - 1], imu["gyro_x"][i], imu["acc_y"][i],
                       imu["gyro_z"][i], speed[i])
        if not np.array_equal(learner.significant_p, used):
            used = learner.significant_p.copy()
            if relative_change(fed, learner.vehicle()) > config.min_relative_change:
                fed = learner.vehicle()
                times.append(float(imu["t"][i]))
    return learner, fed, times


@pytest.mark.parametrize("preset", ["paper_loaded", "paper_unloaded"])
def test_a_correctly_configured_truck_keeps_its_vehicle_over_ten_minutes(preset):
    # the learned h_s and K_phi wander along a line of constant gradient (h_s by +-10 %) and the
    # gradient within 1-2 of its standard deviations: the 2 sigma test of every excited sample
    # rejects these drives after some minutes, and the learned vehicle was then fed back
    # (a filter rebuild each time) at every excited sample where it had changed
    vehicle = PRESETS[preset]
    learner, fed, times = _vehicle_changes(_sim(random_normal_driving(600.0, seed=0), vehicle),
                                           vehicle)
    assert learner.updates > 3000  # plenty of excited samples
    assert len(times) <= 4, times  # one or two decisions, each fed and committed
    assert abs(roll_gradient(fed) / roll_gradient(vehicle) - 1.0) < 0.03


def test_a_change_is_fed_again_as_learned_when_the_excitation_episode_ends():
    # the rejection comes at a sample in the first turn; what the whole turn taught is fed
    # once the turn is over, and the hysteresis then holds that, not the rejection's value
    result = _sim("normal_driving", SOFT)
    learner = RollAdaptation(ON, LOADED)
    imu = result.imu
    speed = np.interp(imu["t"], result.speed_sensor["t"], result.speed_sensor["speed"])
    commits, provisional, fed = [], False, None
    for i in range(1, imu["t"].size):
        learner.update(imu["t"][i] - imu["t"][i - 1], imu["gyro_x"][i], imu["acc_y"][i],
                       imu["gyro_z"][i], speed[i])
        if learner.provisional and not provisional:
            fed = learner.significant_p.copy()
        if provisional and not learner.provisional:
            assert not learner.excited
            np.testing.assert_array_equal(learner.significant_p, learner.p)
            commits.append(np.abs(learner.significant_p - fed).max())
        provisional = learner.provisional
    assert learner.rejected and commits
    assert max(commits) > 0.01  # the turn moved the mode after the rejection


#: Posterior standard deviations of the log-multipliers of h_s, K_phi, C_phi in the tests of
#: :func:`moved`, and of the log roll gradient.
COV = np.diag([0.02, 0.03, 0.05]) ** 2
STD = 0.01


def test_the_fed_vehicle_stays_within_hysteresis_standard_deviations():
    fed = np.array([0.1, -0.2, 0.0])
    sigma = np.sqrt(np.diag(COV))
    for axis in range(3):
        offset = np.eye(3)[axis] * sigma
        assert not moved(fed, STD, fed + 3.9 * offset, COV, STD, 4.0)
        assert moved(fed, STD, fed - 4.1 * offset, COV, STD, 4.0)
    assert moved(fed, STD, fed + 1e-9, COV, STD, 0.0)  # 0: every change
    assert moved(fed, math.inf, fed, COV, STD, 4.0)  # nothing fed yet
    assert moved(fed, STD, fed, COV / 4.0, 0.5 * STD, 4.0)  # the gradient known twice as well
    assert not moved(fed, STD, fed, COV / 3.0, 0.58 * STD, 4.0)


def _fed_sequence(means, covs, stds, hysteresis=4.0):
    """Apply :func:`moved` along a posterior sequence; return the fed means and changes."""
    fed, fed_std, out, changes = np.zeros(3), math.inf, [], 0
    for p, cov, std in zip(means, covs, stds):
        if moved(fed, fed_std, p, cov, std, hysteresis):
            fed, fed_std, changes = p, std, changes + 1
        out.append(fed)
    return np.array(out), changes


def test_a_stationary_posterior_is_fed_back_rarely():
    # forgetting: the posterior mean is an exponentially weighted mean of noisy samples, its
    # covariance stationary; it wanders by about its own standard deviation
    rng = np.random.default_rng(0)
    window, n = 1200, 18000  # 120 s of forgetting, 30 minutes of 0.1 s samples
    keep = math.exp(-1.0 / window)
    sample_cov = COV * (1.0 - keep ** 2) / (1.0 - keep) ** 2  # stationary mean: COV
    draws = rng.multivariate_normal(np.zeros(3), sample_cov, size=n)
    means, mean = [], np.zeros(3)
    for draw in draws:
        mean = keep * mean + (1.0 - keep) * draw
        means.append(mean.copy())
    _, every = _fed_sequence(means, [COV] * n, [STD] * n, hysteresis=0.0)
    fed, changes = _fed_sequence(means, [COV] * n, [STD] * n)
    assert every == n and changes <= 1 + 2  # the first feed and at most 2 changes
    move = fed - np.array(means)
    assert np.all(np.einsum("ij,jk,ik->i", move, np.linalg.inv(COV), move) <= 16.0 + 1e-9)


def test_a_learning_posterior_is_followed_to_within_two_of_its_standard_deviations():
    # no forgetting: the mean of the first n samples of a wrongly configured truck
    rng = np.random.default_rng(1)
    truth, n = np.array([0.05, -0.5, 0.2]), 6000
    draws = truth + rng.multivariate_normal(np.zeros(3), COV * 100.0, size=n)
    counts = np.arange(1, n + 1)[:, None]
    means = np.cumsum(draws, axis=0) / counts
    covs = [COV * 100.0 / k for k in range(1, n + 1)]
    stds = [STD * 10.0 / math.sqrt(k) for k in range(1, n + 1)]
    fed, changes = _fed_sequence(means, covs, stds)
    assert changes <= 2 * math.log2(math.sqrt(n)) + 2  # about one per halving of the std
    error = (fed[-1] - truth) / np.sqrt(np.diag(covs[-1]))
    assert np.all(np.abs(error) < 4.0), error
