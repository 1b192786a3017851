"""Time step of an explicit DEM run with linear (Hooke) springs and dashpots.

Criterion
---------
Velocity Verlet is stable while ``omega_max * dt < 2 (sqrt(1 + zeta^2) - zeta)``
(the central-difference limit of a damped oscillator, damping ratio
``zeta`` of the fastest mode).  A single mass on one spring gives
``omega = sqrt(k/m)``, but a particle in a dense packing sits on ``Z``
springs whose neighbours move against it.  Gershgorin's theorem bounds
``omega_max^2`` by the diagonal entry plus the absolute sum of the
off-diagonal entries of a row, which for equal neighbours is twice the
diagonal entry.  With contact normals spread evenly in 3-D (each Cartesian
direction gets a third of ``sum n n``):

* translation: ``omega_t^2 <= 2 Z (kn + 2 kt) / (3 m)``;
* rotation (tangential springs at lever arm ``r``, ``I = 2/5 m r^2``):
  ``omega_r^2 <= 10 Z kt / (3 m)``; a rolling spring ``kr = kt (l r)^2`` at
  every contact (EPSD2 in LIGGGHTS: ``kr = kt reff^2``, ``reff = r/2``
  between equal spheres, so ``l = 1/2``) adds ``l^2`` to both the diagonal
  and the partner's entry: ``omega_r^2 <= 10 Z kt (1 + l^2) / (3 m)``. (On a
  wall, ``reff = r`` but nothing moves against the grain: ``2 kt r^2``, the
  same row as the tangential spring's alone.)

The dashpots (``cn``, ``ct`` in N s/m) enter the same rows, so the damping
rate of each mode is bounded alike (``2 Z (cn + 2 ct)/(3 m)`` and
``10 Z ct/(3 m)``), and ``zeta = rate / (2 omega)``.  ``dt_crit`` is the
smaller of the two modes' limits, with the lightest particle and the
stiffest (most damped) contact; ``Z = 6`` by default.

Check on this LIGGGHTS build (docs/liggghts-notes.md): a dense packing of
r = 3 mm spheres (m = 3.0e-4 kg), kn = 3e5 N/m, zeta = 0.1 (gamman = 8944
1/s): with kt = kn its kinetic energy starts to grow between 1.0e-5 and
1.2e-5 s and atoms are lost at 3e-5 s (criterion: 1.04e-5 s); with
kt = kn/3 it stays quiet at 1.4e-5 s and grows at 1.6e-5 s (criterion:
1.45e-5 s).  The plain ``2 sqrt(m/k)`` (6.3e-5 s) would call all of these
safe.  The default safety factor 0.5 keeps a factor 2 from the onset.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TimestepChoice:
    dt_s: float              # the step to use
    dt_crit_s: float         # stability limit of the criterion
    margin: float            # dt_crit / dt  (> 1 is stable by the criterion)
    omega_max_rad_s: float
    zeta: float              # damping ratio of the limiting mode
    mass_min_kg: float
    kn_max_n_per_m: float
    kt_max_n_per_m: float
    limited_by: str          # "translation" or "rotation"
    overridden: bool = False


def sphere_mass(radius_m: float, density_kg_m3: float) -> float:
    return density_kg_m3 * 4.0 / 3.0 * math.pi * radius_m ** 3


def _limit(omega2: float, rate: float) -> tuple[float, float]:
    omega = math.sqrt(omega2)
    zeta = rate / (2.0 * omega)
    return 2.0 / omega * (math.sqrt(1.0 + zeta * zeta) - zeta), zeta


def critical_timestep(mass_min_kg: float, kn_max: float, kt_max: float,
                      cn_max: float = 0.0, ct_max: float = 0.0,
                      coordination: float = 6.0, rolling_lever: float = 0.0) -> tuple[float, float, float, str]:
    """Return ``(dt_crit, omega_max, zeta, limiting_mode)``.

    ``cn_max``/``ct_max``: largest normal/tangential dashpot in N s/m (for
    LIGGGHTS' relative damping, ``gamma * m_eff``); ``rolling_lever``: ``l`` of
    a rolling spring ``kt (l r)^2`` at every contact (0: none).
    """
    if mass_min_kg <= 0 or kn_max <= 0 or kt_max < 0 or coordination <= 0 or cn_max < 0 or ct_max < 0 \
            or rolling_lever < 0:
        raise ValueError("masses, stiffnesses, dashpots, coordination and lever must be positive")
    z, m = coordination, mass_min_kg
    w_t2 = 2.0 * z * (kn_max + 2.0 * kt_max) / (3.0 * m)
    dt_t, zeta_t = _limit(w_t2, 2.0 * z * (cn_max + 2.0 * ct_max) / (3.0 * m))
    if kt_max > 0:
        w_r2 = 10.0 * z * kt_max * (1.0 + rolling_lever ** 2) / (3.0 * m)
        dt_r, zeta_r = _limit(w_r2, 10.0 * z * ct_max / (3.0 * m))
    else:
        dt_r, zeta_r, w_r2 = math.inf, 0.0, 0.0
    if dt_t <= dt_r:
        return dt_t, math.sqrt(w_t2), zeta_t, "translation"
    return dt_r, math.sqrt(w_r2), zeta_r, "rotation"


def choose_timestep(mass_min_kg: float, kn_max: float, kt_max: float, *,
                    cn_max: float = 0.0, ct_max: float = 0.0,
                    safety: float = 0.5, coordination: float = 6.0, rolling_lever: float = 0.0,
                    override_s: float | None = None) -> TimestepChoice:
    """Time step ``safety * dt_crit`` (or ``override_s``) with its margin."""
    if not 0 < safety <= 1:
        raise ValueError("safety must be in (0, 1]")
    dt_crit, omega, zeta, mode = critical_timestep(mass_min_kg, kn_max, kt_max, cn_max, ct_max,
                                                   coordination, rolling_lever)
    dt = override_s if override_s is not None else safety * dt_crit
    if dt <= 0:
        raise ValueError("time step must be positive")
    return TimestepChoice(
        dt_s=dt, dt_crit_s=dt_crit, margin=dt_crit / dt, omega_max_rad_s=omega, zeta=zeta,
        mass_min_kg=mass_min_kg, kn_max_n_per_m=kn_max, kt_max_n_per_m=kt_max,
        limited_by=mode, overridden=override_s is not None,
    )
