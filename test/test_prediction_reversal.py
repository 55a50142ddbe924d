"""The 'anchored' horizon's model residual belongs to the turn it was learned in.

On the truth plant with the IMU on an air-suspended cab (the IMU sees more roll than the
filter's model gives for the turn, as with vertical tyre compliance), the residual that keeps a
steady left turn a fixed point of the horizon must not hold back the roll-up of a right turn
that the horizon predicts when the steer is reversed (a driver's counter-steer), and a residual
learned in a left turn is not kept once the truck turns right.
"""

import numpy as np
import pytest

plant = pytest.importorskip("roll_predictor.plant")

from roll_predictor.estimation.estimator import EstimatorConfig  # noqa: E402
from roll_predictor.inputs import InputConfig  # noqa: E402
from roll_predictor.learning.settings import LoadEstimationConfig  # noqa: E402
from roll_predictor.model.vehicle import PRESETS  # noqa: E402
from roll_predictor.offline import events, feed  # noqa: E402
from roll_predictor.pipeline import RollPipeline  # noqa: E402
from roll_predictor.plant.cab import CabConfig  # noqa: E402
from roll_predictor.plant.scenarios import KMH, quasi_steady_turn  # noqa: E402
from roll_predictor.prediction.anchor import HorizonAnchor  # noqa: E402
from roll_predictor.prediction.axle_tyres import AxleSplit  # noqa: E402
from roll_predictor.prediction.horizon import PredictionConfig  # noqa: E402
from roll_predictor.prediction.warning import WarningConfig  # noqa: E402

LOADED = PRESETS["paper_loaded"]
CAB = CabConfig(roll_gradient=np.radians(0.8), frequency=2.0)


def _pipeline_after(scenario):
    """Run the shipped pipeline over ``scenario`` (loaded truck, cab-mounted IMU)."""
    result = plant.simulate(scenario, LOADED, cab=CAB)
    pipe = RollPipeline(LOADED, EstimatorConfig(), PredictionConfig(), WarningConfig(),
                        InputConfig(), LoadEstimationConfig(enabled=False))
    step = None
    for t, name, value in events(result):
        step = feed(pipe, t, name, value) or step
    return pipe, step


def test_a_left_turns_residual_does_not_hold_back_a_reversed_steer():
    scenario = quasi_steady_turn(70.8, 50.0 * KMH, 50.0 * KMH, ramp_time=1.0, settle=6.0,
                                 hold=0.0)
    pipe, step = _pipeline_after(scenario)
    assert step.ltr > 0.6  # a real left turn
    x, p = pipe.estimator.dynamic_state
    speed = pipe.estimator.model.speed
    residual, axles = pipe.anchor.residual, pipe.anchor.characteristics()
    predict = pipe.predictor.predict

    held = predict(x, p, speed, step.steer, residual=residual, axles=axles)
    bare = predict(x, p, speed, step.steer, residual=None, axles=axles)
    drift = np.max(np.abs(held.ltr_mean - held.ltr_now))
    # the residual does its job: without it this turn drifts away from itself
    assert drift <= 0.03 < np.max(np.abs(bare.ltr_mean - bare.ltr_now)) - 0.01

    reversed_ = predict(x, p, speed, -step.steer, residual=residual, axles=axles)
    reversed_bare = predict(x, p, speed, -step.steer, residual=None, axles=axles)
    assert reversed_.ltr_mean.min() < -0.7  # the counter-steer rolls the truck the other way
    # held as a constant forcing, the left turn's residual took 0.024 off this right turn
    assert abs(reversed_.ltr_mean.min() - reversed_bare.ltr_mean.min()) <= 0.01


def test_the_residual_of_a_left_turn_is_forgotten_in_the_right_turn():
    # a model with no dynamics of its own (f = 0): the residual is the estimate's own rate
    anchor = HorizonAnchor(AxleSplit(LOADED, 0.9, 0.3, 0.2), 0.5)
    a, b, p = np.zeros((6, 6)), np.zeros(6), np.eye(6) * 1e-6
    speed, t, phi = 20.0, 0.0, 0.0
    for side, roll_rate in ((1.0, 0.01), (-1.0, -0.01)):
        for _ in range(100):  # 2 s per side, a prediction every 20 ms
            t += 0.02
            phi += roll_rate * 0.02
            x = np.array([0.0, side * 0.2, 0.0, phi, 0.0, 0.0])  # |a_y| = V r = 4 m/s²
            anchor.update(t, x, p, speed, 0.0, a, b, 0.0)
            if side < 0.0 and _ == 0:
                # the left turn's roll residual (+0.01 rad/s) is not carried into the right
                assert anchor.residual[3] <= 0.0
    assert anchor.residual[3] == pytest.approx(-0.01, rel=0.05)
