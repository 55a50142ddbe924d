"""The CommonRoad truck plant: real-time factor, integrator check and physics (prints figures).

    PYTHONPATH=. python benchmarks/bench_commonroad.py

1. Real-time factor of :class:`~roll_predictor.plant.commonroad.CommonRoadPlant` (fixed-step
   RK4, 2 ms) on the 65 km/h fishhook and on 60 s of normal driving, simulated seconds per CPU
   second of this process (``time.process_time``: the machine is shared), with the project's
   plant on the same runs for the ratio.
2. The integrator: the same fishhook with RK4 at 2 ms and 1 ms and with scipy's ``solve_ivp``
   (Radau, rtol 1e-8) on the same inputs (steering-rate and acceleration inputs evaluated
   continuously): largest |LTR| and roll differences.
3. Stability: 20 s straight at 80 km/h after a 0.2 rad/s roll-rate kick: the roll amplitude per
   second (it must decay, not grow: the stiff tyre springs and wheel spin are stable at 2 ms).
4. Physics against the parameter file's identified figures: roll gradient and understeer
   gradient in a steady 60 km/h turn at about 1 m/s².
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from roll_predictor.model.vehicle import PRESETS
from roll_predictor.plant import PlantConfig, fishhook, simulate
from roll_predictor.plant.commonroad import (
    CommonRoadConfig,
    CommonRoadPlant,
    commonroad_vehicle,
    truck_data,
)
from roll_predictor.plant.scenarios import KMH, Manoeuvre, PiecewiseLinear, constant
from roll_predictor.plant.simulate import _arrays

TRUCK = commonroad_vehicle()
HOOK = fishhook(math.radians(3.5), 65.0 * KMH, name="fishhook_3.5deg")


def real_time_factor() -> None:
    """Print simulated seconds per CPU second, both plants, fishhook and normal driving."""
    for scenario in (HOOK, "normal_driving"):
        cells = []
        for label, vehicle, config in (("commonroad", TRUCK, CommonRoadConfig()),
                                       ("ours (paper_loaded)", PRESETS["paper_loaded"],
                                        PlantConfig())):
            t0 = time.process_time()
            result = simulate(scenario, vehicle, config=config)
            cpu = time.process_time() - t0
            cells.append(f"{label} {result.truth['t'][-1] / cpu:.1f}x real time "
                         f"({result.truth['t'][-1]:.0f} s in {cpu:.1f} s CPU)")
        name = scenario if isinstance(scenario, str) else scenario.name
        print(f"  {name}: " + "; ".join(cells), flush=True)


def rk4_records(config: CommonRoadConfig) -> dict[str, np.ndarray]:
    """Return the fishhook's records every 10 ms with RK4 at ``config.dt``."""
    plant = CommonRoadPlant(TRUCK, config)
    man = HOOK.build(TRUCK, 0, config)
    rec, _, _ = plant.run(man, {"all": (round(0.01 / config.dt), 0)})
    return _arrays(rec["all"])


def reference() -> dict[str, np.ndarray]:
    """Return the fishhook by solve_ivp (Radau) from the same settled state, inputs continuous."""
    config = CommonRoadConfig()
    plant = CommonRoadPlant(TRUCK, config)
    man = HOOK.build(TRUCK, 0, config)
    x0 = list(plant.settled(man.speed(0.0)[0]))
    x0[0] = x0[1] = x0[4] = x0[29] = 0.0
    h = 1e-4

    def inputs(t: float, x: np.ndarray) -> tuple[float, float]:
        ref = man.steer(t, (), x[3])
        rate = (man.steer(t + h, (), x[3]) - man.steer(t - h, (), x[3])) / (2 * h)
        v, vd = man.speed(t)
        return (rate + config.steer_gain * (ref - x[2]), vd + config.speed_gain * (v - x[3]))

    def rhs(t: float, x: np.ndarray) -> list[float]:
        return plant.derivatives(tuple(x), inputs(t, x))

    t_eval = np.arange(0.0, man.duration, 0.01)
    sol = solve_ivp(rhs, (0.0, man.duration), x0, method="Radau", t_eval=t_eval, rtol=1e-8,
                    atol=1e-9, max_step=0.01)
    out = {"t": sol.t, "ltr": [], "roll": []}
    for x in sol.y.T:
        fl, fr, rl, rr = plant.wheel_loads(x)
        out["ltr"].append((fr + rr - fl - rl) / (fl + fr + rl + rr))
        out["roll"].append(-x[6])
    return {k: np.asarray(v) for k, v in out.items()}


