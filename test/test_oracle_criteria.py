"""Where a prediction that agrees with the held-steer oracle warns (issue 13's criteria).

Facts of the truth plant that decide what a held-steer warning can do on the loaded truck:
the 80 km/h lane change, which peaks at |LTR| 0.62, held at its steer would lift its wheels
within ``warning.critical_time``; the fishhook that just reaches |LTR| 0.9 crosses only on its
held counter-steer, so a critical level that agrees with the oracle leads that crossing by
``critical_time``, not more. ``benchmarks/bench_prediction.py --faithful`` prints the full table.
"""

import math

import numpy as np
from plant_runs import simulation

from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import first_time
from roll_predictor.plant import fishhook, simulate, smallest_lift_amplitude
from roll_predictor.plant.oracle import HeldSteerOracle, first_within
from roll_predictor.plant.scenarios import KMH, fishhook_steer
from roll_predictor.prediction.warning import WarningConfig

LOADED = PRESETS["paper_loaded"]
CRITICAL_TIME = WarningConfig().critical_time


def test_the_loaded_lane_change_held_at_its_steer_crosses_within_critical_time():
    result = simulation("lane_change_80", "paper_loaded")  # shared with other modules
    assert np.max(np.abs(result.truth["ltr"])) < 0.7  # the run itself is survivable
    # the return steer's peak (fork instants around 2.8 s; the first steer's peak is ~1.6 s)
    forks = HeldSteerOracle("lane_change_80", LOADED).forks(result, np.arange(2.6, 3.0, 0.05))
    soonest = min(f.time_to_rollover for f in forks if f.time_to_rollover is not None)
    assert soonest < CRITICAL_TIME


def test_an_oracle_faithful_critical_leads_the_just_lifting_fishhook_by_critical_time():
    amplitude = smallest_lift_amplitude(LOADED, 65.0 * KMH)
    scenario = fishhook(amplitude=amplitude, speed=65.0 * KMH, name="fishhook_lift")
    result = simulate(scenario, LOADED)
    truth = result.truth
    t_limit = first_time(truth["t"], np.abs(truth["ltr"]) >= 0.9)
    assert math.isfinite(t_limit)
    counter_steer = fishhook_steer(amplitude).points[2][0]  # the dwell's end
    forks = HeldSteerOracle(scenario, LOADED).forks(result, np.arange(1.0, t_limit, 0.05))
    # held on its first steer the plant does not cross within the whole 3 s fork
    assert first_within(forks, 3.0) > counter_steer
    lead = t_limit - first_within(forks, CRITICAL_TIME)
    assert CRITICAL_TIME - 0.1 < lead < CRITICAL_TIME + 0.1 < 1.5
