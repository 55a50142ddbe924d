"""Run a scenario on the truth plant, add sensor errors, and read/write the result as CSV.

``simulate(scenario, vehicle, seed, sensors, config)`` returns a :class:`SimulationResult` with
four groups of equally long arrays (each group has its own time base ``t`` [s]):

``truth`` (one sample per IMU sample)
    t [s]; beta [rad] = atan2(v_y, V) at the ground point below the CG; yaw_rate [rad/s];
    roll_rate [rad/s]; roll [rad] (suspension roll relative to the road, > 0 right side down);
    roll_accel [rad/s²]; ay [m/s²] = dv_y/dt + V r, MODEL.md's a_y (road-plane lateral
    acceleration of the point below the CG, excluding the body's roll motion and gravity;
    while the vehicle tips over it is the ground point's acceleration and can exceed mu g);
    speed [m/s]; steer [rad] (true front road-wheel angle, > 0 left); bank [rad] (> 0 road's
    left side up); x, y [m] and heading [rad] of the vehicle in the road plane (start heading 0
    along +x); ltr [-] = (Fz_right - Fz_left) / (Fz_right + Fz_left), ltr_front, ltr_rear [-]
    per axle; fz_fl, fz_fr, fz_rl, fz_rr [N] wheel normal loads; wheel_lift [bool] (any wheel
    unloaded); tip_angle [rad] (rotation about the outer wheels' contact line, > 0 about the
    right wheels). Extra columns: vy [m/s], ax [m/s²], yaw_accel [rad/s²], tip_rate [rad/s],
    distance [m], lift_fl, lift_fr, lift_rl, lift_rr [bool]; cab_roll [rad] (the cab's roll
    relative to the frame with a cab-mounted IMU, :mod:`.cab`; 0 without). The roll the IMU's
    body has relative to the road is ``roll + cab_roll``.
``imu``
    t [s]; gyro_x, gyro_y, gyro_z [rad/s]; acc_x, acc_y, acc_z [m/s²] (specific force, body
    axes, REP-145: gravity included). See :mod:`.sensors`.
``steering``
    t [s]; angle [rad] (measured front road-wheel angle).
``speed_sensor``
    t [s]; speed [m/s] (measured forward speed).

``biases`` holds the IMU bias actually applied per IMU sample (t and one column per channel,
constant plus random walk); ``steering_offset`` the steering sensor offset [rad].

``write_csv(result, directory)`` writes truth.csv, imu.csv, steering.csv, speed.csv and
biases.csv (header row of the column names above, SI units, booleans as 0/1) and meta.json
(scenario, seed, vehicle, rolled-over flag, manoeuvre parameters). ``read_csv(directory)``
reads them back into the same dictionaries of arrays.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..model.vehicle import VehicleParams
from .cab import CabConfig, cab_imu
from .dynamics import AUX_FIELDS, PlantConfig
from .kinds import PlantSettings, make_plant, plant_name
from .scenarios import Scenario, get_scenario
from .sensors import (
    IMU_CHANNELS,
    SensorConfig,
    corrupt_imu,
    corrupt_speed,
    corrupt_steering,
    imu_ideal,
)

TRUTH_COLUMNS: tuple[str, ...] = (
    "t", "beta", "yaw_rate", "roll_rate", "roll", "roll_accel", "ay", "speed", "steer", "bank",
    "x", "y", "heading", "ltr", "ltr_front", "ltr_rear", "fz_fl", "fz_fr", "fz_rl", "fz_rr",
    "wheel_lift", "tip_angle", "vy", "ax", "yaw_accel", "tip_rate", "distance",
    "lift_fl", "lift_fr", "lift_rl", "lift_rr", "cab_roll",
)
IMU_COLUMNS: tuple[str, ...] = ("t",) + IMU_CHANNELS
STEERING_COLUMNS: tuple[str, ...] = ("t", "angle")
SPEED_COLUMNS: tuple[str, ...] = ("t", "speed")
BIAS_COLUMNS: tuple[str, ...] = ("t",) + IMU_CHANNELS
BOOL_COLUMNS = frozenset({"wheel_lift", "lift_fl", "lift_fr", "lift_rl", "lift_rr"})
_FILES = {"truth": ("truth.csv", TRUTH_COLUMNS), "imu": ("imu.csv", IMU_COLUMNS),
          "steering": ("steering.csv", STEERING_COLUMNS),
          "speed_sensor": ("speed.csv", SPEED_COLUMNS), "biases": ("biases.csv", BIAS_COLUMNS)}


@dataclass
class SimulationResult:
    """Truth, sensor data and provenance of one simulated run (see the module docstring)."""

    scenario: str
    vehicle: VehicleParams
    truth: dict[str, np.ndarray]
    imu: dict[str, np.ndarray]
    steering: dict[str, np.ndarray]
    speed_sensor: dict[str, np.ndarray]
    biases: dict[str, np.ndarray]
    steering_offset: float
    rolled_over: bool
    rollover_time: Optional[float]
    seed: int = 0
    sensors: SensorConfig = field(default_factory=SensorConfig)
    config: PlantConfig = field(default_factory=PlantConfig)
    info: dict[str, Any] = field(default_factory=dict)
    cab: Optional[CabConfig] = None
    plant_state: Optional[np.ndarray] = None


def _ticks(rate: float, offset: float, dt: float, name: str) -> tuple[int, int]:
    period = round(1.0 / (rate * dt))
    if period < 1 or abs(period * dt * rate - 1.0) > 1e-6:
        raise ValueError(f"sensors.{name}_rate_hz = {rate} needs a sample period that is a "
                         f"whole multiple of plant.dt = {dt} s")
    steps = round(offset / dt)
    if abs(steps * dt - offset) > 1e-9 or steps >= period:
        raise ValueError(f"sensors.{name}_time_offset = {offset} s must be a multiple of "
                         f"plant.dt = {dt} s and less than one sample period")
    return period, steps


def _arrays(records: list[tuple]) -> dict[str, np.ndarray]:
    data = np.array(records, dtype=float).reshape(-1, len(AUX_FIELDS))
    return {name: data[:, i] for i, name in enumerate(AUX_FIELDS)}


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0.0)


def truth_from_aux(aux: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Build the ``truth`` dictionary (TRUTH_COLUMNS) from recorded plant values."""
    fl, fr, rl, rr = aux["fz_fl"], aux["fz_fr"], aux["fz_rl"], aux["fz_rr"]
    lifts = {f"lift_{w}": aux[f"fz_{w}"] <= 0.0 for w in ("fl", "fr", "rl", "rr")}
    speed = aux["speed"]
    truth = {
        "t": aux["t"], "beta": np.arctan2(aux["vy"], np.maximum(speed, 1e-6)),
        "yaw_rate": aux["yaw_rate"], "roll_rate": aux["roll_rate"], "roll": aux["roll"],
        "roll_accel": aux["roll_accel"], "ay": aux["ay"], "speed": speed, "steer": aux["steer"],
        "bank": aux["bank"], "x": aux["x"], "y": aux["y"], "heading": aux["heading"],
        "ltr": _ratio(aux["n_right"] - aux["n_left"], aux["n_right"] + aux["n_left"]),
        "ltr_front": _ratio(fr - fl, fr + fl), "ltr_rear": _ratio(rr - rl, rr + rl),
        "fz_fl": fl, "fz_fr": fr, "fz_rl": rl, "fz_rr": rr,
        "wheel_lift": lifts["lift_fl"] | lifts["lift_fr"] | lifts["lift_rl"] | lifts["lift_rr"],
        "tip_angle": aux["tip_angle"], "vy": aux["vy"], "ax": aux["ax"],
        "yaw_accel": aux["yaw_accel"], "tip_rate": aux["tip_rate"], "distance": aux["distance"],
    }
    truth.update(lifts)
    return truth


