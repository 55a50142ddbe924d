"""Nonlinear truth plant: yaw, lateral and large-angle roll dynamics with wheel lift and tip-over.

Frames and signs (REP-103, MODEL.md): the *road yaw frame* has x forward along the vehicle
heading, y left and z along the road normal; it rotates with the yaw rate ``r`` (> 0 turning
left) about the road normal. ``phi`` is the suspension roll of the sprung mass relative to the
unsprung body about the roll axis, > 0 right side down. The road may be banked by ``theta``
about the vehicle's x axis, > 0 meaning the road's left side is higher (the road surface is
rolled the same way as a positive ``phi``); gravity then has the road-frame components
``(0, -g sin(theta), -g cos(theta))``. The whole vehicle can tip by ``tau`` about the contact
line of one side's wheels (> 0: about the right wheels, left wheels lifted; the same sense as
``phi``). All quantities SI: m, s, rad, N.

Degrees of freedom: lateral velocity ``v_y`` of the ground point G below the CG, yaw rate ``r``,
suspension roll ``phi`` (and rate), tip angle ``tau`` (and rate, zero while all wheels of one
side touch the ground), global position ``x, y`` and heading ``psi`` of G in the road plane and
the distance travelled. The forward speed ``V(t)`` is prescribed by the scenario (the drive and
brake forces that make it so are not modelled); ``dV/dt`` enters the longitudinal acceleration.

Geometry: roll axis at ``h_R = vehicle.roll_center_height`` above the ground, sprung CG at
``h_s = vehicle.roll_moment_arm`` above it; the unsprung mass ``m - m_s`` (zero in the presets)
is a point at ``PlantConfig.unsprung_cg_height`` above the ground. ``vehicle.roll_inertia`` is
about the roll axis (it includes ``m_s h_s**2``). The CG height used for longitudinal load
transfer is ``h_cg = (m_s (h_R + h_s) + m_u h_u) / m``.

Equations (virtual work in the road yaw frame, no small-angle approximation in the roll and tip
kinematics or the gravity terms; centrifugal ``r**2`` terms of the body's lateral offset and
pitch are neglected). With positions relative to the pivot contact point O,
``S = R(tau) + h_s (-sin(tau+phi), cos(tau+phi))`` for the sprung CG and
``R(tau) = Rot(tau) (c, h_R)`` for the roll-axis point (``c = +-T/2``), the sprung CG acceleration
is ``A_S = (a_f + d2S_y/dt2, d2S_z/dt2)`` with ``a_f = dv_y/dt + V r``, and

    lateral:  m_s A_S,y + m_u A_U,y                 = sum F_y + m g_y
    yaw:      I dr/dt - I_xz (tau'' + phi'')        = sum M_z
    roll:     m_s A_S . dS/dphi + I_c (tau''+phi'') - I_xz dr/dt
                                  = m_s g . dS/dphi - K_phi phi - C_phi phi'
    tip:      m_s A_S . dS/dtau + m_u A_U . dU/dtau + I_c (tau''+phi'') - I_xz dr/dt
                                  = m_s g . dS/dtau + m_u g . dU/dtau + N_inner T cos(tau)

with ``I_c = I_phi - m_s h_s**2``. At small angles the lateral, yaw and roll rows are exactly
MODEL.md's mass-matrix form (``I_phi phi'' - m_s h_s cos(phi) a_f = m_s g h_s sin(phi + theta)
- K_phi phi - C_phi phi'``). While both sides touch the ground (``tau = 0``) the tip row gives
the inner side's normal force ``N_inner`` (a contact force, it must be >= 0); its result is the
moment balance of MODEL.md,

    (N_right - N_left) T / 2 = K_phi phi + C_phi phi' + m_s h_R (A_S,y + g sin theta)
                               + m_u h_u (a_f + g sin theta).

When it would go negative, the wheels of that side lift: ``tau`` becomes free (``N_inner = 0``)
and the vehicle tips about the outer wheels' contact line under the gravity restoring moment
``m g (T/2 cos tau - h sin tau)``; when it falls back (``tau`` returns to 0) the landing is
plastic. ``rolled_over`` is flagged, and the simulation stops, once ``|tau|`` exceeds
``PlantConfig.rollover_tip_angle``.

Normal loads per wheel: the side totals above are split between the axles by the static load
split plus longitudinal transfer ``m a_x h_cg / L`` (``a_x = dV/dt - r v_y``); the lateral
transfer ``(N_right - N_left) / 2`` is split by ``front_roll_stiffness_share`` (default: the
front axle's static load share ``l_r / L``). If an axle's inner wheel would take a negative
load it is clamped at zero and the excess transfer goes to the other axle (stiff frame). The
loads feeding the tyres use the accelerations of the previous derivative evaluation (an
algebraic loop otherwise; the lag is one RK4 stage, 0.5-1 ms).

Tyres: per wheel, Fiala with friction ``mu`` and load-dependent stiffness (see :mod:`.tyres`),
slip angle ``alpha = atan2(v_y + x_i r, V - y_i r) - delta_i`` with the wheel steer
``delta_i = delta + front_roll_steer * phi`` (front, both wheels alike, no Ackermann) or
``rear_roll_steer * phi`` (rear); the wheel's lateral force acts perpendicular to the wheel.
With ``PlantConfig.relaxation_length`` ``sigma > 0`` the tyres' slip lags: two extra states
(appended to the state tuple) carry each axle's lagged tangent of the slip angle,
``d s/dt = (V / sigma) (tan(alpha_axle) - s)`` (``alpha_axle`` the slip of the axle centre), and
each wheel uses ``s`` plus its own small kinematic difference from the axle centre.
Below ``PlantConfig.standstill_speed`` the vehicle is at rest laterally (v_y = r = 0, the tyres
hold it by static friction) and only roll moves.

Integration: fixed-step classic RK4 (``PlantConfig.dt``) in plain floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional

from ..model.vehicle import GRAVITY, VehicleParams
from ..ranges import check_settings, setting
from .tyres import DEFAULT_LOAD_DEGRESSION, fiala_force, load_dependent_stiffness

#: Names of the values :meth:`Plant.run` records per sample, in order.
AUX_FIELDS: tuple[str, ...] = (
    "t", "vy", "yaw_rate", "roll_rate", "roll", "tip_rate", "tip_angle", "x", "y", "heading",
    "distance", "speed", "speed_dot", "steer", "bank", "bank_rate", "vy_dot", "yaw_accel",
    "roll_accel", "tip_accel", "ay", "ax", "fz_fl", "fz_fr", "fz_rl", "fz_rr", "n_left",
    "n_right", "pivot",
)
AUX_INDEX: dict[str, int] = {name: i for i, name in enumerate(AUX_FIELDS)}


@dataclass(frozen=True)
class PlantConfig:
    """Configuration of the truth plant (what the filter's model does not share).

    Validated at construction; ``ValueError`` names the field and its range.
    """

    PREFIX = "plant"

    mu: float = setting("tyre-road friction coefficient", "-", 0.05, 100.0, default=0.9)
    load_degression: float = setting(
        "k2 of K(Fz) = K0 x (1 - k2 (x - 1)), x = Fz/Fz0", "-", 0.0, 0.5,
        default=DEFAULT_LOAD_DEGRESSION)
    dt: float = setting("fixed RK4 step", "s", 0.0001, 0.02, default=0.002)
    front_roll_stiffness_share: Optional[float] = setting(
        "front axle's share of the lateral load transfer (None: l_r / L)", "-", 0.0, 1.0,
        optional=True, default=None)
    unsprung_cg_height: float = setting(
        "height of the unsprung mass above ground (if mass > sprung_mass)", "m", 0.0, 3.0,
        default=0.5)
    rollover_tip_angle: float = setting(
        "tip angle at which the vehicle counts as rolled over", "rad", 0.05, 1.4,
        default=math.radians(30))
    standstill_speed: float = setting(
        "below this speed the vehicle is laterally at rest", "m/s", 0.0, 5.0, default=0.5)
    relaxation_length: float = setting(
        "tyre relaxation length: each axle's slip angle lags its kinematic value with time "
        "constant length / V (0: no lag)", "m", 0.0, 5.0, default=0.0)

    def __post_init__(self) -> None:
        """Validate every field (``ValueError`` naming the field and range)."""
        check_settings(self)


#: Speed profile: t [s] -> (V [m/s], dV/dt [m/s²]).
SpeedFn = Callable[[float], tuple[float, float]]
#: Bank profile: t [s] -> (theta [rad], dtheta/dt [rad/s]).
BankFn = Callable[[float], tuple[float, float]]
#: Steering: (t [s], plant state tuple, V [m/s]) -> front road-wheel angle [rad].
SteerFn = Callable[[float, tuple, float], float]


class Plant:
    """The nonlinear plant of one vehicle; :meth:`run` integrates one manoeuvre."""

    def __init__(self, vehicle: VehicleParams, config: PlantConfig = PlantConfig()) -> None:
        """Precompute the constants of ``vehicle`` under ``config``."""
        self.vehicle = vehicle
        self.config = config
        v = vehicle
        self.m = v.mass
        self.ms = v.sprung_mass
        self.mu_mass = v.mass - v.sprung_mass
        self.hs = v.roll_moment_arm
        self.hr = v.roll_center_height
        self.hu = config.unsprung_cg_height
        self.T = v.track_width
        self.lf = v.cg_to_front_axle
        self.lr = v.cg_to_rear_axle
        self.L = v.wheelbase
        self.I = v.yaw_inertia
        self.Iphi = v.roll_inertia
        self.Ic = v.roll_inertia - v.sprung_mass * v.roll_moment_arm ** 2
        self.Ixz = v.roll_yaw_product_of_inertia
        self.Kphi = v.roll_stiffness
        self.Cphi = v.roll_damping
        self.Kf = v.front_cornering_stiffness
        self.Kr = v.rear_cornering_stiffness
        self.ef = v.front_roll_steer
        self.er = v.rear_roll_steer
        self.hcg = (self.ms * (self.hr + self.hs) + self.mu_mass * self.hu) / self.m
        self.fz0f = self.m * GRAVITY * self.lr / (2.0 * self.L)
        self.fz0r = self.m * GRAVITY * self.lf / (2.0 * self.L)
        share = config.front_roll_stiffness_share
        self.share = self.lr / self.L if share is None else share
        self.mu = config.mu
        self.k2 = config.load_degression
        self.reset()

    def reset(self) -> None:
        """Reset the lagged loads to the static loads on a level road."""
        self._z = self.m * GRAVITY
        self._df = 0.0

    def wheel_loads(self, z: float, df: float, ax: float, pivot: int
                    ) -> tuple[float, float, float, float]:
        """Return the normal loads (FL, FR, RL, RR) [N].

        From the side total ``z`` [N], the lateral transfer ``df = (N_right - N_left) / 2`` [N],
        the longitudinal acceleration ``ax`` [m/s²] and the pivot (0: all wheels down, +1 / -1:
        tipping about the right / left wheels).
        """
        zf = z * self.lr / self.L - self.m * ax * self.hcg / self.L
        if zf < 0.0:
            zf = 0.0
        elif zf > z:
            zf = z
        zr = z - zf
        if pivot > 0:
            return 0.0, zf, 0.0, zr
        if pivot < 0:
            return zf, 0.0, zr, 0.0
        dff = self.share * df
        dfr = df - dff
        fl = 0.5 * zf - dff
        fr = 0.5 * zf + dff
        rl = 0.5 * zr - dfr
        rr = 0.5 * zr + dfr
        if fl < 0.0:
            rl += fl
            rr -= fl
            fl, fr = 0.0, zf
        elif fr < 0.0:
            rr += fr
            rl -= fr
            fr, fl = 0.0, zf
        if rl < 0.0:
            fl += rl
            fr -= rl
            rl, rr = 0.0, zr
        elif rr < 0.0:
            fr += rr
            fl -= rr
            rr, rl = 0.0, zr
        return max(fl, 0.0), max(fr, 0.0), max(rl, 0.0), max(rr, 0.0)

    def axle_slips(self, vy: float, r: float, phi: float, speed: float, delta: float
                   ) -> tuple[float, float]:
        """Tangents of the front and rear axle-centre slip angles (the relaxation's input)."""
        return (_tan_slip((vy + self.lf * r) / speed, math.tan(delta + self.ef * phi)),
                _tan_slip((vy - self.lr * r) / speed, math.tan(self.er * phi)))

    def tyre_forces(self, vy: float, r: float, phi: float, speed: float, delta: float,
                    loads: tuple[float, float, float, float],
                    lagged: Optional[tuple[float, float]] = None) -> tuple[float, float]:
        """Total lateral force [N] and yaw moment [N m] of the four tyres (body axes).

        ``lagged``: the relaxed axle slip tangents (front, rear) replacing the axle-centre
        ones (None: no relaxation).
        """
        half = 0.5 * self.T
        mu, k2 = self.mu, self.k2
        ux_l = speed - half * r
        ux_r = speed + half * r
        uy_f = vy + self.lf * r
        uy_r = vy - self.lr * r
        tdf = math.tan(delta + self.ef * phi)
        tdr = math.tan(self.er * phi)
        fl, fr, rl, rr = loads
        force = [0.0, 0.0, 0.0, 0.0]
        kf, kr, zf, zr = self.Kf, self.Kr, self.fz0f, self.fz0r
        lag_f = lag_r = 0.0
        if lagged is not None:
            centre_f, centre_r = self.axle_slips(vy, r, phi, speed, delta)
            lag_f, lag_r = lagged[0] - centre_f, lagged[1] - centre_r
        for i, (uy, ux, td, fz, k0, fz0, lag) in enumerate((
                (uy_f, ux_l, tdf, fl, kf, zf, lag_f), (uy_f, ux_r, tdf, fr, kf, zf, lag_f),
                (uy_r, ux_l, tdr, rl, kr, zr, lag_r), (uy_r, ux_r, tdr, rr, kr, zr, lag_r))):
            if fz <= 0.0:
                continue
            force[i] = fiala_force(_tan_slip(uy / ux, td) + lag, fz,
                                   load_dependent_stiffness(k0, fz, fz0, k2), mu)
        cf = 1.0 / math.sqrt(1.0 + tdf * tdf)
        sf = tdf * cf
        cr = 1.0 / math.sqrt(1.0 + tdr * tdr)
        sr = tdr * cr
        ffl, ffr, frl, frr = force
        fy_f = (ffl + ffr) * cf
        fy_r = (frl + frr) * cr
        # F_x = -F_lat sin(delta_i); moment of F_x about z: -y_i F_x.
        mz = (self.lf * fy_f - self.lr * fy_r
              + half * ((ffl - ffr) * sf + (frl - frr) * sr))
        return fy_f + fy_r, mz

    def derivatives(self, t: float, st: tuple, pivot: int, speed_fn: SpeedFn, bank_fn: BankFn,
                    steer_fn: SteerFn, want_aux: bool = False) -> tuple[tuple, Optional[tuple]]:
        """State derivative at ``t`` (and, if ``want_aux``, the recorded values of AUX_FIELDS).

        Updates the lagged loads used by the next evaluation.
        """
        vy, r, phid, phi, taud, tau, px, py, psi, dist = st[:10]
        V, Vd = speed_fn(t)
        th, thd = bank_fn(t)
        delta = steer_fn(t, st, V)
        g = GRAVITY
        gy = -g * math.sin(th)
        gz = -g * math.cos(th)
        m, ms, mu_m, hs = self.m, self.ms, self.mu_mass, self.hs
        hr, hu, T = self.hr, self.hu, self.T
        ax = Vd - r * vy
        moving = V >= self.config.standstill_speed
        sigma = self.config.relaxation_length
        lag_d: tuple = ()
        if moving:
            lagged = st[10:12] if sigma > 0.0 else None
            fy, mz = self.tyre_forces(vy, r, phi, V, delta,
                                      self.wheel_loads(self._z, self._df, ax, pivot), lagged)
            if lagged is not None:
                rate = V / sigma
                centre = self.axle_slips(vy, r, phi, V, delta)
                lag_d = (rate * (centre[0] - lagged[0]), rate * (centre[1] - lagged[1]))
        else:
            fy = mz = 0.0
            if sigma > 0.0:
                lag_d = (0.0, 0.0)
        Ms = self.Kphi * phi + self.Cphi * phid
        Vr = V * r
        if pivot == 0:
            cp, sp = math.cos(phi), math.sin(phi)
            jsy, jsz = -hs * cp, -hs * sp
            bsy, bsz = hs * sp * phid * phid, -hs * cp * phid * phid
            r3 = ms * (gy * jsy + gz * jsz) - Ms
            if moving:
                r3 -= ms * Vr * jsy
                a, b, e, f, h = m, ms * jsy, self.I, -self.Ixz, self.Iphi
                r1 = fy + m * gy - m * Vr - ms * bsy
                r2 = mz
                phidd = (r3 - b * r1 / a - f * r2 / e) / (h - b * b / a - f * f / e)
                vyd = (r1 - b * phidd) / a
                rd = (r2 - f * phidd) / e
                af = vyd + Vr
            else:
                phidd = r3 / self.Iphi
                vyd = rd = af = 0.0
            taudd = 0.0
            asy = af + jsy * phidd + bsy
            asz = jsz * phidd + bsz
            z = ms * (asz - gz) - mu_m * gz
            df = (Ms + ms * hr * (asy - gy) + mu_m * hu * (af - gy)) / T
        else:
            c = 0.5 * T * pivot
            ct, stau = math.cos(tau), math.sin(tau)
            ps = tau + phi
            cps, sps = math.cos(ps), math.sin(ps)
            psd = taud + phid
            ry, rz = c * ct - hr * stau, c * stau + hr * ct
            oy, oz = -hs * sps, hs * cps
            jty, jtz = -rz - hs * cps, ry - hs * sps
            jpy, jpz = -hs * cps, -hs * sps
            bsy = -ry * taud * taud - oy * psd * psd
            bsz = -rz * taud * taud - oz * psd * psd
            uy_, uz_ = c * ct - hu * stau, c * stau + hu * ct
            juy, juz = -uz_, uy_
            buy, buz = -uy_ * taud * taud, -uz_ * taud * taud
            Ic, Ixz = self.Ic, self.Ixz
            mrow = [
                [m, 0.0, ms * jty + mu_m * juy, ms * jpy],
                [0.0, self.I, -Ixz, -Ixz],
                [ms * jty + mu_m * juy, -Ixz,
                 ms * (jty * jty + jtz * jtz) + mu_m * (juy * juy + juz * juz) + Ic,
                 ms * (jty * jpy + jtz * jpz) + Ic],
                [ms * jpy, -Ixz, ms * (jpy * jty + jpz * jtz) + Ic, self.Iphi],
            ]
            rhs = [
                fy + m * gy - m * Vr - ms * bsy - mu_m * buy,
                mz,
                ms * (gy * jty + gz * jtz) + mu_m * (gy * juy + gz * juz)
                - ms * (Vr * jty + bsy * jty + bsz * jtz)
                - mu_m * (Vr * juy + buy * juy + buz * juz),
                ms * (gy * jpy + gz * jpz) - Ms - ms * (Vr * jpy + bsy * jpy + bsz * jpz),
            ]
            vyd, rd, taudd, phidd = _solve(mrow, rhs)
            af = vyd + Vr
            asz = jtz * taudd + jpz * phidd + bsz
            auz = juz * taudd + buz
            z = ms * (asz - gz) + mu_m * (auz - gz)
            df = 0.5 * pivot * z
        if not moving:
            vyd, rd = -vy / 0.05, -r / 0.05  # relax any residual motion at standstill
        self._z, self._df = z, df
        cpsi, spsi = math.cos(psi), math.sin(psi)
        deriv = (vyd, rd, phidd, phid, taudd, taud, V * cpsi - vy * spsi, V * spsi + vy * cpsi,
                 r, V) + lag_d
        if not want_aux:
            return deriv, None
        loads = self.wheel_loads(z, df, ax, pivot)
        aux = (t, vy, r, phid, phi, taud, tau, px, py, psi, dist, V, Vd, delta, th, thd, vyd, rd,
               phidd, taudd, af, ax, loads[0], loads[1], loads[2], loads[3], 0.5 * z - df,
               0.5 * z + df, pivot)
        return deriv, aux

    def run(self, manoeuvre: Any, ticks: dict[str, tuple[int, int]],
            stop_distance: Optional[float] = None, start: Optional[tuple] = None
            ) -> tuple[dict[str, list[tuple]], bool, float]:
        """Integrate ``manoeuvre`` from rest in roll, straight ahead, at its initial speed.

        ``start`` (optional): the state tuple ``(v_y, r, phi', phi, tau', tau, x, y, psi,
        distance)`` to start from instead (a fork of another run; the pivot follows from the
        sign of ``tau``). ``ticks`` maps a channel name to ``(period_steps, offset_steps)``:
        the auxiliary values (AUX_FIELDS) are recorded at steps ``k`` with
        ``k % period == offset``. Integration ends at ``manoeuvre.duration``, at
        ``stop_distance`` of travel, or at rollover. Returns the records, the rolled-over flag
        and the final time [s].
        """
        self.reset()
        dt = self.config.dt
        speed_fn, bank_fn, steer_fn = manoeuvre.speed, manoeuvre.bank, manoeuvre.steer
        on_step = getattr(manoeuvre, "on_step", None)
        n_steps = int(round(manoeuvre.duration / dt))
        records: dict[str, list[tuple]] = {name: [] for name in ticks}
        tick_items = list(ticks.items())
        x0 = getattr(manoeuvre, "start_x", 0.0)
        y0 = getattr(manoeuvre, "start_y", 0.0)
        th0, _ = bank_fn(0.0)
        phi0 = self.static_roll(th0)
        st = (0.0, 0.0, 0.0, phi0, 0.0, 0.0, x0, y0, 0.0, 0.0)
        pivot = 0
        if start is not None:
            st = tuple(float(v) for v in start[:10])
            pivot = 0 if st[5] == 0.0 else (1 if st[5] > 0.0 else -1)
        if self.config.relaxation_length > 0.0:  # relaxed slips start at their kinematic values
            speed0 = max(speed_fn(0.0)[0], self.config.standstill_speed, 1e-3)
            st = st + self.axle_slips(st[0], st[1], st[3], speed0, steer_fn(0.0, st, speed0))
        if start is not None:
            self.derivatives(0.0, st, pivot, speed_fn, bank_fn, steer_fn)  # loads of ``st``
        limit = self.config.rollover_tip_angle
        deriv = self.derivatives
        rolled = False
        t = 0.0
        h2 = 0.5 * dt
        h6 = dt / 6.0
        for k in range(n_steps + 1):
            t = k * dt
            d1, aux = deriv(t, st, pivot, speed_fn, bank_fn, steer_fn, True)
            if pivot == 0 and (aux[26] < 0.0 or aux[27] < 0.0):
                pivot = 1 if aux[26] < 0.0 else -1
                d1, aux = deriv(t, st, pivot, speed_fn, bank_fn, steer_fn, True)
            for name, (period, offset) in tick_items:
                if k % period == offset:
                    records[name].append(aux)
            if on_step is not None:
                on_step(t, aux)
            if k == n_steps or (stop_distance is not None and st[9] >= stop_distance):
                break
            if abs(st[5]) > limit:
                rolled = True
                break
            s2 = tuple([a + h2 * b for a, b in zip(st, d1)])
            d2, _ = deriv(t + h2, s2, pivot, speed_fn, bank_fn, steer_fn)
            s3 = tuple([a + h2 * b for a, b in zip(st, d2)])
            d3, _ = deriv(t + h2, s3, pivot, speed_fn, bank_fn, steer_fn)
            s4 = tuple([a + dt * b for a, b in zip(st, d3)])
            d4, _ = deriv(t + dt, s4, pivot, speed_fn, bank_fn, steer_fn)
            st = tuple([a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                        for a, b1, b2, b3, b4 in zip(st, d1, d2, d3, d4)])
            if pivot != 0 and st[5] * pivot <= 0.0:
                st = st[:4] + (0.0, 0.0) + st[6:]
                pivot = 0
        return records, rolled, t

    def static_roll(self, bank: float) -> float:
        """Return the suspension roll [rad] at rest on a road banked by ``bank`` [rad].

        Newton solution of ``K_phi phi = m_s g h_s sin(phi + bank)``.
        """
        k, w = self.Kphi, self.ms * GRAVITY * self.hs
        phi = w * bank / (k - w)
        for _ in range(20):
            f = k * phi - w * math.sin(phi + bank)
            phi -= f / (k - w * math.cos(phi + bank))
        return phi


def _tan_slip(ta: float, td: float) -> float:
    """tan(atan(ta) - atan(td)): tangent of a slip angle from the velocity and wheel angles."""
    return (ta - td) / (1.0 + ta * td)


def _solve(a: list[list[float]], b: list[float]) -> list[float]:
    """Solve the small dense system ``a x = b`` by Gaussian elimination with partial pivoting."""
    n = len(b)
    a = [row[:] + [b[i]] for i, row in enumerate(a)]
    for col in range(n):
        piv = max(range(col, n), key=lambda i: abs(a[i][col]))
        a[col], a[piv] = a[piv], a[col]
        p = a[col][col]
        for i in range(col + 1, n):
            fct = a[i][col] / p
            if fct != 0.0:
                ai, ac = a[i], a[col]
                for j in range(col, n + 1):
                    ai[j] -= fct * ac[j]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        s = a[i][n] - sum(a[i][j] * x[j] for j in range(i + 1, n))
        x[i] = s / a[i][i]
    return x
