"""Time step of an explicit DEM run with linear (Hooke) springs.

Criterion
---------
Velocity Verlet is stable while ``omega_max * dt < 2``, where ``omega_max``
is the highest eigenfrequency of the packing's stiffness matrix over its
mass matrix.  A single mass on one spring gives ``omega = sqrt(k/m)``
(the classic ``dt < 2*sqrt(m/k)``), but a particle in a dense packing sits
on ``Z`` springs whose neighbours move against it.  Gershgorin's theorem
bounds ``omega_max^2`` by the diagonal entry plus the absolute sum of the
off-diagonal entries of a row, which for equal neighbours is twice the
diagonal entry.  With contact normals spread evenly in 3-D (each Cartesian
direction gets a third of ``sum n n``):

* translation: diagonal ``Z (kn + 2 kt) / 3`` over ``m``, so
  ``omega_t^2 <= 2 Z (kn + 2 kt) / (3 m)``;
* rotation (tangential springs at lever arm ``r``, ``I = 2/5 m r^2``):
  diagonal ``2 Z kt r^2 / 3`` over ``I``, so
  ``omega_r^2 <= 4 Z kt / (3 * 0.4 m) = 10 Z kt / (3 m)``.

``dt_crit = 2 / omega_max`` with the lightest particle and the stiffest
contact.  ``Z = 6`` (a dense sphere packing) by default; walls add springs
like neighbours of infinite mass, which this bound already covers.

Check on this LIGGGHTS build (docs/liggghts-notes.md): a dense packing with
kn = 3e5 N/m, kt = kn and r = 3 mm (m = 3.0e-4 kg) was stable at 1e-5 s and
blew up at 3e-5 s; this criterion gives dt_crit = 1.41e-5 s for it (the
plain ``2 sqrt(m/k)`` would give 6.3e-5 s and wrongly call 3e-5 s safe).
The default safety factor 0.5 then picks 7.1e-6 s.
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
    mass_min_kg: float
    kn_max_n_per_m: float
    kt_max_n_per_m: float
    limited_by: str          # "translation" or "rotation"
    overridden: bool = False


def sphere_mass(radius_m: float, density_kg_m3: float) -> float:
    return density_kg_m3 * 4.0 / 3.0 * math.pi * radius_m ** 3


def critical_timestep(mass_min_kg: float, kn_max: float, kt_max: float,
                      coordination: float = 6.0) -> tuple[float, float, str]:
    """Return ``(dt_crit, omega_max, limiting_mode)``."""
    if mass_min_kg <= 0 or kn_max <= 0 or kt_max < 0 or coordination <= 0:
        raise ValueError("masses, stiffnesses and coordination must be positive")
    w_t2 = 2.0 * coordination * (kn_max + 2.0 * kt_max) / (3.0 * mass_min_kg)
    w_r2 = 10.0 * coordination * kt_max / (3.0 * mass_min_kg)
    mode = "translation" if w_t2 >= w_r2 else "rotation"
    omega = math.sqrt(max(w_t2, w_r2))
    return 2.0 / omega, omega, mode


def choose_timestep(mass_min_kg: float, kn_max: float, kt_max: float, *,
                    safety: float = 0.5, coordination: float = 6.0,
                    override_s: float | None = None) -> TimestepChoice:
    """Time step ``safety * dt_crit`` (or ``override_s``) with its margin."""
    if not 0 < safety <= 1:
        raise ValueError("safety must be in (0, 1]")
    dt_crit, omega, mode = critical_timestep(mass_min_kg, kn_max, kt_max, coordination)
    dt = override_s if override_s is not None else safety * dt_crit
    if dt <= 0:
        raise ValueError("time step must be positive")
    return TimestepChoice(
        dt_s=dt, dt_crit_s=dt_crit, margin=dt_crit / dt, omega_max_rad_s=omega,
        mass_min_kg=mass_min_kg, kn_max_n_per_m=kn_max, kt_max_n_per_m=kt_max,
        limited_by=mode, overridden=override_s is not None,
    )
