"""Axle characteristics learned from the filter's tyre forces (roll_predictor.axle_tyres)."""

import numpy as np
import pytest

from roll_predictor.estimation.estimator import DIST_F, DIST_M
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.prediction.axle_tyres import AxleSplit, pair_force
from roll_predictor.prediction.horizon import PredictionConfig, Predictor

VEHICLE = PRESETS["paper_unloaded"]
CONFIG = PredictionConfig()
SPEED, STEER = 13.6, -0.063  # a mild right turn of the unloaded truck (|LTR| about 0.2)


def _axles() -> AxleSplit:
    return AxleSplit(VEHICLE, CONFIG.mu, CONFIG.mu_spread, CONFIG.load_degression)


def _steady_state() -> np.ndarray:
    """[beta, r, phi_dot, phi, d_F, d_M] of the linear model's steady turn (no disturbance)."""
    model = Predictor(VEHICLE, CONFIG).horizon_model(SPEED).step
    a, b = model.A[:4, :4], model.B[:4]
    return np.concatenate([np.linalg.solve(a, -b * STEER), [0.0, 0.0]])


def _null_direction(split: AxleSplit) -> np.ndarray:
    """Return the unobservable side slip change (with disturbances keeping both axle forces)."""
    d = np.linalg.solve(split.split, [split.kf, split.kr])
    return np.array([1.0, 0.0, 0.0, 0.0, *d])


def _force(axle, alpha: float, ltr: float) -> float:
    return axle.scale * pair_force(alpha, axle.stiffness, axle.grip, ltr, CONFIG.load_degression
                                   ) + axle.offset


def test_a_side_slip_error_the_filter_cannot_see_does_not_change_the_horizon():
    split = _axles()
    truth = _steady_state()
    ltr = 0.2
    null = _null_direction(split)
    estimate = truth - 0.05 * null  # 2.9 deg of side slip error, axle forces unchanged
    p = np.diag([1e-8, 1e-8, 1e-8, 1e-8, 1e2, 1e2]) + 0.074 ** 2 * np.outer(null, null)
    front, rear = split.learn(estimate, p, SPEED, STEER, ltr)
    # the characteristics pass through the forces the filter measures
    a_f, a_r = split.slips(estimate[0], estimate[1], estimate[3], SPEED, STEER)
    d_f, d_r = split.split @ estimate[DIST_F:DIST_M + 1]
    assert _force(front, a_f, ltr) == pytest.approx(-split.kf * a_f + d_f, rel=0.01)
    assert _force(rear, a_r, ltr) == pytest.approx(-split.kr * a_r + d_r, rel=0.01)
    # and the horizon from the wrong slip predicts the turn the right slip does
    predictor = Predictor(VEHICLE, CONFIG)
    right = predictor.predict(truth, p, SPEED, STEER)
    wrong = predictor.predict(estimate, p, SPEED, STEER, axles=(front, rear))
    assert np.max(np.abs(wrong.ltr_mean - right.ltr_mean)) < 0.03
    assert wrong.time_to_rollover is None


def test_a_softer_tyre_at_a_well_known_slip_is_learned_as_a_scale():
    split = _axles()
    x = _steady_state()
    a_f, a_r = split.slips(x[0], x[1], x[3], SPEED, STEER)
    ltr = 0.2
    soft = [0.8 * pair_force(a, k, g, ltr, CONFIG.load_degression, 1.0)
            for a, k, g in ((a_f, split.kf, split.grip_f), (a_r, split.kr, split.grip_r))]
    # disturbances that make the measured axle forces those of the softer tyres
    x[DIST_F:DIST_M + 1] = np.linalg.solve(split.split, [soft[0] + split.kf * a_f,
                                                          soft[1] + split.kr * a_r])
    p = np.diag([1e-8, 1e-8, 1e-8, 1e-8, 1e2, 1e2])
    front, rear = split.learn(x, p, SPEED, STEER, ltr)
    assert _force(front, a_f, ltr) == pytest.approx(soft[0], rel=0.01)
    assert _force(rear, a_r, ltr) == pytest.approx(soft[1], rel=0.01)
    # beyond the point the learned characteristics are the softer ones, not the prior shifted
    for axle, alpha, stiffness, grip in ((front, a_f, split.kf, split.grip_f),
                                         (rear, a_r, split.kr, split.grip_r)):
        prior = pair_force(2.0 * alpha, stiffness, grip, ltr, CONFIG.load_degression)
        assert _force(axle, 2.0 * alpha, ltr) / prior < 0.9
