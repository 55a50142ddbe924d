"""Faults that must not poison the filter (issue 15), on the core pipeline.

Plausibility ranges, the divergence guard, NaN in unused IMU axes, future IMU stamps, the
min_speed rule, the one backward_jump, filter.rate averaging and missing-sample counting.
Every fault class of :data:`roll_predictor.faults.FAULTS` is injected into a simulated drive of
the nonlinear plant and the recovery measured against the clean run and the plant's truth.
"""

import copy
import math
from functools import lru_cache

import numpy as np
import pytest
from plant_runs import simulation

from roll_predictor import params
from roll_predictor.estimation.estimator import BIAS_AY, EstimatorConfig
from roll_predictor.inputs import AUTO_RATE, InputConfig
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import events, feed
from roll_predictor.pipeline import STANDSTILL, RollPipeline
from roll_predictor.plant import faults, simulate
from roll_predictor.plant.scenarios import KMH, quasi_steady_turn
from roll_predictor.plant.sensors import SensorConfig
from roll_predictor.prediction.horizon import PredictionConfig, Predictor
from roll_predictor.prediction.warning import UNAVAILABLE

LOADED = PRESETS["paper_loaded"]
START = 12.0  # s, fault start in normal_driving, of which the first END seconds are used
END = 20.0


def _sim(scenario="normal_driving", imu_rate=100.0):
    return simulation(scenario, "paper_loaded", sensors=SensorConfig(imu_rate_hz=imu_rate))


def _run(samples, inputs=InputConfig()):
    pipeline = RollPipeline(LOADED, inputs=inputs)
    steps = [s for t, n, v in samples if (s := feed(pipeline, t, n, v)) is not None]
    return steps, pipeline


def _events(scenario="normal_driving", imu_rate=100.0):
    end = END if scenario == "normal_driving" else math.inf
    return [e for e in events(_sim(scenario, imu_rate)) if e[0] < end]


@lru_cache(maxsize=None)
def _clean(scenario="normal_driving"):
    return _run(_events(scenario))[0]


@lru_cache(maxsize=None)
def _clean_until(scenario, start):
    """Run the clean run up to ``start`` [s]: its steps before it and its pipeline then."""
    pipeline = RollPipeline(LOADED)
    steps = [s for t, n, v in _events(scenario) if t < start
             if (s := feed(pipeline, t, n, v)) is not None]
    return steps, pipeline


def _faulted(fault, start, scenario="normal_driving"):
    """Run with ``fault`` from ``start`` [s] on; return its steps and pipeline.

    Before ``start`` the run is the clean one (:func:`faults.inject` changes nothing earlier):
    it goes on from a copy of the clean pipeline at ``start``.
    """
    before, pipeline = _clean_until(scenario, start)
    pipeline = copy.deepcopy(pipeline)
    after = [s for t, n, v in faults.inject(_events(scenario), fault, start) if t >= start
             if (s := feed(pipeline, t, n, v)) is not None]
    return before + after, pipeline


@pytest.mark.parametrize("fault", faults.FAULTS, ids=lambda f: f.name)
def test_every_fault_class_recovers_within_2_s(fault):
    sim = _sim()
    steps, pipeline = _faulted(fault, START)
    result = faults.recovery(_clean(), steps, START, START + fault.duration, sim.truth)
    assert result.recovery_time <= 2.0, result
    assert all(np.isfinite(s.state).all() and abs(s.ltr) < 2.0 for s in steps if s.active)
    if "in range" not in fault.name:  # the plausibility ranges catch it: no false warning
        assert result.false_warning_steps == 0, result
    if fault.input == "imu" and "in range" not in fault.name:
        assert result.outputs_lost == 0, result  # the other channels carry on


@pytest.mark.parametrize("fault", faults.FAULTS, ids=lambda f: f.name)
def test_faults_in_a_fishhook_recover_within_2_s(fault):
    sim = _sim("fishhook")
    steps, _ = _faulted(fault, 3.0, "fishhook")
    result = faults.recovery(_clean("fishhook"), steps, 3.0, 3.0 + fault.duration, sim.truth)
    assert result.recovery_time <= 2.0, result


