"""Nonlinear truth plant for testing the rollover predictor against what it does not share.

Fiala tyres with friction and load-dependent stiffness, per-wheel normal loads with lateral and
longitudinal load transfer, wheel lift and tip-over about the outer wheels, large-angle roll,
road bank, a body-fixed IMU (specific force, lever arm, noise, biases, drift), optionally on a
cab with its own roll suspension (:mod:`.cab`), steering and speed sensors, a set of standard
scenarios and the mismatch family of the benchmarks (:mod:`.mismatch`). Plain numpy/math;
never imports rclpy.

    from roll_predictor.plant import simulate, SCENARIOS, write_csv
    from roll_predictor.vehicle import PRESETS
    result = simulate("fishhook", PRESETS["paper_loaded"], seed=1)
    write_csv(result, "out/fishhook")

May import: roll_predictor.model, roll_predictor.estimation, roll_predictor.learning,
roll_predictor.prediction, roll_predictor.ranges, roll_predictor.offline,
roll_predictor.pipeline
"""

from .cab import CabConfig
from .dynamics import AUX_FIELDS, Plant, PlantConfig
from .linear import lift_lateral_acceleration, steady_state_gains
from .scenarios import (
                        FISHHOOK_AMPLITUDE,
                        FISHHOOK_SPEED,
                        SCENARIOS,
                        Manoeuvre,
                        Scenario,
                        fishhook,
                        fishhook_lifts,
                        get_scenario,
                        lane_change,
                        lane_change_amplitude,
                        low_speed_turns,
                        random_normal_driving,
                        smallest_lift_amplitude,
                        standstill,
)
from .sensors import SensorConfig, imu_ideal
from .simulate import SimulationResult, read_csv, simulate, summarize, write_csv
from .tyres import fiala_force, load_dependent_stiffness, tyre_force

__all__ = [
    "AUX_FIELDS", "CabConfig", "FISHHOOK_AMPLITUDE", "FISHHOOK_SPEED", "Manoeuvre", "Plant",
    "PlantConfig",
    "SCENARIOS", "Scenario", "SensorConfig", "SimulationResult", "fiala_force", "fishhook",
    "fishhook_lifts", "get_scenario", "imu_ideal", "lane_change", "lane_change_amplitude",
    "lift_lateral_acceleration", "load_dependent_stiffness",
    "low_speed_turns",
    "random_normal_driving", "read_csv", "simulate", "smallest_lift_amplitude",
    "standstill", "steady_state_gains", "summarize", "tyre_force", "write_csv",
]
