"""Driving scenarios of the truth plant: speed, steering and road-bank time histories.

A :class:`Scenario` is a named recipe; ``scenario.build(vehicle, seed, config)`` makes the
:class:`Manoeuvre` (the functions the plant integrates) for one vehicle and one random seed.
``SCENARIOS`` holds the standard set; constructors (:func:`lane_change`, :func:`fishhook`,
:func:`random_normal_driving`, :func:`standstill`) make variants. Units SI: m, s, m/s, rad.
Signs as in MODEL.md: a positive road-wheel angle steers left; a positive bank raises the
road's left side.

Open-loop manoeuvres (lane change, fishhook, ramp steer) prescribe the road-wheel angle in time.
Closed-loop ones use a preview (pure-pursuit) driver: it aims at the point one preview distance
ahead along the course (2.5 s, at least 10 m; shorter previews destabilise the loaded preset's
weakly damped yaw mode above 80 km/h), commands the pure-pursuit curvature
``2 e / (L_p**2 + e**2)`` (``e`` the path's lateral offset at the preview point) and turns
curvature into road-wheel angle with the vehicle's linear steady-state curvature gain (MODEL.md
model, :mod:`.linear`).

The lane change is a one-period sine of road-wheel angle over the manoeuvre distance whose
amplitude is tuned on the plant itself (secant iteration, cached per vehicle, speed and plant
configuration) so that the truck is ``offset`` to the left after ``distance`` of travel
(measured from the start of the steer); a preview driver then holds the new lane. The sine
does not leave these sluggish trucks with zero heading at that point (the loaded preset is
still heading left, the unloaded one already back to the right), hence the lane-holding driver
afterwards.
``lane_change_120`` keeps the paper's 3.6 m offset but over 75 m (the same 2.25 s as at
80 km/h): 3.6 m within 50 m at 120 km/h needs about 10 m/s² of lateral acceleration, beyond the
friction limit.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

import numpy as np

from ..model.vehicle import VehicleParams
from .dynamics import AUX_INDEX, BankFn, PlantConfig, SpeedFn, SteerFn
from .kinds import make_plant
from .linear import lift_lateral_acceleration, steady_state_gains

KMH = 1.0 / 3.6

#: Fishhook defaults: speed [m/s], road-wheel steer rate [rad/s], dwell [s], hold [s].
FISHHOOK_SPEED = 65.0 * KMH
FISHHOOK_STEER_RATE = math.radians(36.0)
FISHHOOK_DWELL = 0.25
FISHHOOK_HOLD = 3.0
#: Default fishhook amplitude [rad] (road-wheel angle); lifts the loaded preset's wheels.
FISHHOOK_AMPLITUDE = math.radians(10.0)


@dataclass
class Manoeuvre:
    """The time functions of one run (what :class:`~.dynamics.Plant` integrates).

    ``speed(t) -> (V, dV/dt)``, ``bank(t) -> (theta, dtheta/dt)``, ``steer(t, state, V) ->
    delta``; ``on_step(t, aux)`` (optional) is called once per completed step with the recorded
    values (:data:`~.dynamics.AUX_FIELDS`). ``info`` carries manoeuvre parameters.
    """

    name: str
    duration: float
    speed: SpeedFn
    steer: SteerFn
    bank: BankFn
    on_step: Optional[Callable[[float, tuple], None]] = None
    start_x: float = 0.0
    start_y: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    """A named, documented recipe: ``build(vehicle, seed, config) -> Manoeuvre``."""

    name: str
    description: str
    build: Callable[[VehicleParams, int, PlantConfig], Manoeuvre]


# ----------------------------------------------------------------------------- profiles


def constant(value: float) -> Callable[[float], tuple[float, float]]:
    """Profile with a constant value and zero rate."""
    pair = (float(value), 0.0)
    return lambda t: pair


class Knots:
    """Smooth profile through uniformly spaced knots (cosine interpolation).

    Value and rate are continuous; the rate is zero at every knot. Beyond the last knot the
    value is held.
    """

    def __init__(self, step: float, values: Any) -> None:
        """``step`` knot spacing [s]; ``values`` knot values (at t = 0, step, 2 step, ...)."""
        self.step = float(step)
        self.values = [float(v) for v in values]

    def __call__(self, t: float) -> tuple[float, float]:
        """Value and rate at ``t`` [s]."""
        u = t / self.step
        i = int(u) if u > 0.0 else 0
        if i >= len(self.values) - 1:
            return self.values[-1], 0.0
        s = u - i
        a, b = self.values[i], self.values[i + 1]
        return (a + (b - a) * 0.5 * (1.0 - math.cos(math.pi * s)),
                (b - a) * 0.5 * math.pi * math.sin(math.pi * s) / self.step)


class Trapezoid:
    """Profile 0 -> ``level`` -> 0 with linear ramps: up over [t1, t2], down over [t3, t4]."""

    def __init__(self, level: float, t1: float, t2: float, t3: float, t4: float) -> None:
        """Corner times [s] in increasing order."""
        self.level, self.t = float(level), (t1, t2, t3, t4)

    def __call__(self, t: float) -> tuple[float, float]:
        """Value and rate at ``t`` [s]."""
        t1, t2, t3, t4 = self.t
        if t <= t1 or t >= t4:
            return 0.0, 0.0
        if t < t2:
            return self.level * (t - t1) / (t2 - t1), self.level / (t2 - t1)
        if t <= t3:
            return self.level, 0.0
        return self.level * (t4 - t) / (t4 - t3), -self.level / (t4 - t3)


class PiecewiseLinear:
    """Road-wheel angle through the points ``(t_i, delta_i)``, held outside them."""

    def __init__(self, points: list[tuple[float, float]]) -> None:
        """``points``: increasing times [s] with angles [rad]."""
        self.points = [(float(a), float(b)) for a, b in points]

    def __call__(self, t: float, state: tuple = (), speed: float = 0.0) -> float:
        """Angle [rad] at ``t`` [s] (a steering function; ``state`` and ``speed`` unused)."""
        pts = self.points
        if t <= pts[0][0]:
            return pts[0][1]
        for (ta, da), (tb, db) in zip(pts, pts[1:]):
            if t <= tb:
                return da + (db - da) * (t - ta) / (tb - ta) if tb > ta else db
        return pts[-1][1]


class CosineSegments:
    """Profile through the points ``(t_i, v_i)`` with cosine blends between them.

    Value and rate are continuous, the rate is zero at every point; held outside the points.
    """

    def __init__(self, points: list[tuple[float, float]]) -> None:
        """``points``: increasing times [s] with values."""
        self.points = [(float(a), float(b)) for a, b in points]

    def __call__(self, t: float) -> tuple[float, float]:
        """Value and rate at ``t`` [s]."""
        pts = self.points
        if t <= pts[0][0]:
            return pts[0][1], 0.0
        for (ta, va), (tb, vb) in zip(pts, pts[1:]):
            if t < tb:
                s = math.pi * (t - ta) / (tb - ta)
                return (va + (vb - va) * 0.5 * (1.0 - math.cos(s)),
                        (vb - va) * 0.5 * math.pi * math.sin(s) / (tb - ta))
        return pts[-1][1], 0.0


# ----------------------------------------------------------------------------- drivers


class CurvatureGain:
    """Linear steady-state curvature gain [1/m per rad] of a vehicle, tabulated over speed."""

    def __init__(self, vehicle: VehicleParams, v_min: float = 2.0, v_max: float = 60.0,
                 step: float = 0.5) -> None:
        """Tabulate from ``v_min`` to ``v_max`` [m/s] every ``step``."""
        self.v_min, self.step = v_min, step
        n = int(round((v_max - v_min) / step)) + 1
        self.table = [steady_state_gains(vehicle, v_min + i * step)["curvature"] for i in range(n)]

    def __call__(self, speed: float) -> float:
        """Gain at ``speed`` [m/s] (clamped to the table)."""
        u = (speed - self.v_min) / self.step
        if u <= 0.0:
            return self.table[0]
        i = int(u)
        if i >= len(self.table) - 1:
            return self.table[-1]
        s = u - i
        return self.table[i] * (1.0 - s) + self.table[i + 1] * s


class LinePath:
    """Straight lane centre along +x at ``y = y0``."""

    def __init__(self, y0: float = 0.0) -> None:
        """Lane centre offset [m]."""
        self.y0 = y0

    def error(self, px: float, py: float, distance: float) -> float:
        """Offset [m] of the path to the left of the point (px, py)."""
        return self.y0 - py


class TurnPath:
    """Straight along +x up to x = 0, then a left circle of ``radius`` centred at (0, radius)."""

    def __init__(self, radius: float, entry_distance: float) -> None:
        """``entry_distance`` [m]: travel at which the vehicle (started at x = -it) enters."""
        self.radius, self.entry = radius, entry_distance

    def error(self, px: float, py: float, distance: float) -> float:
        """Offset [m] of the path to the left of the point (px, py).

        ``distance`` is the vehicle's travel [m]; once past the entry the circle is the path.
        """
        if distance >= self.entry or px >= 0.0:
            return math.hypot(px, py - self.radius) - self.radius
        return -py


class PreviewDriver:
    """Pure-pursuit style path follower (see the module docstring), plus optional jitter."""

    def __init__(self, vehicle: VehicleParams, path: Any, preview_time: float = 2.5,
                 min_preview: float = 10.0,
                 jitter: Optional[Callable[[float], tuple[float, float]]] = None) -> None:
        """``preview_time`` [s] and ``min_preview`` [m] set the preview distance."""
        self.gain = CurvatureGain(vehicle)
        self.path, self.preview_time, self.min_preview = path, preview_time, min_preview
        self.jitter = jitter

    def __call__(self, t: float, st: tuple, speed: float) -> float:
        """Road-wheel angle [rad]."""
        course = st[8] + math.atan2(st[0], speed)
        lp = max(self.min_preview, self.preview_time * speed)
        e = self.path.error(st[6] + lp * math.cos(course), st[7] + lp * math.sin(course), st[9])
        delta = 2.0 * e / (lp * lp + e * e) / self.gain(speed)
        if self.jitter is not None:
            delta += self.jitter(t)[0]
        return delta


class LateralAccelerationDriver:
    """Open-loop steering that asks for a lateral acceleration profile ``ay(t)`` [m/s²]."""

    def __init__(self, vehicle: VehicleParams, ay: Callable[[float], tuple[float, float]]
                 ) -> None:
        """``ay(t) -> (a_y, rate)``; converted with the linear curvature gain."""
        self.gain, self.ay = CurvatureGain(vehicle), ay

    def __call__(self, t: float, st: tuple, speed: float) -> float:
        """Road-wheel angle [rad]."""
        v = max(speed, 1.0)
        return self.ay(t)[0] / (v * v * self.gain(v))


class RampSteer:
    """Road-wheel angle ramping at ``rate`` from ``start``, then held.

    The angle freezes once ``|a_y|`` reaches ``ay_limit`` or ``|LTR|`` reaches ``ltr_limit``
    (checked once per step).
    """

    def __init__(self, rate: float, start: float, ay_limit: float, ltr_limit: float) -> None:
        """``rate`` [rad/s], ``start`` [s], limits [m/s²] and [-]."""
        self.rate, self.start, self.ay_limit, self.ltr_limit = rate, start, ay_limit, ltr_limit
        self.frozen: Optional[float] = None
        self.frozen_at: Optional[float] = None

    def __call__(self, t: float, st: tuple = (), speed: float = 0.0) -> float:
        """Road-wheel angle [rad]."""
        if self.frozen is not None:
            return self.frozen
        return self.rate * (t - self.start) if t > self.start else 0.0

    def on_step(self, t: float, aux: tuple) -> None:
        """Freeze the angle when a limit is reached."""
        if self.frozen is not None:
            return
        n_l, n_r = aux[AUX_INDEX["n_left"]], aux[AUX_INDEX["n_right"]]
        ltr = (n_r - n_l) / (n_r + n_l)
        if abs(aux[AUX_INDEX["ay"]]) >= self.ay_limit or abs(ltr) >= self.ltr_limit:
            self.frozen, self.frozen_at = self(t), t


# ----------------------------------------------------------------------------- lane change

LEAD_IN = 1.0


HANDOVER = 0.5


def _sine_lane_change(speed: float, amplitude: float, distance: float, duration: float,
                      name: str, vehicle: Optional[VehicleParams] = None,
                      offset: float = 0.0) -> Manoeuvre:
    """Sine steer over ``distance``, then (if ``vehicle`` is given) a lane-holding driver.

    The preview driver holds the lane ``offset`` to the left; its command is blended in over
    ``HANDOVER`` seconds.
    """
    period = distance / speed
    hold = PreviewDriver(vehicle, LinePath(offset)) if vehicle is not None else None

    def steer(t: float, st: tuple = (), v: float = 0.0) -> float:
        u = t - LEAD_IN
        sine = _sine_period(u, period, amplitude)
        if sine is not None:
            return sine
        if hold is None:
            return 0.0
        return min(1.0, (u - period) / HANDOVER) * hold(t, st, v)

    return Manoeuvre(name=name, duration=duration, speed=constant(speed), steer=steer,
                     bank=constant(0.0),
                     info={"amplitude": amplitude, "speed": speed, "distance": distance,
                           "start_time": LEAD_IN, "period": period})


def _sine_period(u: float, period: float, amplitude: float) -> Optional[float]:
    """One sine period of ``amplitude`` [rad] over ``period`` [s] at ``u`` [s] from its start.

    0 before the start, None once the period is over.
    """
    if u <= 0.0:
        return 0.0
    if u < period:
        return amplitude * math.sin(2.0 * math.pi * u / period)
    return None


def lane_change_offset(vehicle: VehicleParams, speed: float, amplitude: float,
                       distance: float = 50.0, config: PlantConfig = PlantConfig()) -> float:
    """Lateral offset [m] after ``distance`` of travel from the start of the sine steer."""
    man = _sine_lane_change(speed, amplitude, distance, LEAD_IN + distance / speed + 1.0, "tune")
    plant = make_plant(vehicle, config)
    start = LEAD_IN * speed
    rec, _, _ = plant.run(man, {"all": (1, 0)}, stop_distance=start + distance)
    iy, idist = AUX_INDEX["y"], AUX_INDEX["distance"]
    y0 = next(a[iy] for a in rec["all"] if a[idist] >= start - 1e-9)
    return rec["all"][-1][iy] - y0


@functools.lru_cache(maxsize=64)
def lane_change_amplitude(vehicle: VehicleParams, speed: float, offset: float = 3.6,
                          distance: float = 50.0, config: PlantConfig = PlantConfig()) -> float:
    """Sine-steer amplitude [rad] that puts the vehicle ``offset`` [m] over after ``distance``.

    Secant iteration on the plant (cached). ``ValueError`` if the offset cannot be reached
    (e.g. beyond the friction limit).
    """
    kin = 2.0 * math.pi * offset / distance ** 2  # peak path curvature of the kinematic sine
    a0 = kin / CurvatureGain(vehicle)(speed)
    a1 = 1.3 * a0
    f0 = lane_change_offset(vehicle, speed, a0, distance, config) - offset
    f1 = lane_change_offset(vehicle, speed, a1, distance, config) - offset
    for _ in range(30):
        if abs(f1) < 1e-3:
            return a1
        if f1 == f0:
            break
        a2 = a1 - f1 * (a1 - a0) / (f1 - f0)
        a2 = min(max(a2, 0.5 * a1), 2.0 * a1, math.radians(60.0))
        a0, f0 = a1, f1
        a1, f1 = a2, lane_change_offset(vehicle, speed, a2, distance, config) - offset
    raise ValueError(f"lane change of {offset} m in {distance} m at {speed:.1f} m/s cannot be "
                     f"reached on this vehicle (last amplitude {math.degrees(a1):.1f} deg)")


def lane_change(speed: float, offset: float = 3.6, distance: float = 50.0,
                name: Optional[str] = None, tail: float = 6.0,
                amplitude: Optional[float] = None) -> Scenario:
    """Sine lane change at ``speed`` [m/s], ``offset`` [m] left after ``distance`` [m].

    Followed by ``tail`` [s] of a driver holding the lane ``offset`` to the left.
    ``amplitude`` [rad]: the sine's road-wheel amplitude instead of the one tuned on the plant
    for ``offset`` (a severity sweep; the truck then ends where it ends, and the driver still
    aims at ``offset``).
    """
    label = name or f"lane_change_{speed / KMH:.0f}"

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        amp = (lane_change_amplitude(vehicle, speed, offset, distance, config)
               if amplitude is None else amplitude)
        man = _sine_lane_change(speed, amp, distance, LEAD_IN + distance / speed + tail, label,
                                vehicle, offset)
        man.info["offset"] = offset
        return man

    return Scenario(label, f"{speed / KMH:.0f} km/h one-period sine steer, {offset} m left "
                           f"after {distance:.0f} m (amplitude tuned on the plant)", build)


# ----------------------------------------------------------------------------- fishhook


def fishhook_steer(amplitude: float, rate: float = FISHHOOK_STEER_RATE,
                   dwell: float = FISHHOOK_DWELL, hold: float = FISHHOOK_HOLD,
                   start: float = 1.0) -> PiecewiseLinear:
    """NHTSA-style fishhook: ramp to +A, dwell, ramp to -A, hold, ramp back to 0."""
    t1 = start + amplitude / rate
    t2 = t1 + dwell
    t3 = t2 + 2.0 * amplitude / rate
    t4 = t3 + hold
    t5 = t4 + amplitude / rate
    return PiecewiseLinear([(start, 0.0), (t1, amplitude), (t2, amplitude), (t3, -amplitude),
                            (t4, -amplitude), (t5, 0.0)])


def fishhook(amplitude: float = FISHHOOK_AMPLITUDE, speed: float = FISHHOOK_SPEED,
             rate: float = FISHHOOK_STEER_RATE, name: str = "fishhook") -> Scenario:
    """Fishhook at ``speed`` [m/s] with road-wheel ``amplitude`` [rad] and ``rate`` [rad/s]."""
    if not 0.0 < amplitude < math.radians(60.0):
        raise ValueError(f"fishhook amplitude = {amplitude} rad must be in "
                         f"(0, {math.radians(60.0):.4f}) rad")

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        steer = fishhook_steer(amplitude, rate)
        return Manoeuvre(name=name, duration=steer.points[-1][0] + 2.0, speed=constant(speed),
                         steer=steer, bank=constant(0.0),
                         info={"amplitude": amplitude, "speed": speed, "steer_rate": rate})

    return Scenario(name, f"NHTSA-style fishhook, {math.degrees(amplitude):.1f} deg road-wheel "
                          f"at {speed / KMH:.0f} km/h (+A, dwell, -A, hold 3 s, return)", build)


def fishhook_lifts(vehicle: VehicleParams, amplitude: float, speed: float = FISHHOOK_SPEED,
                   config: PlantConfig = PlantConfig()) -> bool:
    """Whether the fishhook of ``amplitude`` [rad] lifts any wheel of ``vehicle``."""
    man = fishhook(amplitude, speed).build(vehicle, 0, config)
    rec, rolled, _ = make_plant(vehicle, config).run(man, {"all": (1, 0)})
    if rolled:
        return True
    i = AUX_INDEX["fz_fl"]
    return any(min(a[i:i + 4]) <= 0.0 for a in rec["all"])


@functools.lru_cache(maxsize=64)
def smallest_lift_amplitude(vehicle: VehicleParams, speed: float = FISHHOOK_SPEED,
                            config: PlantConfig = PlantConfig(),
                            tolerance: float = math.radians(0.05),
                            max_amplitude: float = math.radians(45.0)) -> float:
    """Smallest fishhook amplitude [rad] that lifts a wheel (bisection, cached).

    ``ValueError`` if even ``max_amplitude`` does not lift a wheel.
    """
    lo, hi = 0.0, max_amplitude
    if not fishhook_lifts(vehicle, hi, speed, config):
        raise ValueError(f"no wheel lift up to {math.degrees(hi):.0f} deg at {speed:.1f} m/s")
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if fishhook_lifts(vehicle, mid, speed, config):
            hi = mid
        else:
            lo = mid
    return hi


# ----------------------------------------------------------------------------- others


def _driving_rng(seed: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), 0x5CE7A])


def _jitter(rng: np.random.Generator, duration: float, std: float = 0.0008,
            step: float = 1.0) -> Knots:
    return Knots(step, rng.normal(0.0, std, int(duration / step) + 2))


def _steady_turn(vehicle: VehicleParams, seed: int = 0,
                 config: PlantConfig = PlantConfig()) -> Manoeuvre:
    speed, radius, entry = 40.0 * KMH, 70.8, 40.0
    driver = PreviewDriver(vehicle, TurnPath(radius, entry))
    return Manoeuvre("steady_turn", 30.0, constant(speed), driver, constant(0.0),
                     start_x=-entry, info={"speed": speed, "radius": radius,
                                           "entry_distance": entry})


def _ramp_steer(vehicle: VehicleParams, seed: int = 0,
                config: PlantConfig = PlantConfig()) -> Manoeuvre:
    speed, rate, start, ay_limit, ltr_limit = 60.0 * KMH, math.radians(0.5), 2.0, 4.0, 0.8
    ramp = RampSteer(rate, start, ay_limit, ltr_limit)
    ay_per_rad = steady_state_gains(vehicle, speed)["ay"]
    duration = start + 1.5 * ay_limit / ay_per_rad / rate + 5.0
    return Manoeuvre("ramp_steer", duration, constant(speed), ramp, constant(0.0),
                     on_step=ramp.on_step,
                     info={"speed": speed, "rate": rate, "ay_limit": ay_limit,
                           "ltr_limit": ltr_limit, "ramp": ramp})


#: Near-limit curves of :func:`random_normal_driving`: steady |a_y| as a fraction of the
#: linear model's wheel-lift lateral acceleration (:func:`.linear.lift_lateral_acceleration`).
NEAR_LIMIT_FRACTION = (0.8, 1.0)


def _near_limit_knots(vehicle: VehicleParams, seed: int, ay: np.ndarray, count: int) -> None:
    """Put ``count`` isolated near-limit curves (random side and severity) into ``ay`` knots.

    A generator of its own, so the ordinary driving of a seed is the same with or without them.
    """
    slots = np.arange(2, ay.size - 2, 3)  # a knot at 0 before and after each curve
    if count > slots.size:
        raise ValueError(f"near_limit = {count} curves do not fit: at most {slots.size} in "
                         f"{ay.size} a_y knots")
    rng = np.random.default_rng([int(seed), 0x5CE7B])
    lift = lift_lateral_acceleration(vehicle)
    for k in rng.choice(slots, size=count, replace=False):
        ay[k - 1] = ay[k + 1] = 0.0
        ay[k] = rng.choice((-1.0, 1.0)) * rng.uniform(*NEAR_LIMIT_FRACTION) * lift


def _normal_driving_manoeuvre(vehicle: VehicleParams, seed: int, duration: float,
                              name: str, near_limit: int = 0) -> Manoeuvre:
    rng = _driving_rng(seed)
    v_lo, v_hi, v_step = 40.0 * KMH, 90.0 * KMH, 10.0
    speeds = [rng.uniform(50.0, 80.0) * KMH]
    for _ in range(int(duration / v_step) + 2):
        speeds.append(float(np.clip(speeds[-1] + rng.uniform(-6.0, 6.0), v_lo, v_hi)))
    ay_step = 4.0
    ay = np.clip(rng.normal(0.0, 0.8, int(duration / ay_step) + 2), -1.5, 1.5)
    ay[0] = 0.0
    if near_limit:
        _near_limit_knots(vehicle, seed, ay, near_limit)
    driver = LateralAccelerationDriver(vehicle, Knots(ay_step, ay))
    return Manoeuvre(name, duration, Knots(v_step, speeds), driver, constant(0.0),
                     info={"speed_knots": speeds, "ay_knots": ay.tolist(),
                           "near_limit": near_limit})


def _normal_driving(vehicle: VehicleParams, seed: int = 0,
                    config: PlantConfig = PlantConfig()) -> Manoeuvre:
    return _normal_driving_manoeuvre(vehicle, seed, 60.0, "normal_driving")


def random_normal_driving(duration_s: float, seed: Optional[int] = None,
                          near_limit: int = 0) -> Scenario:
    """Make a normal-driving scenario of any length (e.g. 1800 s soaks).

    ``seed`` fixes the driving; if None the simulation seed is used. ``near_limit`` curves
    (at most one per 12 s) replace ordinary ones: each asks for a steady |a_y| of 80-100 % of
    the linear model's wheel-lift value, entered and left over 4 s (an over-speed curve).
    """
    if not 1.0 <= duration_s <= 86400.0:
        raise ValueError(f"duration_s = {duration_s} is outside [1, 86400] s")
    if near_limit < 0:
        raise ValueError(f"near_limit = {near_limit} must be >= 0")

    def build(vehicle: VehicleParams, sim_seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        return _normal_driving_manoeuvre(vehicle, sim_seed if seed is None else seed,
                                         float(duration_s), "random_normal_driving",
                                         near_limit)

    extra = f", {near_limit} near-limit curves" if near_limit else ""
    return Scenario("random_normal_driving",
                    f"{duration_s:.0f} s of normal driving, 40-90 km/h, |a_y| <= 1.5 m/s^2"
                    + extra, build)


class SpeedRamp:
    """Speed rising (or falling) linearly from ``v0`` to ``v1`` [m/s] over ``[t0, t1]`` [s]."""

    def __init__(self, v0: float, v1: float, t0: float, t1: float) -> None:
        """Speeds [m/s] and ramp times [s], ``t1 > t0``."""
        self.v0, self.v1, self.t0, self.t1 = float(v0), float(v1), float(t0), float(t1)

    def __call__(self, t: float) -> tuple[float, float]:
        """Speed [m/s] and its rate [m/s²] at ``t`` [s]."""
        if t <= self.t0:
            return self.v0, 0.0
        if t >= self.t1:
            return self.v1, 0.0
        rate = (self.v1 - self.v0) / (self.t1 - self.t0)
        return self.v0 + rate * (t - self.t0), rate


def quasi_steady_turn(radius: float = 70.8, speed_start: float = 30.0 * KMH,
                      speed_end: float = 55.0 * KMH, ramp_time: float = 40.0,
                      settle: float = 12.0, hold: float = 5.0,
                      name: Optional[str] = None) -> Scenario:
    """Left circle of ``radius`` [m] entered at ``speed_start``, speed ramped slowly.

    The preview driver follows the circle; ``settle`` [s] after the entry the speed rises
    linearly to ``speed_end`` [m/s] over ``ramp_time`` [s] and is held ``hold`` [s]. With equal
    speeds it is a steady turn at any radius and speed.
    """
    label = name or f"turn_{radius:.0f}m_{speed_start / KMH:.0f}-{speed_end / KMH:.0f}kmh"
    entry = 2.0 * speed_start

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        t_entry = entry / speed_start
        speed = SpeedRamp(speed_start, speed_end, t_entry + settle,
                          t_entry + settle + ramp_time)
        driver = PreviewDriver(vehicle, TurnPath(radius, entry))
        return Manoeuvre(label, t_entry + settle + ramp_time + hold, speed, driver,
                         constant(0.0), start_x=-entry,
                         info={"radius": radius, "speed_start": speed_start,
                               "speed_end": speed_end, "entry_distance": entry})

    return Scenario(label, f"{radius:.0f} m left circle, {speed_start / KMH:.0f} -> "
                           f"{speed_end / KMH:.0f} km/h over {ramp_time:.0f} s", build)


def double_lane_change(speed: float, offset: float = 3.6, distance: float = 50.0,
                       gap: float = 25.0, tail: float = 5.0,
                       name: Optional[str] = None,
                       amplitude: Optional[float] = None) -> Scenario:
    """Two opposite sine lane changes at ``speed`` [m/s], then a driver holding the lane.

    Each is the single lane change's sine (``offset`` [m] over ``distance`` [m]); they are
    ``gap`` [m] apart. ``amplitude`` [rad]: the sines' road-wheel amplitude instead of the one
    tuned for ``offset`` (a severity sweep).
    """
    label = name or f"double_lane_change_{speed / KMH:.0f}"

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        amp = (lane_change_amplitude(vehicle, speed, offset, distance, config)
               if amplitude is None else amplitude)
        period, pause = distance / speed, gap / speed
        hold = PreviewDriver(vehicle, LinePath(0.0))

        def steer(t: float, st: tuple = (), v: float = 0.0) -> float:
            u = t - LEAD_IN
            first = _sine_period(u, period, amp)
            if first is not None:
                return first
            u -= period + pause
            second = _sine_period(u, period, -amp)
            if second is not None:
                return second
            return min(1.0, (u - period) / HANDOVER) * hold(t, st, v)

        return Manoeuvre(label, LEAD_IN + 2.0 * period + pause + tail, constant(speed), steer,
                         constant(0.0), info={"speed": speed, "amplitude": amp,
                                              "offset": offset, "distance": distance})

    return Scenario(label, f"{speed / KMH:.0f} km/h double sine lane change, {offset} m over "
                           f"{distance:.0f} m each, {gap:.0f} m apart", build)


class PolylinePath:
    """A path through dense points (for curves whose offset has no closed form)."""

    def __init__(self, points: np.ndarray) -> None:
        """``points``: (n, 2) positions [m] along the path, in order, about 1 m apart."""
        self.points = np.asarray(points, dtype=float)
        d = np.diff(self.points, axis=0)
        self.tangents = d / np.hypot(d[:, 0], d[:, 1])[:, None]

    def error(self, px: float, py: float, distance: float) -> float:
        """Offset [m] of the path to the left of the point (px, py) (nearest segment)."""
        rel = np.array([px, py]) - self.points[:-1]
        along = np.einsum("ij,ij->i", rel, self.tangents)
        side = rel[:, 0] * self.tangents[:, 1] - rel[:, 1] * self.tangents[:, 0]
        i = int(np.argmin(np.hypot(along, side) + np.where(along < 0.0, 1e3, 0.0)))
        return float(side[i])


def spiral_points(entry: float, radius_start: float, radius_end: float, spiral: float,
                  tail: float, step: float = 1.0) -> np.ndarray:
    """Points of a straight of ``entry`` [m] ending at the origin along +x, then a left curve.

    The curve's curvature rises linearly with distance from ``1 / radius_start`` to
    ``1 / radius_end`` over ``spiral`` [m] (a decreasing radius), then stays for ``tail`` [m].
    """
    s = np.arange(0.0, spiral + tail + step, step)
    k0, k1 = 1.0 / radius_start, 1.0 / radius_end
    kappa = np.where(s < spiral, k0 + (k1 - k0) * s / spiral, k1)
    heading = np.concatenate(([0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * step)))
    x = np.concatenate(([0.0], np.cumsum(np.cos(0.5 * (heading[1:] + heading[:-1])) * step)))
    y = np.concatenate(([0.0], np.cumsum(np.sin(0.5 * (heading[1:] + heading[:-1])) * step)))
    xs = np.arange(-entry, 0.0, step)
    straight = np.column_stack((xs, np.zeros(xs.size)))
    return np.vstack((straight, np.column_stack((x, y))))


#: Off-ramp geometry: radius at the exit of the main road and at the ramp's end [m], length
#: of the decreasing-radius spiral [m], seconds of straight before it and of the tightest
#: radius held after it (at the run's speed).
OFF_RAMP = {"radius_start": 400.0, "radius_end": 50.0, "spiral": 90.0, "entry_time": 3.0,
            "hold_time": 4.0}


def off_ramp(speed: float, name: Optional[str] = None) -> Scenario:
    """Make a decreasing-radius off-ramp (:data:`OFF_RAMP`) taken at constant ``speed`` [m/s].

    The truck leaves the straight main road into a left curve whose radius falls from 400 m
    to 50 m over 90 m (a spiral) and then stays at 50 m; the preview driver follows the curve
    and nobody brakes: too fast for the ramp, the lateral acceleration grows with the
    curvature until the tightest radius. The curve starts ``entry_time`` s after the start
    whatever the speed, so runs of a speed sweep can be compared in time.
    """
    g = OFF_RAMP
    label = name or f"off_ramp_{speed / KMH:.0f}"
    entry = g["entry_time"] * speed
    tail = g["hold_time"] * speed + 30.0
    path = PolylinePath(spiral_points(entry, g["radius_start"], g["radius_end"], g["spiral"],
                                      tail))
    duration = g["entry_time"] + g["spiral"] / speed + g["hold_time"]

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        return Manoeuvre(label, duration, constant(speed), PreviewDriver(vehicle, path),
                         constant(0.0), start_x=-entry,
                         info={"speed": speed, "entry_distance": entry, **g})

    return Scenario(label, f"{speed / KMH:.0f} km/h into a left off-ramp, radius 400 -> 50 m "
                           "over 90 m, driver following the curve, no braking", build)


def j_turn(amplitude: float, speed: float, rate: float = FISHHOOK_STEER_RATE,
           hold: float = FISHHOOK_HOLD, name: Optional[str] = None) -> Scenario:
    """J-turn: a road-wheel step to the left to ``amplitude`` [rad] at ``rate`` [rad/s].

    From 1 s, held ``hold`` s, then back to 0 at the same rate; ``speed`` [m/s] constant.
    """
    label = name or f"j_turn_{math.degrees(amplitude):.1f}deg"

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        t1 = 1.0 + amplitude / rate
        steer = PiecewiseLinear([(1.0, 0.0), (t1, amplitude), (t1 + hold, amplitude),
                                 (t1 + hold + amplitude / rate, 0.0)])
        return Manoeuvre(label, steer.points[-1][0] + 2.0, constant(speed), steer,
                         constant(0.0), info={"amplitude": amplitude, "speed": speed,
                                              "steer_rate": rate})

    return Scenario(label, f"J-turn, {math.degrees(amplitude):.1f} deg road-wheel step left at "
                           f"{speed / KMH:.0f} km/h, held {hold:.0f} s", build)


#: Steer-and-over-correct: seconds the first steer is held, ratio of the over-correction to
#: it, seconds the over-correction is held.
OVER_CORRECT = {"first_hold": 0.6, "ratio": 1.4, "second_hold": 2.0}


def over_correct(amplitude: float, speed: float, rate: float = FISHHOOK_STEER_RATE,
                 name: Optional[str] = None) -> Scenario:
    """Steer and over-correct: a sudden steer right, then a larger one to the left.

    A driver who has drifted towards the road's left edge jerks right by ``amplitude`` [rad],
    holds it :data:`OVER_CORRECT` ``first_hold`` s, then over-corrects to the left by
    ``ratio`` x ``amplitude`` and holds that ``second_hold`` s before steering back to 0; all at
    ``rate`` [rad/s], from 1 s, at constant ``speed`` [m/s].
    """
    g = OVER_CORRECT
    label = name or f"over_correct_{math.degrees(amplitude):.1f}deg"

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        a1, a2 = -amplitude, g["ratio"] * amplitude
        t1 = 1.0 + amplitude / rate
        t2 = t1 + g["first_hold"]
        t3 = t2 + (a2 - a1) / rate
        t4 = t3 + g["second_hold"]
        steer = PiecewiseLinear([(1.0, 0.0), (t1, a1), (t2, a1), (t3, a2), (t4, a2),
                                 (t4 + a2 / rate, 0.0)])
        return Manoeuvre(label, steer.points[-1][0] + 2.0, constant(speed), steer,
                         constant(0.0), info={"amplitude": amplitude, "speed": speed,
                                              "steer_rate": rate, **g})

    return Scenario(label, f"steer {math.degrees(amplitude):.1f} deg right and over-correct "
                           f"{g['ratio']:.1f} x left at {speed / KMH:.0f} km/h", build)


def _straight(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
    speed, duration = 80.0 * KMH, 60.0
    driver = PreviewDriver(vehicle, LinePath(), jitter=_jitter(_driving_rng(seed), duration))
    return Manoeuvre("straight", duration, constant(speed), driver, constant(0.0),
                     info={"speed": speed})


def _banked_straight(vehicle: VehicleParams, seed: int = 0,
                     config: PlantConfig = PlantConfig()) -> Manoeuvre:
    speed, duration, bank = 80.0 * KMH, 60.0, math.radians(4.0)
    driver = PreviewDriver(vehicle, LinePath(), jitter=_jitter(_driving_rng(seed), duration))
    return Manoeuvre("banked_straight", duration, constant(speed), driver,
                     Trapezoid(bank, 5.0, 10.0, 50.0, 55.0), info={"speed": speed, "bank": bank})


def long_straight(duration: float, speed: float = 80.0 * KMH) -> Scenario:
    """Straight at ``speed`` [m/s] for ``duration`` [s], preview driver holding the lane.

    Without the driver jitter of ``straight``: for soaks of any length (drift checks).
    """

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        return Manoeuvre("long_straight", duration, constant(speed),
                         PreviewDriver(vehicle, LinePath()), constant(0.0))

    return Scenario("long_straight", f"{duration:.0f} s straight", build)


#: Low-speed turns: standstill [s], speed ramps [s], straights between turns [s], steer ramps [s].
LOW_SPEED_TIMES = {"rest": 4.0, "ramp": 4.0, "straight": 3.0, "steer_ramp": 1.5}


def low_speed_turns(speed: float, radius: float, turns: int = 3, turn_angle: float = math.pi / 2,
                    name: Optional[str] = None) -> Scenario:
    """Yard or junction driving: ``turns`` left turns of ``radius`` [m] at ``speed`` [m/s].

    From rest (``LOW_SPEED_TIMES['rest']`` s, e.g. for an accelerometer offset), a smooth
    start to ``speed``, then per turn a straight and a ``turn_angle`` [rad] arc, and a smooth
    stop back to rest. The road-wheel angle is open loop: the vehicle's linear steady-state
    curvature gain at ``speed`` for ``1 / radius`` (at these speeds close to the kinematic
    ``atan(L / R)``), ramped in and out over ``LOW_SPEED_TIMES['steer_ramp']`` s; the
    kinematic side slip at the CG is about ``atan(l_r / R)``.
    """
    if not 0.5 <= speed <= 15.0 or not 3.0 <= radius <= 500.0 or turns < 1:
        raise ValueError(f"low_speed_turns needs speed in [0.5, 15] m/s (got {speed}), radius "
                         f"in [3, 500] m (got {radius}) and turns >= 1 (got {turns})")
    label = name or f"low_speed_{speed:g}_{radius:g}"
    times = LOW_SPEED_TIMES
    ramp = times["steer_ramp"]
    hold = max(turn_angle * radius / speed - ramp, 0.0)

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        delta = 1.0 / (radius * CurvatureGain(vehicle)(speed))
        t = times["rest"] + times["ramp"]
        points = [(0.0, 0.0)]
        for _ in range(turns):
            t += times["straight"]
            points += [(t, 0.0), (t + ramp, delta), (t + ramp + hold, delta),
                       (t + 2 * ramp + hold, 0.0)]
            t += 2 * ramp + hold
        t += times["straight"]
        speed_fn = CosineSegments([(times["rest"], 0.0), (times["rest"] + times["ramp"], speed),
                                   (t, speed), (t + times["ramp"], 0.0)])
        return Manoeuvre(label, t + times["ramp"] + times["rest"], speed_fn,
                         PiecewiseLinear(points), constant(0.0),
                         info={"speed": speed, "radius": radius, "turns": turns,
                               "turn_angle": turn_angle, "steer": delta})

    return Scenario(label, f"{turns} left turns of {math.degrees(turn_angle):.0f} deg on a "
                           f"{radius:g} m radius at {speed:g} m/s, from rest to rest", build)


def standstill(bank: float = 0.0, duration: float = 3.0) -> Scenario:
    """Vehicle at rest on a road banked by ``bank`` [rad] (IMU checks, tilt-table style)."""

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        return Manoeuvre("standstill", duration, constant(0.0), lambda t, s, v: 0.0,
                         constant(bank), info={"bank": bank})

    return Scenario("standstill", f"at rest on a {math.degrees(bank):.1f} deg bank", build)


SCENARIOS: dict[str, Scenario] = {
    "lane_change_80": lane_change(80.0 * KMH, name="lane_change_80"),
    "lane_change_120": lane_change(120.0 * KMH, distance=75.0, name="lane_change_120"),
    "steady_turn": Scenario(
        "steady_turn", "40 km/h on a 70.8 m radius left circle entered from a straight, "
                       "preview driver", _steady_turn),
    "ramp_steer": Scenario(
        "ramp_steer", "60 km/h, road-wheel angle ramping 0.5 deg/s to the left, held once "
                      "|a_y| >= 4 m/s^2 or |LTR| >= 0.8", _ramp_steer),
    "fishhook": fishhook(),
    "normal_driving": Scenario(
        "normal_driving", "60 s at 40-90 km/h, smooth random speed and |a_y| <= 1.5 m/s^2",
        _normal_driving),
    "straight": Scenario(
        "straight", "60 s straight at 80 km/h, preview driver holding the lane", _straight),
    "banked_straight": Scenario(
        "banked_straight", "60 s straight at 80 km/h over a 4 deg bank (left side up) from "
                           "5 s to 55 s, driver holding the lane", _banked_straight),
}


def get_scenario(scenario: Any) -> Scenario:
    """Return a :class:`Scenario` given itself or its registry name (``ValueError`` if not)."""
    if isinstance(scenario, Scenario):
        return scenario
    try:
        return SCENARIOS[scenario]
    except (KeyError, TypeError):
        raise ValueError(f"scenario {scenario!r} is unknown; choose one of "
                         f"{sorted(SCENARIOS)} or pass a Scenario") from None
