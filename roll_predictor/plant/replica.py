"""A replica of a real tractor recording: terrain, lash, CAN delays, cab, tilted IMU, tight turns.

What a user's first recording of a Class-8 tractor (bobtail) has that the other scenarios do
not, all at once:

- **terrain**: road grade and bank changing by 1-2 deg within tens of metres, nowhere level
  (:class:`Terrain`, profiles over the distance travelled). The bank enters the plant's
  dynamics as a road bank; the grade enters the sensors: with the vehicle pitched nose-up by
  ``gamma`` the yaw rate about the vertical has a component along the body's x axis, so the
  roll gyro reads ``chi' + r tan(gamma)`` (``chi`` the roll relative to the gravity-aligned
  frame, ``r`` the yaw rate about the road normal, ZYX Euler kinematics), the pitch gyro
  ``-gamma' cos(chi)``, the longitudinal accelerometer ``g sin(gamma)`` more, and the gravity
  terms of ``acc_y, acc_z`` shrink by ``cos(gamma)``;
- **hand-wheel lash**: the steering-wheel angle (what CAN reports) drives the road wheel through
  a play of ``lash`` [rad at the road wheel] either side (a backlash operator), and the driver's
  hand saws within it on the straights (:func:`hand_wheel`);
- **CAN delays**: steering and speed samples stamped ``steering_delay`` / ``speed_delay`` [s]
  after the moment they describe, against the IMU's stamps;
- an **air-suspended cab** with its own slow roll mode carrying the IMU (:mod:`.cab`), and the
  IMU **tilted** in its mount (nose-up ``mount_pitch`` [rad]; the user's axis rotation into
  ISO 8855 leaves it);
- **tight turns**: three 90 deg left turns from rest at 3.5-5 m/s on radii of 10-13 m,
  road-wheel angles up to about 27 deg where ``tan(delta) != delta`` (the driver steers
  ``atan(L / R_rear)``, the kinematic single track), peak |a_y| about 2.2 m/s².

The truck (:data:`TRUTH`) differs from the typical values a user configures
(``config/class8_tractor.yaml``, :data:`TYPICAL`): heavier, its CG higher, softer in roll, worn
tyres. The truth adds ``grade`` [rad] (nose-up), ``roll_gravity`` [rad] (the roll of the IMU's
body relative to the gravity-aligned frame: frame roll + cab roll + bank, what an INS in the
cab shows) and ``body_roll`` [rad] (frame roll + cab roll, relative to the road) to the
simulation's truth. Plain plant code (no filter imports).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..model.vehicle import GRAVITY, VehicleParams
from ..model.yaw_roll import steady_roll_gradient
from .cab import CabConfig
from .commonroad import CommonRoadConfig, commonroad_vehicle
from .dynamics import PlantConfig
from .kinds import PlantSettings
from .scenarios import CosineSegments, Manoeuvre, Scenario, constant
from .sensors import SensorConfig
from .simulate import SimulationResult, simulate

#: Typical values of a Class-8 6x4 tractor without trailer, as ``config/class8_tractor.yaml``
#: has them (what a user configures).
TYPICAL = VehicleParams(
    mass=10500.0, sprung_mass=8300.0, yaw_inertia=35000.0, roll_inertia=11000.0,
    roll_yaw_product_of_inertia=0.0, roll_moment_arm=0.65, cg_to_front_axle=2.4,
    cg_to_rear_axle=2.6, front_cornering_stiffness=230000.0,
    rear_cornering_stiffness=450000.0, roll_stiffness=1.0e6, roll_damping=40000.0,
    front_roll_steer=0.0, rear_roll_steer=0.0, track_width=2.0, roll_center_height=0.55)

#: The truck of the recording: 6 % heavier (fuel, tools, a fifth wheel plate), CG 8 % higher,
#: 15 % softer in roll, CG further back, tyres 15 % softer, roll inertia and yaw inertia to
#: match. Nobody configures this.
TRUTH = VehicleParams(
    mass=11150.0, sprung_mass=8900.0, yaw_inertia=41000.0, roll_inertia=12600.0,
    roll_yaw_product_of_inertia=0.0, roll_moment_arm=0.70, cg_to_front_axle=2.3,
    cg_to_rear_axle=2.7, front_cornering_stiffness=195000.0,
    rear_cornering_stiffness=380000.0, roll_stiffness=8.5e5, roll_damping=36000.0,
    front_roll_steer=-0.02, rear_roll_steer=0.03, track_width=2.05, roll_center_height=0.55)

#: The cab: air-suspended, 0.9 deg per m/s² of the frame's lateral specific force, 1.3 Hz.
CAB = CabConfig(roll_gradient=math.radians(0.9), frequency=1.3, damping_ratio=0.25,
                mount_height_above_roll_axis=0.9, imu_height_above_mount=0.5)

#: The CommonRoad truck's cab: the same suspension, its mount above that truck's roll axis (on
#: the ground there, :mod:`.commonroad`).
COMMONROAD_CAB = CabConfig(roll_gradient=CAB.roll_gradient, frequency=CAB.frequency,
                           damping_ratio=CAB.damping_ratio, mount_height_above_roll_axis=1.4,
                           imu_height_above_mount=0.5)
#: The CommonRoad plant's RK4 step [s]: stable on the wheel spin down to 1.4 m/s (its minimum
#: speed ``MIN_SPEED_PER_STEP * dt``).
COMMONROAD_DT = 0.0005
#: Speed [m/s] the CommonRoad truck creeps at where the recording stands (its wheel-spin model
#: has no standstill).
COMMONROAD_CREEP = 2.0

#: The three turns: (speed [m/s], radius [m]) of each, from rest.
TURNS: tuple[tuple[float, float], ...] = ((4.0, 10.5), (5.0, 12.0), (3.5, 13.0))
#: Timing [s]: standstill at the start and the end, speed ramps, straights, steering ramps.
TIMES = {"rest": 4.0, "ramp": 4.0, "straight": 4.0, "steer_ramp": 2.0}


@dataclass(frozen=True)
class RecordingSensors:
    """What the recording's sensors add to :class:`~.sensors.SensorConfig` (SI units, rad)."""

    steering_ratio: float = 23.0  # hand-wheel rad per road-wheel rad (the truck's)
    lash: float = math.radians(0.5)  # play either side at the road wheel (±12 deg hand wheel)
    steering_delay: float = 0.16  # CAN steering stamped this late [s]
    speed_delay: float = 0.21  # CAN speed stamped this late [s]
    mount_pitch: float = math.radians(2.0)  # IMU nose-up in its mount [rad]
    sensors: SensorConfig = SensorConfig(imu_rate_hz=100.0, steering_rate_hz=50.0,
                                         speed_rate_hz=20.0, speed_noise=0.03,
                                         acc_y_bias=0.02)  # a zero-offset calibrated IMU