def test_a_steering_outage_in_a_fishhook_is_ridden_out():
    """Steering rejected for 2 s mid-manoeuvre: the filter follows the IMU meanwhile.

    The estimate is not published while the steering is stale, and the first one after is
    where the truck is (a restart from straight ahead is degrees off at this roll).
    """
    fault = next(f for f in faults.FAULTS if f.name == "steering ±3 rad, 2 s")
    sim = _sim("fishhook")
    steps, pipeline = _faulted(fault, 3.0, "fishhook")
    stale = [s for s in steps if 3.5 < s.t <= 5.0]
    assert stale and not any(s.active for s in stale)
    assert pipeline.inputs.health["steering"].dropped["out-of-range"] == 100
    back = next(s for s in steps if s.t > 5.0 and s.active)
    assert back.t < 5.03
    true_roll = np.interp(back.t, sim.truth["t"], sim.truth["roll"])
    assert abs(true_roll) > math.radians(3.0)  # mid-manoeuvre
    assert abs(back.state[3] - true_roll) < math.radians(0.5)


def test_one_absurd_steering_sample_has_no_effect():
    fault = faults.FAULTS[0]
    assert fault.value == 1e12 and fault.duration == 0.0
    steps, pipeline = _faulted(fault, START)
    # The previous sample held 20 ms longer, as a steering outage (its error unknown for 20 ms:
    # 1.6e-3 rad of side slip at most, docs/faults.md):
    for a, b in zip(steps, _clean(), strict=True):
        np.testing.assert_allclose(a.state, b.state, atol=3e-3)
        assert a.warning_level == b.warning_level
    health = pipeline.inputs.health["steering"]
    assert health.dropped == {"out-of-range": 1}
    assert "road-wheel angle 1e+12 rad outside ±1 rad" in health.last_drop


