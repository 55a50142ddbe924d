"""The CommonRoad medium truck: another group's multi-body model as a truth plant.

``commonroad-vehicle-models`` (PyPI, module ``vehiclemodels``; a development and benchmark
dependency, imported only when a :class:`CommonRoadPlant` is made) has a 29-state multi-body
model, ``vehicle_dynamics_mb``: a sprung mass with roll, pitch and heave on a suspension, two
unsprung axles rolling on vertically compliant tyres and joined to the body by a compliant
lateral pin, four spinning wheels, Magic Formula tyres with combined slip. The truck is the
package's ``parameters_vehicle3`` with every change of ``commonroad_medium_truck.json`` (next to
this module; m 4.4 t, sprung CG 1.25 m above the ground, static stability factor about 0.77)
applied, and the JSON's four notes followed:

- the Magic Formula's camber-switched shifts ``p_hy1`` and ``p_vy1`` are 0 (else a relay limit
  cycle on a straight road);
- ``init_mb`` is not an equilibrium: each run starts from the state reached after
  :attr:`CommonRoadConfig.settle_time` seconds of straight driving at the manoeuvre's initial
  speed (cached per speed), then placed at the manoeuvre's start pose;
- the inputs are the road-wheel steering *rate* (limited by the model to +-0.4 rad/s) and the
  longitudinal acceleration: a scenario's road-wheel angle ``delta_ref(t)`` is followed with
  ``u1 = d(delta_ref)/dt + steer_gain (delta_ref - delta)`` and its speed ``V_ref(t)`` with
  ``u2 = dV_ref/dt + speed_gain (V_ref - v_x)``, both held over one step;
- the roll axis is on the ground and the roll stiffness the suspension in series with the
  tyres (see ``config/commonroad_medium_truck.yaml``, the equivalent linear 3-DOF parameters
  a user configures for this truck: :func:`commonroad_vehicle`).

It has the face of :class:`~.dynamics.Plant`: :meth:`CommonRoadPlant.run` integrates a
:class:`~.scenarios.Manoeuvre` and records :data:`~.dynamics.AUX_FIELDS`, so the scenarios,
sensors (:mod:`.sensors`), :func:`~.simulate.simulate` and the held-steer oracle (:mod:`.oracle`)
run on it unchanged. Mapping (REP-103, SI): ``roll`` is the sprung mass's roll relative to the
ground (> 0 right side down: suspension and tyre roll, what the linear model's ``phi`` is with
the series roll stiffness); ``vy``, ``yaw_rate``, ``x``, ``y``, ``heading`` those of the sprung
CG; ``ay`` the lateral acceleration of the ground point below the sprung CG (the sprung CG's,
``dv_y/dt + v_x r``, less its roll motion about the ground); ``speed`` the true ``v_x``; tip
angles and road bank 0 (the model has neither: a scenario with a bank is refused). The model's
wheel labels and roll sign are those of a y-right frame (its yaw moment and wheel speeds put
its "left" wheels at ``y = -T/2``; its roll > 0 loads its "right" wheels): here its "right"
wheels are the left ones and ``roll`` is minus its roll angle. Wheel loads
are the tyre spring forces ``K_zt`` times compression (the model's own formula), clamped at 0:
the model has no lift-off (an unloaded tyre would pull), so a run ends, counted as rolled over,
once both wheels of one side are unloaded (``|LTR| = 1``); from there it is outside its
validity.

Integration: fixed-step classic RK4 of :attr:`CommonRoadConfig.dt` (default 2 ms). Its stiffest
modes are the wheel spin (eigenvalue about ``-6000 / v_x`` 1/s) and the tyre springs
(about -250 1/s): RK4 is stable for ``|lambda| dt < 2.78``, hence a minimum speed
``MIN_SPEED_PER_STEP * dt`` (4.4 m/s at 2 ms; runs below it are refused, make ``dt`` smaller).
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from ..model.vehicle import VehicleParams
from ..ranges import check_settings, setting

#: The truck's parameter set (the shared plant file, copied next to this module).
PARAMETER_FILE = Path(__file__).with_name("commonroad_medium_truck.json")
#: Parameters of the Magic Formula (members of ``parameters_vehicle3().tire``).
_TIRE_PARAMETERS = frozenset({"p_hy1", "p_vy1"})
#: RK4 needs ``v_x > MIN_SPEED_PER_STEP * dt`` [m/s per s]: wheel-spin eigenvalue about
#: ``-6000 / v_x`` 1/s (measured by a numerical Jacobian) and a margin of 1.3 on RK4's 2.78.
MIN_SPEED_PER_STEP = 1.3 * 6000.0 / 2.78
#: Number of model states (29) plus the distance travelled, this plant's state tuple.
N_STATES = 30
_VX, _R, _PHI, _PHID, _VY = 3, 5, 6, 7, 10


@dataclass(frozen=True)
class CommonRoadConfig:
    """Integration and input-following settings of :class:`CommonRoadPlant` (validated)."""

    PREFIX = "commonroad"

    dt: float = setting("fixed RK4 step", "s", 0.0002, 0.004, default=0.002)
    settle_time: float = setting(
        "straight driving from init_mb before a run starts", "s", 0.5, 20.0, default=3.0)
    steer_gain: float = setting(
        "steering-rate input gain on the road-wheel angle error", "1/s", 1.0, 200.0,
        default=20.0)
    speed_gain: float = setting(
        "acceleration input gain on the speed error", "1/s", 0.1, 50.0, default=5.0)

    def __post_init__(self) -> None:
        """Validate every field (``ValueError`` naming the field and range)."""
        check_settings(self)


def truck_data() -> dict[str, Any]:
    """Return the parameter file's contents."""
    return json.loads(PARAMETER_FILE.read_text(encoding="utf-8"))


