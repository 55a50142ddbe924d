"""Lateral tyre model of the truth plant: Fiala (brush) tyre with load-dependent stiffness.

Sign convention (MODEL.md): the slip angle ``alpha`` is the angle of the contact-patch velocity
relative to the wheel plane, positive when the patch moves to the wheel's left, and the lateral
force is ``F_y = -K alpha`` for small angles (a left-slipping tyre pushes right). Forces in N,
loads in N, stiffnesses in N/rad, angles in rad.

Cornering stiffness depends on the normal load ``F_z`` degressively,

    K(F_z) = K0 (F_z / F_z0) (1 - k2 (F_z / F_z0 - 1)),   clipped at >= 0,

so ``K(F_z0) = K0`` (the ``VehicleParams`` per-tyre value at the static axle load ``F_z0``),
``K(0) = 0`` and a pair of tyres sharing a fixed total load loses stiffness when the load moves
from one to the other (the reason load transfer reduces axle grip). The default ``k2 = 0.2`` is
a typical truck-tyre degression: a tyre at twice its static load has 1.6 times (not 2 times) the
static stiffness. The stiffness keeps increasing with load up to ``F_z = 3 F_z0`` for k2 = 0.2.

The Fiala force saturates at the friction limit ``mu F_z``:

    z = tan(alpha),  z_sl = 3 mu F_z / K,  q = |z| / z_sl
    F_y = -K z (1 - q + q^2 / 3)     for |z| < z_sl
    F_y = -mu F_z sign(z)            otherwise
"""

from __future__ import annotations

import math

#: Default load degression coefficient k2 of the cornering stiffness [-].
DEFAULT_LOAD_DEGRESSION = 0.2


def load_dependent_stiffness(k0: float, fz: float, fz0: float,
                             k2: float = DEFAULT_LOAD_DEGRESSION) -> float:
    """Cornering stiffness [N/rad] of one tyre at normal load ``fz`` [N].

    ``k0`` is the stiffness at the reference (static) load ``fz0`` [N]; zero or negative load
    gives zero stiffness.
    """
    if fz <= 0.0:
        return 0.0
    x = fz / fz0
    k = k0 * x * (1.0 - k2 * (x - 1.0))
    return k if k > 0.0 else 0.0


def fiala_force(tan_alpha: float, fz: float, stiffness: float, mu: float) -> float:
    """Lateral force [N] of a Fiala tyre; ``tan_alpha`` is tan of the slip angle.

    ``fz`` normal load [N], ``stiffness`` cornering stiffness [N/rad] at that load, ``mu``
    friction coefficient [-]. Zero load or zero stiffness gives zero force; the magnitude never
    exceeds ``mu * fz``.
    """
    if fz <= 0.0 or stiffness <= 0.0:
        return 0.0
    mufz = mu * fz
    az = abs(tan_alpha)
    z_sl = 3.0 * mufz / stiffness
    if az >= z_sl:
        return -mufz if tan_alpha > 0.0 else mufz
    q = az / z_sl
    return -stiffness * tan_alpha * (1.0 - q + q * q / 3.0)


def tyre_force(alpha: float, fz: float, k0: float, fz0: float, mu: float,
               k2: float = DEFAULT_LOAD_DEGRESSION) -> float:
    """Lateral force [N] at slip angle ``alpha`` [rad] and load ``fz`` [N] (convenience wrapper).

    Combines :func:`load_dependent_stiffness` and :func:`fiala_force`.
    """
    return fiala_force(math.tan(alpha), fz, load_dependent_stiffness(k0, fz, fz0, k2), mu)