def test_out_of_range_values_are_dropped_and_named():
    p = RollPipeline(LOADED)
    assert p.on_steering(0.0, 0.1) and not p.on_steering(0.02, -3.0)
    assert not p.on_steering(0.04, 0.6)  # 0.5 rad in 40 ms: faster than 3 rad/s
    assert p.on_steering(0.5, 0.6)  # the allowance grows with the time since
    assert not p.on_speed(0.0, 80.0) and p.on_speed(0.5, 20.0)
    assert "speed 80 m/s outside ±50 m/s" == p.inputs.health["speed"].last_drop
    p.on_imu(0.51, (0.0, 0.0, 10.0), (0.0, 100.0, 9.81))
    assert p.inputs.health["imu"].dropped == {"out-of-range yaw_rate": 1,
                                       "out-of-range lateral_accel": 1}
    step = p.on_imu(0.52, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert step.active and {"yaw_rate", "lateral_accel", "roll_rate"} == set(step.accepted)
    # The ranges are parameters.
    inputs = params.configs_from_parameters({"plausibility.max_yaw_rate": 20.0}).inputs
    assert inputs.plausibility.max_yaw_rate == 20.0
    with pytest.raises(ValueError, match="plausibility.max_speed"):
        params.configs_from_parameters({"plausibility.max_speed": 0.0})


def test_nan_in_an_unused_axis_keeps_the_used_channels():
    fault = next(f for f in faults.FAULTS if f.name.startswith("NaN"))
    steps, pipeline = _faulted(fault, START)
    # The copied pipeline goes on with the same channels; acc x only feeds the IMU pitch's
    # low-pass (held through the fault), so the roll gyro's pitch correction hardly differs.
    for a, b in zip(steps, _clean(), strict=True):
        np.testing.assert_allclose(a.state, b.state, rtol=0.0, atol=1e-4)
    assert not pipeline.inputs.health["imu"].dropped
    # A rotated IMU mixes x into y: then (only) the lateral channel is spoilt.
    p = RollPipeline(LOADED, inputs=InputConfig(imu_rotation=(0.0, 0.0, 0.1)))
    p.on_steering(0.0, 0.0)
    p.on_speed(0.0, 20.0)
    p.on_imu(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    step = p.on_imu(0.01, (0.0, 0.0, 0.0), (math.nan, 0.0, 9.81))
    assert step.active and set(step.accepted) == {"yaw_rate", "roll_rate"}
    assert p.inputs.health["imu"].last_drop == "lateral_accel not finite"


def _straight(p, t0, n, dt=0.01, acc_y=0.0, **imu):
    steps = []
    for i in range(n):
        t = t0 + i * dt
        p.on_steering(t, 0.0)
        p.on_speed(t, 20.0)
        steps.append(p.on_imu(t, (0.0, 0.0, 0.0), (0.0, acc_y, 9.81), **imu))
    return steps


def test_divergence_restarts_and_is_named():
    p = RollPipeline(LOADED)
    _straight(p, 0.0, 100)
    p.estimator.x[3] = math.nan  # a corrupted state
    step = _straight(p, 1.0, 1)[0]
    assert not step.active and p.resets["divergence (state)"] == 1
    assert "nan outside" in p.last_reset and "divergence" in p.inactive_reason
    assert all(s.active for s in _straight(p, 1.01, 20))
    assert abs(p.estimator.x[3]) < 1e-3

    def singular(*args, **kwargs):
        raise np.linalg.LinAlgError("Singular matrix")
    p.estimator.update = singular
    assert not _straight(p, 1.21, 1)[0].active
    del p.estimator.update
    assert p.resets["divergence (linear algebra)"] == 1 and "Singular" in p.last_reset
    assert all(s.active for s in _straight(p, 1.22, 5))


def test_a_persistent_accelerometer_step_is_followed_not_rejected_for_ever():
    """A 5 m/s² step of the accelerometer, rejected at first, is followed within 15 s.

    Its re-admissions are dropped as inconsistent until the bias is forgotten and relearnt.
    """
    p = RollPipeline(LOADED)
    _straight(p, 0.0, 1000)
    steps = _straight(p, 10.0, 1500, acc_y=5.0)
    assert "lateral_accel" in steps[0].rejected
    assert p.inputs.health["imu"].dropped["inconsistent channel"] >= 1
    assert sum(not s.active for s in steps) <= 3
    # (held for 15 s the step drives the road bank to its range: one more restart near the end)
    assert all(s.active and "lateral_accel" in s.accepted for s in steps[-50:])
    assert p.estimator.x[BIAS_AY] > 0.5


def test_future_imu_stamps_are_named_as_the_cause():
    p = RollPipeline(LOADED)
    for i in range(50):
        now = i * 0.01
        p.on_steering(now, 0.0)
        p.on_speed(now, 20.0)
        step = p.on_imu(now + 3600.0, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81), received=now)
    assert not step.active
    assert p.inactive_reason.startswith("IMU stamps 3.6e+03 s ahead of the clock")


def test_prediction_min_speed_must_not_exceed_filter_min_speed():
    with pytest.raises(ValueError, match=r"prediction.min_speed = 4.0 m/s must not exceed "
                                         r"filter.min_speed = 3.0 m/s"):
        params.configs_from_parameters({"prediction.min_speed": 4.0})
    params.configs_from_parameters({"prediction.min_speed": 4.0, "filter.min_speed": 4.0})
    with pytest.raises(ValueError, match="prediction.min_speed"):
        RollPipeline(LOADED, prediction=PredictionConfig(min_speed=4.0))
    p = RollPipeline(LOADED)
    with pytest.raises(ValueError, match="prediction.min_speed"):
        p.configure(estimator=EstimatorConfig(min_speed=2.0),
                    prediction=PredictionConfig(min_speed=2.5))
    # Should a predictor be invalid where the filter is active, the step goes on without.
    p.predictor = Predictor(LOADED, PredictionConfig(min_speed=25.0))
    steps = _straight(p, 0.0, 20)
    assert steps[-1].active and steps[-1].prediction is None and steps[-1].warning_level == 0


def test_one_backward_jump_parameter_acts_on_inputs_and_warnings():
    p = params.configs_from_parameters({"backward_jump": 5.0}).pipeline()
    assert p.inputs.config.backward_jump == 5.0 and p.warning.backward_jump == 5.0
    _straight(p, 100.0, 10)
    assert p.on_imu(97.0, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)) is None  # 3 s back: out of order
    assert p.inputs.health["imu"].dropped["out-of-order"] == 1 and not p.resets
    p.on_imu(90.0, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert p.resets["time jump backwards"] == 1
    assert params.unknown_parameters({"warning.backward_jump": 1.0}) == ["warning.backward_jump"]


def test_missing_imu_samples_are_counted_from_the_stamps():
    p = RollPipeline(LOADED)
    kept = [i for i in range(1000) if i % 10 != 3]  # every tenth sample lost
    for i in kept:
        t = i * 0.001 + 1e-5 * math.sin(i)  # 1 kHz with 10 us jitter
        p.on_imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    health = p.inputs.health["imu"]
    assert health.missing == 100 - (kept[0] > 3)  # the first loss is before the period is known
    assert health.period == pytest.approx(0.001, rel=0.01)
    for i in range(1, 101):  # the IMU goes on at 100 Hz: a lower rate, not lost samples
        p.on_imu(1.0 + 0.01 * i, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert health.missing == 100 - (kept[0] > 3)
    assert health.period == pytest.approx(0.01, rel=0.01)


def test_an_imu_outage_beyond_max_gap_is_a_gap_reset_not_missing_samples():
    """A pause of the stream longer than ``max_gap`` is a gap reset, not missing samples.

    The filter re-initialises (reset "gap"); the 2000 samples a 1 kHz IMU would have sent in
    the pause are not counted as missing, a sample lost after it is.
    """
    p = RollPipeline(LOADED)
    for t in (0.001 * i for i in range(500)):
        p.on_imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    for t in (2.5 + 0.001 * i for i in range(500)):  # a 2 s pause (max_gap 0.5 s)
        p.on_imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    health = p.inputs.health["imu"]
    assert p.resets["gap"] == 1
    assert health.missing == 0
    assert health.period == pytest.approx(0.001, rel=0.01)
    p.on_imu(2.5 + 0.001 * 501, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))  # one sample lost: counted
    p.on_imu(2.5 + 0.001 * 502, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert health.missing == 1


def test_filter_rate_averages_a_fast_imu():
    """500 Hz (the plant's 2 ms step allows no 1 kHz) averaged to 100 Hz filter steps.

    With ``filter.rate`` 0 the pipeline averages it to AUTO_RATE (200 Hz) by itself.
    """
    sim = _sim("lane_change_80", imu_rate=500.0)
    per_sample, _ = _run(_events("lane_change_80", 500.0), InputConfig(filter_rate=500.0))
    averaged, pipeline = _run(_events("lane_change_80", 500.0), InputConfig(filter_rate=100.0))
    assert len(averaged) == pytest.approx(len(per_sample) / 5, rel=0.02)
    automatic, auto = _run(_events("lane_change_80", 500.0))  # filter.rate 0: at most AUTO_RATE
    assert auto.inputs.step_rate == AUTO_RATE == 200.0
    assert len(automatic) == pytest.approx(len(per_sample) / 2.5, rel=0.02)
    assert np.diff([s.t for s in averaged[5:]]).max() == pytest.approx(0.01, abs=1e-6)

    def roll_rmse(steps):
        act = [s for s in steps if s.active]
        t = np.array([s.t for s in act])
        truth = np.interp(t, sim.truth["t"], sim.truth["roll"])
        return math.degrees(math.sqrt(np.mean((np.array([s.state[3] for s in act]) - truth)
                                              ** 2)))
    assert roll_rmse(averaged) <= 1.2 * roll_rmse(per_sample) + 0.05
    assert roll_rmse(automatic) <= 1.2 * roll_rmse(per_sample) + 0.05
    assert pipeline.inputs.health["imu"].received == len(sim.imu["t"])


def test_a_warning_level_counts_as_recovered_only_near_the_clean_runs_level():
    """A level change shifted by <= LEVEL_TIME_TOLERANCE is timing; a longer one deviates."""
    from types import SimpleNamespace as Step
    dt = 0.01
    t = np.arange(0.0, 6.0, dt)
    truth = {"t": t, "roll": np.zeros_like(t), "ltr": np.zeros_like(t)}
    state = np.zeros(4)

    def run(critical_until):
        return [Step(t=float(s), active=True, state=state, ltr=0.0,
                     warning_level=2 if s < critical_until else 0) for s in t]

    clean = run(4.00)
    shifted = faults.recovery(clean, run(4.00 - 2 * dt), 1.0, 2.0, truth)
    assert shifted.recovery_time == 0.0
    late = faults.recovery(clean, run(4.00 + 0.2), 1.0, 2.0, truth)
    assert late.recovery_time == pytest.approx(4.2 - dt - 2.0)


@lru_cache(maxsize=None)
def _restart_drive(drive):
    """Events of a steady turn (40 km/h on 70.8 m, 3.2 deg of roll) or of a straight, 0-30 s."""
    scenario = (quasi_steady_turn(70.8, 40 * KMH, 40 * KMH, ramp_time=1.0, settle=25.0, hold=1.0,
                                  name="steady_turn_30s") if drive == "turn" else drive)
    return [e for e in events(simulate(scenario, LOADED, seed=0)) if e[0] < 30.0]


@lru_cache(maxsize=None)
def _restart_clean(drive):
    return _run(_restart_drive(drive))[0]


RESTART_CASES = [(drive, r) for drive in ("turn", "straight") for r in faults.RESETS
                 if drive == "turn" or r.name != "cold start"]


@pytest.mark.parametrize("drive, reset", RESTART_CASES,
                         ids=[f"{d}: {r.name}" for d, r in RESTART_CASES])
def test_a_restart_returns_to_the_clean_run_within_0_05_deg_in_5_s(drive, reset):
    """Any restart, also in the middle of a steady turn, leaves no lasting error.

    Without holding the learnt bank and biases while the motion states settle, a restart in
    this turn left 0.2 deg and 0.009 rad/s for good (the biases took the transient).
    """
    samples = _restart_drive(drive)
    start = 12.0
    clean = _restart_clean(drive)
    restarted, pipeline = _run(reset.apply(samples, start))
    result = faults.restart(clean, restarted, reset, start)
    assert result.watched > 12.0
    assert result.recovery_time <= faults.RESTART_TIME, result
    assert result.residual <= faults.RESTART_TOLERANCE, result
    if reset.name != "cold start":
        assert sum(pipeline.resets.values()) or reset.name.startswith("speed"), pipeline.resets


def test_random_losses_are_counted_and_a_jittery_sender_gives_no_missing():
    """Samples lost at random (an executor that falls behind) are counted from the stamps.

    Many of its gaps come in a row, as a lower rate would, but of varying length; a sender
    stamping on receipt with +-20 % jitter loses nothing and is never counted missing.
    """
    rng = np.random.default_rng(7)
    p = RollPipeline(LOADED)
    kept = np.flatnonzero(rng.random(5000) > 0.46)  # 46 % lost
    for i in kept:
        p.on_imu(0.001 * i, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    lost = kept[-1] + 1 - kept.size - kept[0]
    assert p.inputs.health["imu"].missing == pytest.approx(lost, rel=0.03)
    assert p.inputs.health["imu"].period == pytest.approx(0.001, rel=0.02)
    jittery = RollPipeline(LOADED)
    for i in range(1000):
        jittery.on_imu(0.01 * i + 0.002 * rng.uniform(-1.0, 1.0), (0.0, 0.0, 0.0),
                       (0.0, 0.0, 9.81))
    assert jittery.inputs.health["imu"].missing == 0


def test_an_early_sample_of_jittery_stamps_does_not_reseed_the_period():
    """Stamps taken on publish in a loop: about 2 ms apart (+-30 %), now and then 20 us apart.

    One such early step re-seeded the period at 20 us, and every regular step after it read as
    a gap of a hundred samples (tens of thousands "missing" in seconds, the IMU input WARN).
    """
    rng = np.random.default_rng(3)
    p = RollPipeline(LOADED)
    t = 0.0
    for i in range(3000):
        t += 2e-5 if i % 50 == 49 else 0.002 * (1.0 + 0.3 * rng.uniform(-1.0, 1.0))
        p.on_imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert p.inputs.health["imu"].missing == 0
    assert p.inputs.health["imu"].period == pytest.approx(0.002, rel=0.2)


def test_backward_speed_is_dropped_and_named_not_standstill():
    p = RollPipeline(LOADED)
    _straight(p, 0.0, 200)
    steps = []
    for i in range(500):  # -20 m/s for 5 s
        t = 2.0 + 0.01 * i
        p.on_steering(t, 0.0)
        assert not p.on_speed(t, -20.0)
        steps.append(p.on_imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81)))
    assert p.inputs.health["speed"].dropped["backward"] == 500
    assert "backward speed -20 m/s" in p.inputs.health["speed"].last_drop
    late = steps[-1]
    assert not late.active and "speed rejected (backward speed" in late.inactive_reason
    assert late.published_level == UNAVAILABLE and late.warning_level == 0
    assert all(s.active for s in _straight(p, 7.0, 100)[60:])


def test_the_published_level_is_unavailable_whenever_the_estimate_is_blind():
    """Steering missing or waiting for inputs: level 3; at rest: level 0."""
    p = RollPipeline(LOADED)
    first = p.on_imu(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert first.published_level == UNAVAILABLE and "waiting" in first.inactive_reason
    _straight(p, 0.01, 200)
    for i in range(100):  # speed only: the steering goes missing
        p.on_speed(2.01 + 0.01 * i, 20.0)
        step = p.on_imu(2.01 + 0.01 * i, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert "steering missing or stale" in step.inactive_reason
    assert step.published_level == UNAVAILABLE
    steps = _straight(p, 3.01, 100)
    assert steps[-1].active and steps[-1].published_level == 0
    rest = RollPipeline(LOADED)
    for i in range(100):
        rest.on_steering(0.01 * i, 0.0)
        rest.on_speed(0.01 * i, 0.0)
        step = rest.on_imu(0.01 * i, (0.0, 0.0, 0.0), (0.0, 0.0, 9.81))
    assert step.inactive_reason == STANDSTILL and step.published_level == 0