def integrator() -> None:
    """RK4 at 2 ms and 1 ms against solve_ivp (Radau) on the fishhook."""
    t0 = time.process_time()
    ref = reference()
    print(f"  solve_ivp Radau: {time.process_time() - t0:.0f} s CPU", flush=True)
    for dt in (0.002, 0.001):
        rec = rk4_records(CommonRoadConfig(dt=dt))
        n = min(len(rec["t"]), len(ref["t"]))
        ltr = (rec["n_right"][:n] - rec["n_left"][:n]) / (rec["n_right"][:n] + rec["n_left"][:n])
        print(f"  RK4 {1e3 * dt:.0f} ms vs Radau: max |dLTR| "
              f"{np.max(np.abs(ltr - ref['ltr'][:n])):.4f}, max |droll| "
              f"{math.degrees(np.max(np.abs(rec['roll'][:n] - ref['roll'][:n]))):.4f} deg "
              f"(peak |LTR| {np.max(np.abs(ref['ltr'])):.3f})", flush=True)


def stability() -> None:
    """Roll amplitude per second after a roll-rate kick on a straight at 80 km/h."""
    config = CommonRoadConfig()
    plant = CommonRoadPlant(TRUCK, config)
    speed = 80.0 * KMH
    start = list(plant.settled(speed))
    start[7] += 0.2  # roll rate kick [rad/s]
    man = Manoeuvre("kick", 20.0, constant(speed), lambda t, s, v: 0.0, constant(0.0))
    rec, rolled, _ = plant.run(man, {"all": (5, 0)}, start=tuple(start))
    a = _arrays(rec["all"])
    amp = [math.degrees(np.max(np.abs(a["roll"][(a["t"] >= k) & (a["t"] < k + 1)])))
           for k in range(0, 20, 2)]
    print("  roll amplitude [deg] in seconds 0, 2, 4, ..., 18 after the kick: "
          + " ".join(f"{x:.2e}" for x in amp) + f"; rolled over {rolled}")


def physics() -> None:
    """Roll and understeer gradients at 60 km/h against the parameter file's figures."""
    ident = truck_data()["equivalent_linear_notes"]["identified_from_simulation_60kmh"]
    speed = 60.0 * KMH
    man = Manoeuvre("steady", 10.0, constant(speed), PiecewiseLinear([(0.5, 0.0), (2.0, 0.013)]),
                    constant(0.0))
    rec, _, _ = CommonRoadPlant(TRUCK).run(man, {"all": (5, 0)})
    a = _arrays(rec["all"])
    last = a["t"] >= 8.0
    ay, roll, r, steer = (float(np.mean(a[k][last])) for k in ("ay", "roll", "yaw_rate",
                                                                 "steer"))
    us = (steer - TRUCK.wheelbase * r / speed) / ay
    print(f"  steady 60 km/h turn at a_y {ay:.2f} m/s^2: roll gradient "
          f"{math.degrees(roll) / ay:.4f} deg/(m/s^2) "
          f"(file {ident['roll_gradient_deg_per_mps2']:.4f}); "
          f"understeer gradient {us:.2e} rad/(m/s^2) (file "
          f"{ident['understeer_gradient_rad_per_mps2']:.2e}, from its identified axles)")


def main() -> int:
    print(f"== load average {os.getloadavg()[0]:.1f}")
    print("== real-time factor")
    real_time_factor()
    print("== integrator")
    integrator()
    print("== stability")
    stability()
    print("== physics")
    physics()
    print(f"== load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