def commonroad_vehicle() -> VehicleParams:
    """Equivalent linear 3-DOF parameters of the truck, as a user configures them.

    From the file's ``equivalent_linear_3dof`` (its derivation is there): the same values as
    ``config/commonroad_medium_truck.yaml``; no roll steer, no roll-yaw product of inertia.
    """
    e = truck_data()["equivalent_linear_3dof"]
    return VehicleParams(
        mass=e["m"], sprung_mass=e["ms"], yaw_inertia=e["I_zz"], roll_inertia=e["I_xx"],
        roll_yaw_product_of_inertia=0.0, roll_moment_arm=e["hs"], cg_to_front_axle=e["lf"],
        cg_to_rear_axle=e["lr"], front_cornering_stiffness=e["Kf"],
        rear_cornering_stiffness=e["Kr"], roll_stiffness=e["Kphi"], roll_damping=e["Cphi"],
        front_roll_steer=0.0, rear_roll_steer=0.0, track_width=e["track_width"],
        roll_center_height=e["h_roll_centre"])


def truck_parameters() -> Any:
    """``parameters_vehicle3()`` with every change of the parameter file applied.

    ``ValueError`` if a parameter's current value is not the file's ``old`` one (another
    package version).
    """
    from vehiclemodels.parameters_vehicle3 import parameters_vehicle3

    p = parameters_vehicle3()
    for change in truck_data()["parameter_changes_vs_parameters_vehicle3"]:
        name = change["param"]
        target = p.tire if name in _TIRE_PARAMETERS else p
        old = getattr(target, name)
        if not math.isclose(old, change["old"], rel_tol=1e-9, abs_tol=1e-12):
            raise ValueError(f"parameters_vehicle3().{name} = {old}, the parameter file expects "
                             f"{change['old']} (commonroad-vehicle-models==3.0.2)")
        setattr(target, name, change["new"])
    return p