def _ideal_imu(aux: dict[str, np.ndarray], vehicle: VehicleParams, sensors: SensorConfig,
               cab: Optional[CabConfig]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Error-free IMU channels (frame- or cab-mounted) and the cab's relative roll [rad]."""
    def at(height: float) -> dict[str, np.ndarray]:
        return imu_ideal(aux, vehicle.track_width, vehicle.roll_center_height, height,
                         sensors.imu_longitudinal_offset)

    if cab is None:
        return at(sensors.imu_height_above_roll_axis), np.zeros(aux["t"].shape)
    return cab_imu(at(cab.mount_height_above_roll_axis), at(cab.imu_height_above_roll_axis),
                   aux["t"], aux["roll_accel"] + aux["tip_accel"], cab)


def simulate(scenario: Scenario | str, vehicle: VehicleParams, seed: int = 0,
             sensors: SensorConfig = SensorConfig(),
             config: PlantSettings = PlantConfig(),
             cab: Optional[CabConfig] = None) -> SimulationResult:
    """Simulate ``scenario`` (a :class:`Scenario` or a name in ``SCENARIOS``) on ``vehicle``.

    ``seed`` fixes the scenario's random driving and the sensor errors. Sensor rates must have
    periods that are whole multiples of ``config.dt``. With ``cab`` the IMU sits on a cab on
    its own roll suspension (:mod:`.cab`) and ``sensors.imu_height_above_roll_axis`` is not
    used (the cab gives the IMU's height). ``config`` selects the plant (:mod:`.kinds`): a
    :class:`~.dynamics.PlantConfig` the project's, a
    :class:`~.commonroad.CommonRoadConfig` the CommonRoad truck (``vehicle`` is then the
    configured equivalent linear truck, used by the drivers and the sensor models); its full
    state per IMU sample is kept in ``plant_state`` (for forks).
    """
    sc = get_scenario(scenario)
    dt = config.dt
    ticks = {"imu": _ticks(sensors.imu_rate_hz, 0.0, dt, "imu"),
             "steering": _ticks(sensors.steering_rate_hz, sensors.steering_time_offset, dt,
                                "steering"),
             "speed": _ticks(sensors.speed_rate_hz, sensors.speed_time_offset, dt, "speed")}
    man = sc.build(vehicle, seed, config)
    plant = make_plant(vehicle, config)
    records, rolled, t_end = plant.run(man, ticks)
    states = getattr(plant, "states", {}).get("imu")
    aux = _arrays(records["imu"])
    truth = truth_from_aux(aux)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(3)]
    ideal, truth["cab_roll"] = _ideal_imu(aux, vehicle, sensors, cab)
    measured, bias = corrupt_imu(ideal, sensors, streams[0])
    steer_aux, speed_aux = _arrays(records["steering"]), _arrays(records["speed"])
    info = {k: v for k, v in man.info.items() if k != "ramp"}
    if "ramp" in man.info:
        info["frozen_angle"] = man.info["ramp"].frozen
        info["frozen_at"] = man.info["ramp"].frozen_at
    return SimulationResult(
        scenario=sc.name, vehicle=vehicle, truth=truth,
        imu={"t": aux["t"].copy(), **measured},
        steering={"t": steer_aux["t"],
                  "angle": corrupt_steering(steer_aux["steer"], sensors, streams[1])},
        speed_sensor={"t": speed_aux["t"],
                      "speed": corrupt_speed(speed_aux["speed"], sensors, streams[2])},
        biases={"t": aux["t"].copy(), **bias},
        steering_offset=sensors.steering_offset if sensors.noise else 0.0,
        rolled_over=rolled, rollover_time=t_end if rolled else None, seed=int(seed),
        sensors=sensors, config=config, info=info, cab=cab,
        plant_state=None if states is None else np.array(states))


