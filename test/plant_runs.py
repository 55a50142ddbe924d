"""Plant simulations and core runs shared by the test modules, computed once per session.

Several modules drive the same scenario on the same truck (the loaded truck's lane change and
fishhook, 60 s of normal driving), and some run the same pipeline on it: with learning on by
default, the no-warning acceptance (test_warning_acceptance.py) is also the no-warning check
with load estimation (test_load_estimation.py). Both are cached here, keyed by value, so each
is computed once. Their arrays are read-only: a test that changed one would fail at once
instead of changing what another test reads.
"""

import functools

import numpy as np

from roll_predictor.learning.settings import LoadEstimationConfig
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import run_core
from roll_predictor.plant import simulate
from roll_predictor.plant.scenarios import long_straight
from roll_predictor.plant.sensors import SensorConfig
from roll_predictor.prediction.horizon import PredictionConfig

#: Scenarios by name beyond the plant's ``SCENARIOS`` (a built Scenario compares by identity).
NAMED = {"long_straight_60": lambda: long_straight(60.0)}  # no driver jitter: drift checks


def _read_only(arrays):
    for value in arrays.values():
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
    return arrays


@functools.lru_cache(maxsize=None)
def simulation(scenario, preset, seed=0, sensors=SensorConfig()):
    """``plant.simulate`` of a scenario name on a preset (name), arrays read-only."""
    build = NAMED.get(scenario)
    result = simulate(build() if build else scenario, PRESETS[preset], seed=seed,
                      sensors=sensors)
    for part in (result.truth, result.imu, result.steering, result.speed_sensor,
                 result.biases):
        _read_only(part)
    return result


def core_run(scenario, truth, configured=None, seed=0, prediction=None, load_estimation=None):
    """``run_core`` of :func:`simulation` with the ``configured`` preset (default: the truth).

    ``None`` configs are the defaults, as in ``run_core``: equal settings share one run.
    """
    return _core_run(scenario, truth, configured or truth, seed,
                     prediction or PredictionConfig(), load_estimation or LoadEstimationConfig())


@functools.lru_cache(maxsize=None)
def _core_run(scenario, truth, configured, seed, prediction, load_estimation):
    return _read_only(run_core(simulation(scenario, truth, seed), PRESETS[configured],
                               prediction_config=prediction,
                               load_estimation_config=load_estimation))