class CommonRoadPlant:
    """The CommonRoad truck behind :class:`~.dynamics.Plant`'s interface (module docstring).

    ``vehicle`` is the configured (equivalent linear) vehicle: the scenarios' drivers and the
    sensor models use it; the dynamics are the multi-body model's own.
    """

    def __init__(self, vehicle: VehicleParams,
                 config: CommonRoadConfig = CommonRoadConfig()) -> None:
        """Build the truck's parameters and bind the model."""
        from vehiclemodels.init_mb import init_mb
        from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

        self.vehicle, self.config = vehicle, config
        self.p = _parameters()
        self._f, self._init = vehicle_dynamics_mb, init_mb
        self.min_speed = MIN_SPEED_PER_STEP * config.dt
        #: Full state tuples recorded by the last :meth:`run`, per channel (fork starts).
        self.states: dict[str, list[tuple]] = {}

    def reset(self) -> None:
        """Nothing is lagged between runs (kept for :class:`~.dynamics.Plant`'s interface)."""

    def wheel_loads(self, x: Any) -> tuple[float, float, float, float]:
        """Tyre normal loads (FL, FR, RL, RR) [N] of model state ``x``, clamped at 0.

        REP-103 sides: the model's "right" wheels (``F_z_RF``, ``F_z_RR``) are on the left.
        """
        p = self.p
        out = []
        for z, roll, track in ((x[16], x[13], p.T_f), (x[21], x[18], p.T_r)):
            base = z + p.R_w * (math.cos(roll) - 1.0)
            side = 0.5 * track * math.sin(roll)
            out += [max(base + side, 0.0) * p.K_zt, max(base - side, 0.0) * p.K_zt]
        return out[0], out[1], out[2], out[3]

    def derivatives(self, x: tuple, u: tuple[float, float]) -> list[float]:
        """Time derivative of the state tuple (the model's 29 and the distance's)."""
        f = self._f(list(x[:29]), list(u), self.p)
        f.append(math.hypot(x[_VX], x[_VY]))
        return f

    def aux(self, t: float, x: tuple, f: list[float]) -> tuple:
        """Return the recorded values (AUX_FIELDS) at ``t`` from state ``x``, derivative ``f``."""
        vx, r, phi, phid, vy = x[_VX], x[_R], -x[_PHI], -x[_PHID], x[_VY]
        phidd = -f[_PHID]
        hs = self.p.h_s
        a_s = f[_VY] + r * vx  # sprung CG lateral acceleration in the yaw frame
        ay = a_s + hs * (math.cos(phi) * phidd - math.sin(phi) * phid * phid)
        fl, fr, rl, rr = self.wheel_loads(x)
        return (t, vy, r, phid, phi, 0.0, 0.0, x[0], x[1], x[4], x[29], vx, f[_VX], x[2],
                0.0, 0.0, f[_VY], f[_R], phidd, 0.0, ay, f[_VX] - r * vy, fl, fr, rl, rr,
                fl + rl, fr + rr, 0)

    def settled(self, speed: float) -> tuple:
        """State after :attr:`CommonRoadConfig.settle_time` of straight driving at ``speed``."""
        return _settled(self.config, float(speed))

    def run(self, manoeuvre: Any, ticks: dict[str, tuple[int, int]],
            stop_distance: Optional[float] = None, start: Optional[tuple] = None
            ) -> tuple[dict[str, list[tuple]], bool, float]:
        """Integrate ``manoeuvre`` (as :meth:`~.dynamics.Plant.run`).

        From the settled straight run at the manoeuvre's initial speed, placed at its start
        pose, or from ``start`` (a full state tuple of this plant: a fork). Returns the records
        (AUX_FIELDS per tick), the rolled-over flag (a whole side unloaded) and the final time.
        :attr:`states` holds the full state tuple at every recorded tick.
        """
        cfg = self.config
        dt = cfg.dt
        speed_fn, bank_fn, steer_fn = manoeuvre.speed, manoeuvre.bank, manoeuvre.steer
        on_step = getattr(manoeuvre, "on_step", None)
        if start is None:
            x = list(self.settled(speed_fn(0.0)[0]))
            x[0] = getattr(manoeuvre, "start_x", 0.0)
            x[1] = getattr(manoeuvre, "start_y", 0.0)
            x[4] = x[29] = 0.0
            x = tuple(x)
        else:
            x = tuple(float(v) for v in start)
            if len(x) != N_STATES:
                raise ValueError(f"a CommonRoad fork needs its {N_STATES}-value state, got "
                                 f"{len(x)} values (record the run on this plant)")
        n_steps = int(round(manoeuvre.duration / dt))
        records: dict[str, list[tuple]] = {name: [] for name in ticks}
        self.states = {name: [] for name in ticks}
        tick_items = list(ticks.items())
        deriv = self.derivatives
        rolled, t = False, 0.0
        for k in range(n_steps + 1):
            t = k * dt
            v_ref, v_dot = speed_fn(t)
            if bank_fn(t)[0] != 0.0:
                raise ValueError(f"{manoeuvre.name}: the CommonRoad model has no road bank")
            if v_ref < self.min_speed:
                raise ValueError(
                    f"{manoeuvre.name}: speed {v_ref:.2f} m/s at t = {t:.2f} s is below "
                    f"{self.min_speed:.2f} m/s, where RK4 with commonroad.dt = {dt} s is "
                    "unstable on the wheel spin (make dt smaller)")
            view = (x[_VY], x[_R], -x[_PHID], -x[_PHI], 0.0, 0.0, x[0], x[1], x[4], x[29])
            ref = steer_fn(t, view, x[_VX])
            ref_next = steer_fn(t + dt, view, x[_VX])
            u = ((ref_next - ref) / dt + cfg.steer_gain * (ref - x[2]),
                 v_dot + cfg.speed_gain * (v_ref - x[_VX]))
            d1 = deriv(x, u)
            wanted = on_step is not None or any(k % p == o for p, o in ticks.values())
            if wanted:
                aux = self.aux(t, x, d1)
                for name, (period, offset) in tick_items:
                    if k % period == offset:
                        records[name].append(aux)
                        self.states[name].append(x)
                if on_step is not None:
                    on_step(t, aux)
            if k == n_steps or (stop_distance is not None and x[29] >= stop_distance):
                break
            fl, fr, rl, rr = self.wheel_loads(x)
            if fl + rl <= 0.0 or fr + rr <= 0.0:
                rolled = True
                break
            x = _rk4(deriv, x, u, dt, d1)
        return records, rolled, t