def summarize(result: SimulationResult) -> dict[str, Any]:
    """Peak values of a run: |a_y| [m/s²], |roll| [deg], |LTR|, wheel lift, rollover."""
    tr = result.truth
    return {"scenario": result.scenario, "peak_ay": float(np.max(np.abs(tr["ay"]))),
            "peak_roll_deg": math.degrees(float(np.max(np.abs(tr["roll"])))),
            "peak_ltr": float(np.max(np.abs(tr["ltr"]))),
            "wheel_lift": bool(np.any(tr["wheel_lift"])), "rolled_over": result.rolled_over,
            "duration": float(tr["t"][-1])}


def write_csv(result: SimulationResult, directory: str | Path) -> dict[str, Path]:
    """Write the CSV files and meta.json into ``directory`` (created); returns their paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for group, (filename, columns) in _FILES.items():
        data = getattr(result, group)
        table = np.column_stack([np.asarray(data[c], dtype=float) for c in columns])
        path = out / filename
        np.savetxt(path, table, delimiter=",", header=",".join(columns), comments="",
                   fmt="%.12g")
        paths[group] = path
    meta = {"scenario": result.scenario, "seed": result.seed,
            "rolled_over": result.rolled_over, "rollover_time": result.rollover_time,
            "steering_offset": result.steering_offset, "vehicle": result.vehicle.to_dict(),
            "sensors": asdict(result.sensors), "plant": asdict(result.config),
            "plant_model": plant_name(result.config),
            "cab": None if result.cab is None else asdict(result.cab),
            "info": _jsonable(result.info)}
    paths["meta"] = out / "meta.json"
    paths["meta"].write_text(json.dumps(meta, indent=2), encoding="utf-8")
    return paths


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def read_csv(directory: str | Path) -> dict[str, Any]:
    """Read a :func:`write_csv` directory back into dictionaries of arrays.

    Returns ``{"truth": {...}, "imu": {...}, "steering": {...}, "speed_sensor": {...},
    "biases": {...}, "meta": {...}}``.
    """
    src = Path(directory)
    out: dict[str, Any] = {}
    for group, (filename, _) in _FILES.items():
        path = src / filename
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        out[group] = {name: (table[:, i] != 0.0 if name in BOOL_COLUMNS else table[:, i])
                      for i, name in enumerate(header)}
    meta = src / "meta.json"
    out["meta"] = json.loads(meta.read_text(encoding="utf-8")) if meta.exists() else {}
    return out
