"""A scenario preceded by a stretch of ordinary driving (the truck already seen by the filter).

:func:`with_warm_up` puts ``duration`` seconds of :func:`~.scenarios.random_normal_driving`
(40-90 km/h, ``|a_y| <= 1.5 m/s²``, the same seed) in front of a scenario, so that what the
estimator and the prediction learn online (road bank, biases, the horizon's residual and, with
``load_estimation.enabled``, the roll moment) has seen this truck before the manoeuvre starts,
as on a real road. The last :data:`STRAIGHTEN` seconds of the warm-up ask for no lateral
acceleration and bring the speed to the manoeuvre's starting speed, so the manoeuvre begins
straight ahead at its own speed. From ``duration`` on, the manoeuvre's time functions run on
their own clock (``t - duration``); a closed-loop driver of the manoeuvre (a lane-holding
preview driver) sees the position and heading relative to where the truck was at the
handover, so its course is laid out from there as it would be from a standing start.
Units SI: s, m, m/s, rad.
"""

from __future__ import annotations

import math

from ..model.vehicle import VehicleParams
from .dynamics import PlantConfig
from .scenarios import (
    Knots,
    LateralAccelerationDriver,
    Manoeuvre,
    Scenario,
    get_scenario,
    random_normal_driving,
)

#: Length [s] of the straight, speed-matching end of the warm-up.
STRAIGHTEN = 10.0
#: State tuple indices of the plant's global position and heading (:mod:`.dynamics`).
_X, _Y, _PSI = 6, 7, 8


def with_warm_up(scenario: Scenario | str, duration: float) -> Scenario:
    """``scenario`` preceded by ``duration`` [s] of normal driving (module docstring).

    ``duration`` must be at least :data:`STRAIGHTEN` + 4 s (one lateral-acceleration knot of
    ordinary driving before the straight end).
    """
    base = get_scenario(scenario)
    if not duration >= STRAIGHTEN + 4.0:
        raise ValueError(f"warm-up duration = {duration} s must be >= {STRAIGHTEN + 4.0} s")
    driving = random_normal_driving(duration)

    def build(vehicle: VehicleParams, seed: int = 0,
              config: PlantConfig = PlantConfig()) -> Manoeuvre:
        man = base.build(vehicle, seed, config)
        warm = driving.build(vehicle, seed, config)
        v_step, ay_step = 10.0, 4.0  # the knot spacings of random_normal_driving
        v0 = man.speed(0.0)[0]
        end = duration - STRAIGHTEN
        speeds = [v if i * v_step < end - v_step else v0
                  for i, v in enumerate(warm.info["speed_knots"])]
        ays = [a if i * ay_step < end - ay_step else 0.0
               for i, a in enumerate(warm.info["ay_knots"])]
        warm_speed, warm_steer = Knots(v_step, speeds), LateralAccelerationDriver(
            vehicle, Knots(ay_step, ays))
        frame: list[float] = []  # x, y, heading at the handover

        def relative(st: tuple) -> tuple:
            if not frame:
                frame.extend((st[_X], st[_Y], st[_PSI]))
            x0, y0, psi0 = frame
            c, s = math.cos(psi0), math.sin(psi0)
            dx, dy = st[_X] - x0, st[_Y] - y0
            return (*st[:_X], c * dx + s * dy, -s * dx + c * dy, st[_PSI] - psi0, *st[_PSI + 1:])

        def speed(t: float) -> tuple[float, float]:
            return warm_speed(t) if t < duration else man.speed(t - duration)

        def steer(t: float, st: tuple, v: float) -> float:
            if t < duration:
                return warm_steer(t, st, v)
            return man.steer(t - duration, relative(st), v)

        def bank(t: float) -> tuple[float, float]:
            return (0.0, 0.0) if t < duration else man.bank(t - duration)

        on_step = None
        if man.on_step is not None:
            def on_step(t: float, aux: tuple) -> None:
                if t >= duration:
                    man.on_step(t - duration, aux)

        info = dict(man.info, warm_up=duration)
        if "start_time" in info:
            info["start_time"] += duration
        return Manoeuvre(f"{man.name}_warm", duration + man.duration, speed, steer, bank,
                         on_step=on_step, info=info)

    return Scenario(f"{base.name}_warm", f"{duration:.0f} s of normal driving, then "
                                         f"{base.description}", build)