@functools.lru_cache(maxsize=1)
def _parameters() -> Any:
    return truck_parameters()


@functools.lru_cache(maxsize=32)
def _settled(config: CommonRoadConfig, speed: float) -> tuple:
    """Settled straight-running state at ``speed`` [m/s] (see :meth:`CommonRoadPlant.settled`)."""
    plant = CommonRoadPlant(commonroad_vehicle(), config)
    x = tuple(plant._init([0.0, 0.0, 0.0, speed, 0.0, 0.0, 0.0], plant.p)) + (0.0,)
    for _ in range(int(round(config.settle_time / config.dt))):
        u = (-config.steer_gain * x[2], config.speed_gain * (speed - x[_VX]))
        x = _rk4(plant.derivatives, x, u, config.dt, plant.derivatives(x, u))
    return x


def _rk4(deriv: Any, x: tuple, u: tuple[float, float], dt: float, d1: list[float]) -> tuple:
    """One classic RK4 step of ``dx/dt = deriv(x, u)`` with ``u`` held; ``d1 = deriv(x, u)``."""
    h2 = 0.5 * dt
    d2 = deriv(tuple([a + h2 * b for a, b in zip(x, d1)]), u)
    d3 = deriv(tuple([a + h2 * b for a, b in zip(x, d2)]), u)
    d4 = deriv(tuple([a + dt * b for a, b in zip(x, d3)]), u)
    h6 = dt / 6.0
    return tuple([a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                  for a, b1, b2, b3, b4 in zip(x, d1, d2, d3, d4)])
