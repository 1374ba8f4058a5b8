"""Contact-mechanics formulas shared by every backend (SPEC section 2).

One home for the effective moduli, the damping coefficient and the stability estimates, so the
Numba kernels, the LIGGGHTS script writer and the tests all use the same numbers.
All quantities are SI.
"""

from __future__ import annotations

import math

#: sqrt(5/6), the factor of the Hertz-Mindlin damping coefficients (as in LIGGGHTS ``hertz``).
SQRT_FIVE_SIXTHS = math.sqrt(5.0 / 6.0)

#: Moment-of-inertia factor of a solid sphere, I = INERTIA_FACTOR m r^2.
INERTIA_FACTOR = 0.4


def effective_youngs_modulus(y1: float, nu1: float, y2: float, nu2: float) -> float:
    """Effective Young's modulus ``Y*`` with ``1/Y* = (1-nu1^2)/Y1 + (1-nu2^2)/Y2``."""
    return 1.0 / ((1.0 - nu1 * nu1) / y1 + (1.0 - nu2 * nu2) / y2)


def effective_shear_modulus(y1: float, nu1: float, y2: float, nu2: float) -> float:
    """Effective shear modulus ``G*`` with ``1/G* = 2(2-nu1)(1+nu1)/Y1 + 2(2-nu2)(1+nu2)/Y2``."""
    return 1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / y1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / y2)


def damping_beta(restitution: float) -> float:
    """``beta = ln(e) / sqrt(ln(e)^2 + pi^2)``, with its limits made explicit.

    ``e = 1`` gives 0 (no damping); ``e -> 0`` gives the limit -1 instead of ``log(0)``.
    """
    if not 0.0 <= restitution <= 1.0:
        raise ValueError(f"restitution coefficient {restitution!r} is outside [0, 1]")
    if restitution == 0.0:
        return -1.0
    log_e = math.log(restitution)
    return log_e / math.sqrt(log_e * log_e + math.pi * math.pi)


def effective_radius(r1: float, r2: float | None) -> float:
    """``R*`` with ``1/R* = 1/R1 + 1/R2``; ``r2=None`` is a wall (infinite radius)."""
    return r1 if r2 is None else r1 * r2 / (r1 + r2)


def effective_mass(m1: float, m2: float | None) -> float:
    """``m*`` with ``1/m* = 1/m1 + 1/m2``; ``m2=None`` is a wall (infinite mass)."""
    return m1 if m2 is None else m1 * m2 / (m1 + m2)


def hertz_normal_force(youngs_eff: float, radius_eff: float, overlap: float) -> float:
    """Elastic Hertz normal force ``(4/3) Y* sqrt(R*) dn^(3/2)``."""
    return 4.0 / 3.0 * youngs_eff * math.sqrt(radius_eff) * overlap ** 1.5


def hertz_static_overlap(youngs_eff: float, radius_eff: float, load: float) -> float:
    """Overlap at which the Hertz force balances ``load``: ``(3 F / (4 Y* sqrt(R*)))^(2/3)``."""
    return (3.0 * load / (4.0 * youngs_eff * math.sqrt(radius_eff))) ** (2.0 / 3.0)


def hertz_peak_overlap(youngs_eff: float, radius_eff: float, mass_eff: float, speed: float) -> float:
    """Largest overlap of an undamped Hertz impact at normal approach ``speed``."""
    return (15.0 * mass_eff * speed ** 2 / (16.0 * youngs_eff * math.sqrt(radius_eff))) ** 0.4


def hertz_contact_time(youngs_eff: float, radius_eff: float, mass_eff: float, speed: float) -> float:
    """Duration of an undamped Hertz impact at normal approach ``speed``.

    ``t_c = 2.943 (dmax / v)`` with the peak overlap ``dmax``: the closed form
    ``t_c = 2 * dmax / v * integral_0^1 dx / sqrt(1 - x^(5/2))`` (the integral is 1.4716).
    """
    if speed <= 0.0:
        raise ValueError(f"impact speed {speed!r} must be positive")
    return 2.0 * _HERTZ_TIME_INTEGRAL * hertz_peak_overlap(youngs_eff, radius_eff, mass_eff, speed) / speed


# integral_0^1 (1 - x^(5/2))^(-1/2) dx = sqrt(pi) Gamma(7/5) / Gamma(9/10)
_HERTZ_TIME_INTEGRAL = math.sqrt(math.pi) * math.gamma(1.4) / math.gamma(0.9)


def rayleigh_time_step(radius: float, density: float, youngs: float, poisson: float) -> float:
    """Rayleigh time step ``pi R sqrt(rho/G) / (0.1631 nu + 0.8766)`` with ``G = Y / (2(1+nu))``."""
    shear = youngs / (2.0 * (1.0 + poisson))
    return math.pi * radius * math.sqrt(density / shear) / (0.1631 * poisson + 0.8766)


def normal_damping_coefficient(beta: float, youngs_eff: float, radius_eff: float,
                               mass_eff: float, overlap: float) -> float:
    """Positive normal damping coefficient ``-2 sqrt(5/6) beta sqrt(S_n m*)``."""
    sn = 2.0 * youngs_eff * math.sqrt(radius_eff * overlap)
    return -2.0 * SQRT_FIVE_SIXTHS * beta * math.sqrt(sn * mass_eff)


def sphere_mass(radius: float, density: float) -> float:
    """Mass of a solid sphere."""
    return density * 4.0 / 3.0 * math.pi * radius ** 3
