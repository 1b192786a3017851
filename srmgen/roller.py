"""Vibratory roller settings to the stresses of an equivalent triaxial test.

The drum's mean contact force, half the vibratory force amplitude plus the
drum's weight, spread over a rectangle of drum width by contact width, gives
the additional vertical stress under the drum (the study's Formula 12)::

    sigma_p = (0.5 * F0 + m_d * g) / (L * b)
    sigma_3 = K0 * sigma_p          (self-weight stress sigma_z neglected)

Which numbers are used, and why
-------------------------------
The study is not self-consistent (see ``shared/reference/paper.toml``):
its roller table gives a drum mass of 6500 kg and a contact width of
"about 15 cm", and its worked equations pair 29 Hz with 300 kN. Its
Table 2 (781/260 kPa strong, 615/205 kPa weak) is reproduced only with
m_d = 5500 kg, b = 0.155 m and strong = 410 kN at 29 Hz, weak = 300 kN at
35 Hz, which is also the physical pairing (strong vibration = larger
eccentric force at the lower frequency). Table 2 drives every later
simulation in the study, so these are the defaults here.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from .errors import InputError, require_range

GRAVITY_M_S2 = 9.8


@dataclass(frozen=True)
class Roller:
    """A vibratory roller setting.

    Attributes
    ----------
    force_kn : float
        Amplitude F0 of the vibratory (centrifugal) force, kN.
    frequency_hz : float
        Vibration frequency, Hz.
    drum_mass_kg : float
        Mass of the vibrating drum m_d, kg.
    drum_width_m : float
        Drum width L, m.
    contact_width_m : float
        Width b of the drum-soil contact strip, m.
    k0 : float
        Lateral earth pressure coefficient at rest.
    """

    force_kn: float
    frequency_hz: float
    drum_mass_kg: float = 5500.0
    drum_width_m: float = 2.14
    contact_width_m: float = 0.155
    k0: float = 1.0 / 3.0

    def __post_init__(self):
        require_range("force_kn", self.force_kn, 0, None, lo_open=True)
        require_range("frequency_hz", self.frequency_hz, 0, 1000, lo_open=True)
        require_range("drum_mass_kg", self.drum_mass_kg, 0, None)
        require_range("drum_width_m", self.drum_width_m, 0, None, lo_open=True)
        require_range("contact_width_m", self.contact_width_m, 0, None, lo_open=True)
        require_range("k0", self.k0, 0, 1, lo_open=True)


MODES = {
    "strong": Roller(force_kn=410.0, frequency_hz=29.0),
    "weak": Roller(force_kn=300.0, frequency_hz=35.0),
}


@dataclass(frozen=True)
class RollerStress:
    """Stresses of the equivalent triaxial test, kPa."""

    sigma_p_kpa: float
    sigma3_kpa: float
    frequency_hz: float


def mode(name: str, **drum) -> Roller:
    """The study's roller for ``name`` in ``{"strong", "weak"}``, with its drum optionally changed.

    Parameters
    ----------
    name : str
        ``"strong"`` or ``"weak"``: the mode's force F0 and frequency.
    **drum : float
        Other fields of :class:`Roller` (``drum_mass_kg``, ``drum_width_m``,
        ``contact_width_m``, ``k0``) in place of the study's; checked as a new setting is.
    """
    try:
        setting = MODES[name]
    except KeyError:
        raise InputError("mode", f"unknown mode {name!r}", " or ".join(MODES)) from None
    return replace(setting, **drum)


def stress(roller: Roller) -> RollerStress:
    """Additional stress sigma_p and confining stress sigma_3 under the drum.

    Parameters
    ----------
    roller : Roller

    Returns
    -------
    RollerStress
        ``sigma_p_kpa`` and ``sigma3_kpa`` in kPa.
    """
    force_n = 0.5 * roller.force_kn * 1e3 + roller.drum_mass_kg * GRAVITY_M_S2
    sigma_p_pa = force_n / (roller.drum_width_m * roller.contact_width_m)
    return RollerStress(
        sigma_p_kpa=sigma_p_pa / 1e3,
        sigma3_kpa=roller.k0 * sigma_p_pa / 1e3,
        frequency_hz=roller.frequency_hz,
    )
