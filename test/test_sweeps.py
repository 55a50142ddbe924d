"""The off-ramp, J-turn and steer-and-over-correct scenarios and the severity sweeps."""

import math

import numpy as np
import pytest

from roll_predictor.model.vehicle import PRESETS
from roll_predictor.plant import SensorConfig, simulate
from roll_predictor.plant.scenarios import KMH, OFF_RAMP, j_turn, off_ramp, over_correct
from roll_predictor.plant.sweeps import AROUND, SWEEP_NAMES, lift_amplitude, severity, sweep

LOADED = PRESETS["paper_loaded"]
IDEAL = SensorConfig(noise=False)


def test_the_driver_follows_the_decreasing_radius_ramp():
    speed = 45.0 * KMH
    result = simulate(off_ramp(speed), LOADED, sensors=IDEAL)
    tr = result.truth
    entry = OFF_RAMP["entry_time"]
    spiral_end = entry + OFF_RAMP["spiral"] / speed
    tight = tr["t"] > spiral_end + 2.0
    # the curvature of the path driven rises to the ramp's tightest radius
    assert np.mean(tr["yaw_rate"][tight]) / speed == pytest.approx(1.0 / 50.0, rel=0.1)
    assert np.mean(tr["ay"][tight]) == pytest.approx(speed ** 2 / 50.0, rel=0.1)
    ay = np.abs(tr["ay"])
    assert np.all(ay[tr["t"] < entry - 1.0] < 0.1)  # straight before the ramp
    mid = (tr["t"] > entry + 1.0) & (tr["t"] < spiral_end)
    assert np.all(np.diff(ay[mid][::50]) > 0.0)  # the radius keeps decreasing


def test_j_turn_and_over_correct_steering():
    amp, speed = math.radians(4.0), 70.0 * KMH
    j = j_turn(amp, speed).build(LOADED)
    assert j.steer(0.5, (), speed) == 0.0
    assert j.steer(2.0, (), speed) == pytest.approx(amp)
    o = over_correct(amp, speed).build(LOADED)
    t = np.arange(0.0, o.duration, 0.01)
    delta = np.array([o.steer(x, (), speed) for x in t])
    assert delta.min() == pytest.approx(-amp) and delta.max() == pytest.approx(1.4 * amp)
    assert t[np.argmin(delta)] < t[np.argmax(delta)]  # right first, then the over-correction


def test_sweeps_are_ordered_by_severity_from_the_configured_truck():
    for name in SWEEP_NAMES:
        runs = sweep(name, LOADED, factors=AROUND)
        values = [r.severity for r in runs]
        assert values == sorted(values) and len(set(values)) == len(values)
        assert runs[0].scenario().name == runs[0].label
    assert severity("fishhook", LOADED, 1.0) == pytest.approx(
        lift_amplitude(LOADED, 65.0 * KMH))
    with pytest.raises(ValueError, match="unknown"):
        sweep("slalom", LOADED)


def test_the_core_the_node_and_the_plant_package_do_not_import_vehiclemodels():
    import subprocess
    import sys

    code = ("import sys, roll_predictor.plant, roll_predictor.plant.kinds, "
            "roll_predictor.pipeline, roll_predictor.ros.node, roll_predictor.cli; "
            "assert 'vehiclemodels' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