@dataclass(frozen=True)
class Terrain:
    """Grade (nose-up) and bank (left side up) over the distance travelled [m] -> [rad].

    Cosine blends between knots every ``spacing`` [m] drawn from ``seed``: the bank around
    ``bank_mean`` with spread ``spread``, the grade around zero; no knot is level.
    """

    seed: int = 0
    spacing: float = 20.0
    length: float = 400.0
    bank_mean: float = math.radians(1.2)
    spread: float = math.radians(1.0)

    def profiles(self) -> tuple[CosineSegments, CosineSegments]:
        """``(grade, bank)`` profiles over distance (value and derivative per metre)."""
        rng = np.random.default_rng([24, self.seed])
        n = int(self.length / self.spacing) + 1
        limit = math.radians(2.5)
        bank = np.clip(self.bank_mean + self.spread * rng.standard_normal(n), -limit, limit)
        grade = np.clip(self.spread * rng.standard_normal(n), -limit, limit)
        s = self.spacing * np.arange(n)
        return (CosineSegments(list(zip(s, grade))), CosineSegments(list(zip(s, bank))))


def _speed_profile(rest: float = 0.0) -> tuple[CosineSegments, list[tuple[float, float]], float]:
    """Speed over time, the turns' (start, end) times [s] and the duration [s].

    ``rest`` [m/s] is the speed at the start and the end (0: standing).
    """
    times, ramp = TIMES, TIMES["ramp"]
    t = times["rest"]
    points = [(t, rest)]
    turns = []
    for speed, radius in TURNS:
        t += ramp
        points.append((t, speed))
        t += times["straight"]
        points.append((t, speed))
        arc = 0.5 * math.pi * radius / speed + times["steer_ramp"]
        turns.append((t, t + arc))
        t += arc
        points.append((t, speed))
    t += times["straight"]
    points.append((t, TURNS[-1][0]))
    t += ramp
    points.append((t, rest))
    return CosineSegments(points), turns, t + times["rest"]


