"""The 'anchored' horizon on the truth plant: a steady turn stays a steady turn."""

import numpy as np
import pytest

plant = pytest.importorskip("roll_predictor.plant")

from roll_predictor.estimation.estimator import EstimatorConfig  # noqa: E402
from roll_predictor.inputs import InputConfig  # noqa: E402
from roll_predictor.learning.settings import LoadEstimationConfig  # noqa: E402
from roll_predictor.model.vehicle import PRESETS  # noqa: E402
from roll_predictor.offline import events, feed  # noqa: E402
from roll_predictor.pipeline import RollPipeline  # noqa: E402
from roll_predictor.plant.scenarios import KMH, quasi_steady_turn  # noqa: E402
from roll_predictor.prediction.horizon import PredictionConfig  # noqa: E402
from roll_predictor.prediction.warning import WarningConfig  # noqa: E402


def _last_seconds(vehicle, radius, kmh, seconds=1.0):
    """Predictions of the shipped pipeline over the last ``seconds`` of a steady turn."""
    scenario = quasi_steady_turn(radius, kmh * KMH, kmh * KMH, ramp_time=1.0, settle=9.0,
                                 hold=0.0)
    result = plant.simulate(scenario, vehicle)
    pipe = RollPipeline(vehicle, EstimatorConfig(), PredictionConfig(), WarningConfig(),
                        InputConfig(), LoadEstimationConfig())
    t_end = result.truth["t"][-1]
    steps = [step for t, name, value in events(result)
             if (step := feed(pipe, t, name, value)) is not None and t > t_end - seconds]
    return result, [s for s in steps if s.active]


@pytest.mark.parametrize("preset, radius, kmh", [
    ("paper_loaded", 40.0, 35.0), ("paper_loaded", 150.0, 70.0),
    ("paper_unloaded", 70.8, 70.0), ("paper_unloaded", 150.0, 90.0)])
def test_steady_turn_is_a_fixed_point_of_the_horizon(preset, radius, kmh):
    result, steps = _last_seconds(PRESETS[preset], radius, kmh)
    assert 0.45 < abs(result.truth["ltr"][-1]) < 0.8  # a real turn, short of wheel lift
    deviation = [np.max(np.abs(s.prediction.ltr_mean - s.prediction.ltr_now)) for s in steps]
    assert np.max(deviation) <= 0.03, np.max(deviation)
    assert all(s.warning_level == 0 for s in steps)


def test_held_steer_oracle_forks_the_plant():
    from roll_predictor.plant.oracle import HeldSteerOracle, fork_window
    vehicle = PRESETS["paper_loaded"]
    result = plant.simulate("fishhook", vehicle)
    oracle = HeldSteerOracle("fishhook", vehicle)
    truth = result.truth
    straight = oracle.fork(truth, int(np.searchsorted(truth["t"], 0.5)))  # before the steer
    assert straight.time_to_rollover is None and straight.peak_ltr < 0.05
    # Held at the counter-steer, the loaded truck's wheels lift within the horizon, and the
    # crossing comes no later than the run's own (which unwinds the steering later).
    t_run = truth["t"][np.flatnonzero(np.abs(truth["ltr"]) >= 0.9)[0]]
    held = oracle.fork(truth, int(np.searchsorted(truth["t"], t_run - 1.0)))
    assert held.time_to_rollover is not None and held.time_to_rollover <= 1.0 + 0.05
    assert len(fork_window(result, 0.2)) > 10


def test_tyre_relaxation_delays_the_lateral_response():
    vehicle = PRESETS["paper_loaded"]
    lagged = plant.simulate("fishhook", vehicle, config=plant.PlantConfig(relaxation_length=1.2))
    plain = plant.simulate("fishhook", vehicle)
    n = len(lagged.truth["t"])  # the lagged truck may tip over and end its run earlier
    t = plain.truth["t"][:n]
    onset = (t > 1.0) & (t < 1.4)  # the first steer ramp
    slow = np.abs(lagged.truth["yaw_rate"][:n][onset])
    fast = np.abs(plain.truth["yaw_rate"][:n][onset])
    assert np.all(slow <= fast + 1e-9) and np.max(fast - slow) > 1e-3