def hand_wheel(t: np.ndarray, plan: np.ndarray, ratio: float, lash: float,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Hand-wheel angle [rad] and the road-wheel angle it gives through the play.

    ``plan`` is the road-wheel angle [rad] the driver wants at the times ``t`` [s] (uniform);
    the hand wheel is ``ratio`` times it, pushed to the side of the play the steering moves
    towards, plus the driver's sawing within the play (0.2-0.5 Hz, up to 1.1 ``lash``) while
    the plan holds still. The road wheel follows the hand wheel through a backlash of
    ``±lash`` [rad at the road wheel].
    """
    dt = float(t[1] - t[0])
    rate = np.gradient(plan, dt)
    side = np.tanh(rate / math.radians(0.5))  # which side of the play the hand pushes
    still = np.exp(-np.abs(rate) / math.radians(0.2))
    saw = np.zeros_like(t)
    for amplitude, freq in ((0.7, rng.uniform(0.2, 0.3)), (0.4, rng.uniform(0.35, 0.5))):
        saw += amplitude * np.sin(2.0 * math.pi * freq * t + rng.uniform(0.0, 2.0 * math.pi))
    wanted = plan + lash * (side + still * saw)
    road = np.empty_like(wanted)
    pos = float(plan[0])
    for i, w in enumerate(wanted):
        pos = min(max(pos, w - lash), w + lash)
        road[i] = pos
    return ratio * wanted, road


class _Sampled:
    """A steering function reading a precomputed road-wheel angle (linear interpolation)."""

    def __init__(self, t: np.ndarray, values: np.ndarray) -> None:
        self.t, self.values = t, values

    def __call__(self, t: float, state: tuple = (), speed: float = 0.0) -> float:
        return float(np.interp(t, self.t, self.values))


def _turn_plan(t: np.ndarray, turns: list[tuple[float, float]], vehicle: VehicleParams
               ) -> np.ndarray:
    """Return the driver's road-wheel angle [rad]: ``atan(L / R_rear)`` in each arc, ramped."""
    plan = np.zeros_like(t)
    ramp = TIMES["steer_ramp"]
    for (start, end), (_, radius) in zip(turns, TURNS):
        rear = math.sqrt(radius ** 2 - vehicle.cg_to_rear_axle ** 2)
        delta = math.atan(vehicle.wheelbase / rear)
        up = np.clip((t - start) / ramp, 0.0, 1.0)
        down = np.clip((end - t) / ramp, 0.0, 1.0)
        plan += delta * np.minimum(up, down) * ((t > start) & (t < end))
    return plan


def scenario(terrain: Terrain = Terrain(), sensors: RecordingSensors = RecordingSensors(),
             seed: int = 0, rest: float = 0.0, banked: bool = True
             ) -> tuple[Scenario, dict[str, np.ndarray]]:
    """Return the replica's scenario and the driver's signals on a 10 ms grid.

    Returns the :class:`Scenario` (bank from ``terrain`` at the distance the prescribed speed
    covers, or level without ``banked``; road wheel through the lash; ``rest`` [m/s] the speed
    at the start and the end) and ``{"t", "distance", "hand_wheel", "road_wheel"}``.
    """
    speed_fn, turns, duration = _speed_profile(rest)
    t = np.arange(0.0, duration + 0.5, 0.01)
    v = np.array([speed_fn(x)[0] for x in t])
    distance = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.01)])
    grade_fn, bank_fn = terrain.profiles()
    rng = np.random.default_rng([24, seed, 1])

    def bank(time: float) -> tuple[float, float]:
        s = float(np.interp(time, t, distance))
        value, slope = bank_fn(s)
        return value, slope * speed_fn(time)[0]

    def build(vehicle: VehicleParams, seed_: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        plan = _turn_plan(t, turns, vehicle)
        wheel, road = hand_wheel(t, plan, sensors.steering_ratio, sensors.lash, rng)
        signals.update(hand_wheel=wheel, road_wheel=road)
        return Manoeuvre("recording_replica", duration, speed_fn, _Sampled(t, road),
                         bank if banked else constant(0.0),
                         info={"turns": TURNS, "terrain_seed": terrain.seed})

    signals: dict[str, np.ndarray] = {"t": t, "distance": distance}
    description = ("three 90 deg left turns from rest at 3.5-5 m/s on R 10.5-13 m over "
                   "graded and banked ground (a tractor's first recording)")
    return Scenario("recording_replica", description, build), signals


def simulate_recording(seed: int = 0, vehicle: Optional[VehicleParams] = None,
                       sensors: RecordingSensors = RecordingSensors(),
                       terrain: Optional[Terrain] = None, cab: Optional[CabConfig] = CAB,
                       plant: PlantSettings = PlantConfig()) -> SimulationResult:
    """Simulate the replica (``seed``: terrain, driver and sensor noise).

    The steering channel is the hand-wheel angle [rad] (divide by the ratio for the road
    wheel), stamped ``steering_delay`` late; the speed stamped ``speed_delay`` late; the IMU
    sees the grade and its mount's tilt. ``truth`` gains ``grade``, ``body_roll`` and
    ``roll_gravity`` [rad] (module docstring). ``vehicle`` defaults to :data:`TRUTH`.

    ``plant`` a :class:`~.commonroad.CommonRoadConfig`: the CommonRoad medium truck drives the
    same turns (``vehicle`` then its equivalent linear truck, ``cab`` :data:`COMMONROAD_CAB`
    for the default :data:`CAB`), creeping at :data:`COMMONROAD_CREEP` where the recording
    stands; its model has no road bank, so the terrain's bank tilts the IMU and the reference
    (gravity's direction, :func:`_add_bank`) but not the dynamics: the body's lean on the bank
    (a few per cent of it) is missing there.
    """
    terrain = terrain or Terrain(seed=seed)
    level = isinstance(plant, CommonRoadConfig)
    if level:
        vehicle = vehicle or commonroad_vehicle()
        cab = COMMONROAD_CAB if cab is CAB else cab
    vehicle = vehicle or TRUTH
    sc, signals = scenario(terrain, sensors, seed, rest=COMMONROAD_CREEP if level else 0.0,
                           banked=not level)
    result = simulate(sc, vehicle, seed=seed, sensors=sensors.sensors, config=plant, cab=cab)
    truth = result.truth
    grade_fn, bank_fn = terrain.profiles()
    grade = np.array([grade_fn(s) for s in truth["distance"]])
    truth["grade"] = grade[:, 0]
    truth["body_roll"] = truth["roll"] + truth["cab_roll"]
    if level:
        bank = np.array([bank_fn(s) for s in truth["distance"]])
        _add_bank(result.imu, truth, bank[:, 0], bank[:, 1] * truth["speed"],
                  steady_roll_gradient(vehicle), cab.roll_gradient if cab else 0.0)
    truth["roll_gravity"] = truth["body_roll"] + truth["bank"]
    _add_grade(result.imu, truth, grade[:, 0], grade[:, 1] * truth["speed"])
    _tilt(result.imu, sensors.mount_pitch)
    steering = result.steering
    wheel = np.interp(steering["t"], signals["t"], signals["hand_wheel"])
    noise = np.random.default_rng([24, seed, 2]).normal(0.0, math.radians(0.1),
                                                        len(wheel))
    result.steering = {"t": steering["t"] + sensors.steering_delay, "angle": wheel + noise}
    result.speed_sensor = {"t": result.speed_sensor["t"] + sensors.speed_delay,
                           "speed": np.maximum(result.speed_sensor["speed"], 0.0)}
    result.info.update(steering_ratio=sensors.steering_ratio, lash=sensors.lash,
                       steering_delay=sensors.steering_delay, speed_delay=sensors.speed_delay,
                       mount_pitch=sensors.mount_pitch)
    return result


def _add_bank(imu: dict[str, np.ndarray], truth: dict[str, np.ndarray], bank: np.ndarray,
              bank_rate: np.ndarray, frame_gradient: float, cab_gradient: float) -> None:
    """Put a level-road run on a road ``bank`` [rad] (rate [rad/s]): IMU channels and truth.

    Gravity's direction rolls by ``bank`` against the road: the road-frame specific force
    ``(f_y, f_z)`` gains ``g (sin(bank), cos(bank) - 1)``, which the IMU sees rotated by the
    roll ``chi`` of its body against the road. The body leans on it quasi-statically (the bank
    changes over metres, the roll modes within a second): the frame by ``frame_gradient g
    bank`` and the cab by ``cab_gradient`` [rad/(m/s²)] times the frame's lateral gravity
    ``g (bank + frame lean)``; the IMU rolls by the lean, the roll gyro by both rates.
    """
    chi = truth["body_roll"] + truth["tip_angle"]
    c, s = np.cos(chi), np.sin(chi)
    d_y, d_z = GRAVITY * np.sin(bank), GRAVITY * (np.cos(bank) - 1.0)
    acc_y, acc_z = imu["acc_y"] + c * d_y + s * d_z, imu["acc_z"] - s * d_y + c * d_z
    frame = frame_gradient * GRAVITY  # lean per radian of bank
    cab = cab_gradient * GRAVITY * (1.0 + frame)
    lean = (frame + cab) * bank
    c, s = np.cos(lean), np.sin(lean)
    imu["acc_y"], imu["acc_z"] = c * acc_y + s * acc_z, -s * acc_y + c * acc_z
    imu["gyro_x"] = imu["gyro_x"] + (1.0 + frame + cab) * bank_rate
    truth["roll"] = truth["roll"] + frame * bank
    truth["cab_roll"] = truth["cab_roll"] + cab * bank
    truth["body_roll"] = truth["roll"] + truth["cab_roll"]
    truth["bank"] = bank


def _add_grade(imu: dict[str, np.ndarray], truth: dict[str, np.ndarray], grade: np.ndarray,
               grade_rate: np.ndarray) -> None:
    """Add what the road grade does to the (body-axes) IMU channels, in place."""
    chi = truth["roll_gravity"] + truth["tip_angle"]
    r = truth["yaw_rate"]
    imu["gyro_x"] = imu["gyro_x"] + r * np.tan(grade)
    imu["gyro_y"] = imu["gyro_y"] - grade_rate * np.cos(chi)
    imu["gyro_z"] = imu["gyro_z"] + grade_rate * np.sin(chi)
    shrink = GRAVITY * (1.0 - np.cos(grade))
    imu["acc_x"] = imu["acc_x"] + GRAVITY * np.sin(grade)
    imu["acc_y"] = imu["acc_y"] - shrink * np.sin(chi)
    imu["acc_z"] = imu["acc_z"] - shrink * np.cos(chi)


def _tilt(imu: dict[str, np.ndarray], pitch: float) -> None:
    """Rotate the IMU channels into a sensor pitched nose-up by ``pitch`` [rad], in place."""
    c, s = math.cos(pitch), math.sin(pitch)
    for x, z in (("gyro_x", "gyro_z"), ("acc_x", "acc_z")):
        vx, vz = imu[x], imu[z]
        imu[x], imu[z] = c * vx + s * vz, -s * vx + c * vz
