"""Case specs: one TOML file per case, checked field by field.

A case names its material (gradation, rock content, initial porosity),
its loading (a roller mode, roller-style stresses, or lab-style confining
stress plus cyclic amplitude), the specimen, the resolution and the seed.
Every key is known: an unknown key, a wrong type or a value out of range
is an :class:`~srmgen.errors.InputError` naming the dotted key.

Loading styles (all resolve to a frequency, sigma3 and the band
[sigma1_min, sigma1_max] in which the axial stress cycles sinusoidally)::

    [loading]                          # 1. roller mode (Table 2)
    mode = "strong"                    #    sigma1 cycles sigma3 .. sigma_p
    [loading]                          # 2. roller-style stresses
    frequency_hz = 29
    sigma1_kpa = 781                   #    peak axial stress
    sigma3_kpa = 260
    [loading]                          # 3. lab style
    frequency_hz = 5
    confining_kpa = 200
    axial_amplitude_kpa = 200          #    sinusoid amplitude: sigma1 = sigma3 .. sigma3 + 2 * amplitude

``sigma1_min_kpa`` may be given in styles 2 and 3 (default: sigma3, the
isotropic state, so the platen never pulls).

``kind = "cyclic"`` (the default) is any of the above; ``kind = "monotonic"``
is a drained strain-controlled compression at constant sigma3, the test that
measures what a particle model can carry (peak and residual friction angle)::

    [loading]                          # 4. monotonic
    kind = "monotonic"
    confining_kpa = 50                 #    (or sigma3_kpa)
    axial_strain_percent = 12          #    default 12, in [1, 30]
    strain_rate_per_s = 0.1            #    default 0.1; quasi-static is checked when resolved

A monotonic case has no ``cycles``: the compression runs in stages of at most
:data:`MONOTONIC_STAGE_PERCENT` % axial strain, and each stage takes the place
of a cycle in the run folder (history ``cycle`` column, dumps, restarts), so
the deck's stage "frequency" is ``strain_rate_per_s`` over the stage strain.

The contact properties are the study's Table 8 (``srmgen.contact.TABLE8``); a
material that is not the study's soil-rock mixture (railway ballast, a sand) sets its
own rows, each key optional (the others keep Table 8's)::

    [contact.stone_stone]              # soil_soil, soil_stone, stone_stone, soil_wall, stone_wall
    friction = 0.8                     #    Coulomb friction coefficient, [0, 10]
    e_mpa = 20                         #    effective modulus E*, MPa, (0, 1e6]
    k_ratio = 3.5                      #    kn / ks, (0, 100]

The time step is the stability criterion's limit over a margin, 2 in the
cylinder and 1 in the periodic cell unless ``[resolution] timestep_margin``
(in [1, 100]) says otherwise; ``timestep_s`` fixes it instead (not both). A
margin below the cell's default belongs to a case whose response was checked
at half that step (``benchmarks/bench_cycles.py --dt-check``).
``[resolution] prep_stiffness_scale`` (in (0, 1]) prepares the specimen at that fraction of the
contact stiffness and loads it at the full one (stiff stone contacts whose preparation would
crawl at the servos' damping limit; the cylinder cell with Hooke contacts only).

A few limits depend on the whole case and are checked when it is resolved,
still before anything is written: ``resolution.timestep_s`` and a low
``loading.frequency_hz`` against what the deck can run
(:func:`srmgen.resolve.check_deck_limits`), ``resolution.min_particle_mm``
against the model gradation's largest particle (:mod:`srmgen.specimen`).
The name is plain ASCII (the deck is written as ASCII) of at most
:data:`NAME_MAX` characters.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from . import effects as effect_library
from . import gradation, inputfiles, roller
from .errors import InputError, plain, require_range
from .resources import DECKS_DIR

PRESETS = ("smoke", "lab", "custom")
PRESET_DEFAULTS = {
    # a few hundred particles, two cycles: the whole pipeline in well under a minute
    "smoke": {"target_particles": 400, "cycles": 2},
    # the study's particle classes at full scale (fines < 0.5 mm given to 1..5 mm)
    "lab": {"coarse_graining": 1.0, "cycles": 50},
    "custom": {},
}


@dataclass(frozen=True)
class Loading:
    frequency_hz: float
    sigma3_kpa: float
    sigma1_min_kpa: float
    sigma1_max_kpa: float
    style: str                 # "mode:strong", "roller", "lab", "monotonic"
    kind: str = "cyclic"       # "monotonic": strain-controlled compression at constant sigma3
    axial_strain_percent: float | None = None   # monotonic only: the compression's end
    strain_rate_per_s: float | None = None      # monotonic only: axial strain rate

    @property
    def amplitude_kpa(self) -> float:
        return 0.5 * (self.sigma1_max_kpa - self.sigma1_min_kpa)

    @property
    def monotonic(self) -> bool:
        return self.kind == "monotonic"


@dataclass(frozen=True)
class Resolution:
    preset: str
    target_particles: int | None = None
    coarse_graining: float | None = None
    min_particle_mm: float | None = None
    timestep_s: float | None = None
    timestep_margin: float | None = None   # None: the cell's (srmgen.resolve.timestep_safety)
    density_scale: float | None = None     # None: 1 (srmgen.densityscale)
    prep_stiffness_scale: float | None = None  # None: 1 (prepared at the loading's contacts; srmgen.deckplan.Stiffening)


@dataclass(frozen=True)
class CaseSpec:
    name: str
    seed: int
    cycles: int
    rock_content_percent: float
    n0: float
    density_kg_m3: float
    max_size_mm: float
    gradation: gradation.Gradation
    gradation_source: str
    loading: Loading
    diameter_mm: float
    height_mm: float
    resolution: Resolution
    dump_cycles: tuple[int, ...] = ()
    effects: tuple[str, ...] = ()
    effect_parameters: dict = field(default_factory=dict)
    cell: str = "cylinder"     # "periodic": x, y periodic, no lateral wall (srmgen.periodic)
    snapshots: str | tuple[int, ...] = "auto"   # cycles with full dumps: "auto", "all", "log" or a list
    contact: dict = field(default_factory=dict)   # Table 8 rows the case sets: {"stone_stone": {"friction": 0.8}}

    def snapshot_cycles(self) -> tuple[int, ...]:
        """The cycles whose end gets full particle, contact, wall and mesh dumps: always 0 (the
        prepared specimen) and the last; in between every cycle (``"all"``, and ``"auto"`` up to
        :data:`ALL_SNAPSHOTS_UP_TO` cycles), 1-2-5 per decade (``"log"``, ``"auto"`` beyond), or
        the listed ones. The per-cycle history is written every cycle whatever this says."""
        n = self.cycles
        if isinstance(self.snapshots, tuple):
            chosen = set(self.snapshots)
        elif self.snapshots == "all" or (self.snapshots == "auto" and n <= ALL_SNAPSHOTS_UP_TO):
            chosen = set(range(1, n + 1))
        else:
            chosen = {m * 10 ** e for e in range(len(str(n))) for m in (1, 2, 5)}
        return tuple(sorted({0, n} | {c for c in chosen if 1 <= c <= n}))

    def to_dict(self) -> dict:
        """Fully resolved spec as plain data (TOML/JSON writable), defaults filled in."""
        data = asdict(self)
        data["gradation"] = self.gradation.to_dict()
        data["resolution"] = {k: v for k, v in asdict(self.resolution).items() if v is not None}
        data["dump_cycles"] = list(self.dump_cycles)
        data["effects"] = list(self.effects)
        data["snapshots"] = self.snapshots if isinstance(self.snapshots, str) else list(self.snapshots)
        if not self.loading.monotonic:    # cyclic specs' data stay as they were before the monotonic kind
            for key in MONOTONIC_ONLY_FIELDS:
                del data["loading"][key]
        if not self.contact:              # likewise for specs on Table 8 alone
            del data["contact"]
        return data


TOP_KEYS = {"name", "seed", "cycles", "effects", "material", "loading", "specimen", "resolution", "output",
            "effect_parameters", "contact"}
#: The ``[contact.<row>]`` tables a case may set: the rows of Table 8, named by their two phases
#: (:func:`srmgen.contact.with_rows` puts them into the table).
CONTACT_ROWS = ("soil_soil", "soil_stone", "stone_stone", "soil_wall", "stone_wall")
#: Each row's keys and their allowed ranges: (low, high, low end open).
CONTACT_FIELDS = {"e_mpa": (0.0, 1e6, True), "k_ratio": (0.0, 100.0, True), "friction": (0.0, 10.0, False),
                  "damping_ratio": (0.0, 1.0, True)}
MATERIAL_KEYS = {"gradation", "rock_content_percent", "n0", "density_kg_m3", "max_size_mm"}
LOADING_KEYS = {"mode", "frequency_hz", "sigma1_kpa", "sigma3_kpa", "confining_kpa", "axial_amplitude_kpa",
                "sigma1_min_kpa", "kind", "axial_strain_percent", "strain_rate_per_s"}
LOADING_KINDS = ("cyclic", "monotonic")
#: The loading keys a monotonic case takes (sigma3 as either name); the others are the cyclic styles'.
MONOTONIC_KEYS = {"kind", "sigma3_kpa", "confining_kpa", "axial_strain_percent", "strain_rate_per_s"}
MONOTONIC_ONLY_FIELDS = ("kind", "axial_strain_percent", "strain_rate_per_s")
#: Axial strain range of a monotonic compression, percent: 10 % and more reaches the critical
#: state of a granular packing; 1 % is allowed for short checks (the residual is then not one).
AXIAL_STRAIN_PERCENT_RANGE = (1.0, 30.0)
AXIAL_STRAIN_PERCENT_DEFAULT = 12.0
#: Strain rate range (1/s) taken by the spec; whether a rate is quasi-static depends on the
#: particles and sigma3 (the inertial number, srmgen.resolve.check_quasi_static).
STRAIN_RATE_RANGE = (0.0, 10.0)
STRAIN_RATE_DEFAULT = 0.1
#: A monotonic compression runs in stages of at most this axial strain (percent), one per "cycle".
MONOTONIC_STAGE_PERCENT = 1.0
SPECIMEN_KEYS = {"diameter_mm", "height_mm", "cell"}
CELLS = ("cylinder", "periodic")
RESOLUTION_KEYS = {"preset", "target_particles", "coarse_graining", "min_particle_mm", "timestep_s", "timestep_margin",
                   "density_scale", "prep_stiffness_scale"}
OUTPUT_KEYS = {"dump_cycles", "snapshot_cycles"}
SNAPSHOT_STYLES = ("auto", "all", "log")
#: "auto" snapshots every cycle up to this many cycles, 1-2-5 per decade beyond.
ALL_SNAPSHOTS_UP_TO = 20
#: Case (and campaign) names become deck, file and folder names: plain ASCII, short enough for
#: a folder name with its time stamp appended.
NAME_CHARS = frozenset("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.")
NAME_MAX = 100


def _check_keys(table, allowed: set[str], where: str) -> dict:
    if not isinstance(table, dict):
        raise InputError(where or "spec", f"must be a table, got {type(table).__name__}", "a TOML table")
    unknown = sorted(set(table) - allowed)
    if unknown:
        prefix = f"{where}." if where else ""
        raise InputError(prefix + unknown[0], "unknown key", ", ".join(sorted(allowed)))
    return table


#: Random seeds LIGGGHTS takes (a C int).
SEED_RANGE = (1, 2**31 - 1)


def check_int(name: str, value, lo: int, hi: int) -> int:
    """An integer (not a float, not a bool) in ``[lo, hi]``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(name, f"{plain(value)} is not an integer", f"an integer in [{plain(lo)}, {plain(hi)}]")
    return int(require_range(name, value, lo, hi))


def _num(name: str, value, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
    # require_range refuses what is not a real number (a string "0.1", a bool) with the range
    return require_range(name, value, lo, hi, lo_open=lo_open, hi_open=hi_open)


def check_name(field_name: str, value, max_length: int = NAME_MAX) -> str:
    """A case or campaign name: ASCII (the deck is written as ASCII), usable in a folder name."""
    if not isinstance(value, str) or not 0 < len(value) <= max_length or not set(value) <= NAME_CHARS:
        raise InputError(field_name, f"{plain(value)} is not a plain name",
                         f"1 to {max_length} ASCII letters, digits, '-', '_', '.'")
    return value


def read_toml(path: str | Path, field: str) -> dict:
    """A TOML file as a mapping; InputError naming ``field`` (see :func:`srmgen.inputfiles.read_toml`)."""
    return inputfiles.read_toml(path, field)


def load_spec(path: str | Path) -> CaseSpec:
    """Read and check a case spec file. Relative gradation paths are relative to the file."""
    path = Path(path)
    data = inputfiles.read_toml(path, "case", "an existing .toml case file")
    data.setdefault("name", path.stem)
    return parse_spec(data, base_dir=path.parent)


def parse_spec(data: dict, base_dir: str | Path = ".") -> CaseSpec:
    """Check a spec given as a mapping (as read from TOML) and fill in defaults."""
    _check_keys(data, TOP_KEYS, "")
    name = check_name("name", data.get("name", "case"))

    resolution = _resolution(data.get("resolution", {}))
    preset = PRESET_DEFAULTS[resolution.preset]
    loading = _loading(data.get("loading", {}))
    if loading.monotonic:
        if "cycles" in data:
            raise InputError("cycles", "not used by a monotonic loading (its stages follow from "
                             "loading.axial_strain_percent)", "no cycles key with loading.kind = 'monotonic'")
        cycles = monotonic_stages(loading.axial_strain_percent)
    else:
        cycles = check_int("cycles", data.get("cycles", preset.get("cycles", 10)), 1, 100000)
    seed = check_int("seed", data.get("seed", 1), *SEED_RANGE)

    material = _check_keys(data.get("material", {}), MATERIAL_KEYS, "material")
    grad, source = _gradation(material.get("gradation", "gradation_jinan.toml"), Path(base_dir))
    rock = _num("material.rock_content_percent", material.get("rock_content_percent", 30.0), 0, 100)
    n0 = _num("material.n0", material.get("n0", 0.35), 0.1, 0.7)
    density = _num("material.density_kg_m3", material.get("density_kg_m3", 2650.0), 500, 10000)
    max_size = _num("material.max_size_mm", material.get("max_size_mm", gradation.INSTRUMENT_MAX_MM), 5, 1000,
                    lo_open=True)

    specimen = _check_keys(data.get("specimen", {}), SPECIMEN_KEYS, "specimen")
    diameter = _num("specimen.diameter_mm", specimen.get("diameter_mm", 100.0), 10, 1000)
    height = _num("specimen.height_mm", specimen.get("height_mm", 200.0), 10, 2000)
    cell = specimen.get("cell", "cylinder")
    if cell not in CELLS:
        raise InputError("specimen.cell", f"{cell!r} is not a cell type", ", ".join(CELLS))
    if max_size > diameter / 2:
        raise InputError("material.max_size_mm", f"{plain(max_size)} mm is more than half the specimen diameter",
                         f"<= {plain(diameter / 2)} mm")

    output = _check_keys(data.get("output", {}), OUTPUT_KEYS, "output")
    dump_cycles = output.get("dump_cycles", [])
    if not isinstance(dump_cycles, list):
        raise InputError("output.dump_cycles", f"{plain(dump_cycles)} is not a list", f"cycle numbers in [1, {cycles}]")
    dump_cycles = tuple(sorted({check_int("output.dump_cycles", c, 1, cycles) for c in dump_cycles}))
    snapshots = _snapshots(output.get("snapshot_cycles", "auto"), cycles)

    effects = data.get("effects", [])
    params = data.get("effect_parameters", {})
    effect_library.check(effects, params)
    contact = _contact(data.get("contact", {}))

    return CaseSpec(
        name=name, seed=seed, cycles=cycles, rock_content_percent=rock, n0=n0, density_kg_m3=density,
        max_size_mm=max_size, gradation=grad, gradation_source=source,
        loading=loading, diameter_mm=diameter, height_mm=height,
        resolution=resolution, dump_cycles=dump_cycles, effects=tuple(effects), effect_parameters=params,
        cell=cell, snapshots=snapshots, contact=contact,
    )


def _contact(table) -> dict:
    """The case's own Table 8 rows, checked: ``{row: {key: value}}`` with rows and keys known."""
    rows = _check_keys(table, set(CONTACT_ROWS), "contact")
    checked = {}
    for row in sorted(rows):
        where = f"contact.{row}"
        values = _check_keys(rows[row], set(CONTACT_FIELDS), where)
        checked[row] = {key: _num(f"{where}.{key}", values[key], lo, hi, lo_open=lo_open)
                        for key, (lo, hi, lo_open) in CONTACT_FIELDS.items() if key in values}
    return {row: values for row, values in checked.items() if values}


def _snapshots(value, cycles: int) -> str | tuple[int, ...]:
    allowed = f"one of {', '.join(SNAPSHOT_STYLES)}, or a list of cycle numbers in [1, {cycles}]"
    if isinstance(value, str):
        if value not in SNAPSHOT_STYLES:
            raise InputError("output.snapshot_cycles", f"{plain(value)} is not a snapshot style", allowed)
        return value
    if not isinstance(value, list):
        raise InputError("output.snapshot_cycles", f"{plain(value)} is neither a style nor a list", allowed)
    return tuple(sorted({check_int("output.snapshot_cycles", c, 1, cycles) for c in value}))


def _gradation(value, base_dir: Path) -> tuple[gradation.Gradation, str]:
    if isinstance(value, dict):
        return gradation.from_table(value, "material.gradation"), "inline"
    if not isinstance(value, str):
        raise InputError("material.gradation", f"{plain(value)} is neither a file name nor a table",
                         "a .csv/.toml path or an inline table with size_mm and percent_passing")
    candidates = [base_dir / value, DECKS_DIR / value]
    for candidate in candidates:
        if candidate.is_file():
            return gradation.load(candidate), value
    raise InputError("material.gradation", f"file {value!r} not found next to the case or in decks/",
                     "an existing .csv or .toml file")


def monotonic_stages(axial_strain_percent: float) -> int:
    """Stages (run-folder "cycles") of a monotonic compression to ``axial_strain_percent``."""
    return max(1, math.ceil(axial_strain_percent / MONOTONIC_STAGE_PERCENT - 1e-9))


def _monotonic(table: dict) -> Loading:
    """A ``kind = "monotonic"`` loading table (keys already known to be loading keys)."""
    extra = sorted(set(table) - MONOTONIC_KEYS)
    if extra:
        raise InputError(f"loading.{extra[0]}", "not used by a monotonic loading",
                         ", ".join(sorted(MONOTONIC_KEYS)))
    given = sorted({"sigma3_kpa", "confining_kpa"} & set(table))
    if len(given) != 1:
        raise InputError("loading.confining_kpa", "missing" if not given else "given twice (as sigma3_kpa too)",
                         "one of confining_kpa, sigma3_kpa: a stress in kPa")
    sigma3 = _num(f"loading.{given[0]}", table[given[0]], 0, 1e5, lo_open=True)
    strain = _num("loading.axial_strain_percent", table.get("axial_strain_percent", AXIAL_STRAIN_PERCENT_DEFAULT),
                  *AXIAL_STRAIN_PERCENT_RANGE)
    rate = _num("loading.strain_rate_per_s", table.get("strain_rate_per_s", STRAIN_RATE_DEFAULT),
                *STRAIN_RATE_RANGE, lo_open=True)
    stage_strain = strain / 100.0 / monotonic_stages(strain)
    return Loading(rate / stage_strain, sigma3, sigma3, sigma3, "monotonic", kind="monotonic",
                   axial_strain_percent=strain, strain_rate_per_s=rate)


def _loading(table) -> Loading:
    table = _check_keys(table, LOADING_KEYS, "loading")
    kind = table.get("kind", "cyclic")
    if kind not in LOADING_KINDS:
        raise InputError("loading.kind", f"{plain(kind)} is not a loading kind", ", ".join(LOADING_KINDS))
    if kind == "monotonic":
        return _monotonic(table)
    table = {k: v for k, v in table.items() if k != "kind"}
    cyclic_only = sorted(set(MONOTONIC_ONLY_FIELDS) & set(table))
    if cyclic_only:
        raise InputError(f"loading.{cyclic_only[0]}", "only for loading.kind = 'monotonic'",
                         "a cyclic loading's keys: mode, frequency_hz, sigma1_kpa, sigma3_kpa, confining_kpa, "
                         "axial_amplitude_kpa, sigma1_min_kpa")
    if not table:
        raise InputError("loading", "missing", "mode = 'strong'|'weak', or frequency_hz with sigma1_kpa/"
                         "sigma3_kpa, or frequency_hz with confining_kpa/axial_amplitude_kpa")
    if "mode" in table:
        extra = sorted(set(table) - {"mode"})
        if extra:
            raise InputError(f"loading.{extra[0]}", "cannot be combined with loading.mode", "mode alone")
        if not isinstance(table["mode"], str):
            raise InputError("loading.mode", f"{plain(table['mode'])} is not a name", "strong or weak")
        try:
            stress = roller.stress(roller.mode(table["mode"]))
        except InputError as exc:
            raise InputError("loading.mode", exc.problem, exc.allowed) from None
        return Loading(stress.frequency_hz, stress.sigma3_kpa, stress.sigma3_kpa, stress.sigma_p_kpa,
                       f"mode:{table['mode']}")
    if "frequency_hz" not in table:
        raise InputError("loading.frequency_hz", "missing", "(0, 1000] Hz")
    frequency = _num("loading.frequency_hz", table["frequency_hz"], 0, 1000, lo_open=True)
    roller_style = {"sigma1_kpa", "sigma3_kpa"} & set(table)
    lab_style = {"confining_kpa", "axial_amplitude_kpa"} & set(table)
    if roller_style and lab_style:
        raise InputError(f"loading.{sorted(lab_style)[0]}", "mixes lab style with sigma1_kpa/sigma3_kpa",
                         "either sigma1_kpa + sigma3_kpa, or confining_kpa + axial_amplitude_kpa")
    if roller_style:
        for key in ("sigma1_kpa", "sigma3_kpa"):
            if key not in table:
                raise InputError(f"loading.{key}", "missing", "a stress in kPa")
        sigma3 = _num("loading.sigma3_kpa", table["sigma3_kpa"], 0, 1e5, lo_open=True)
        sigma1_max = _num("loading.sigma1_kpa", table["sigma1_kpa"], sigma3, 1e5, lo_open=True)
        style = "roller"
    elif lab_style:
        for key in ("confining_kpa", "axial_amplitude_kpa"):
            if key not in table:
                raise InputError(f"loading.{key}", "missing", "a stress in kPa")
        sigma3 = _num("loading.confining_kpa", table["confining_kpa"], 0, 1e5, lo_open=True)
        amplitude = _num("loading.axial_amplitude_kpa", table["axial_amplitude_kpa"], 0, 1e5, lo_open=True)
        sigma1_max = None
        style = "lab"
    else:
        raise InputError("loading", "no stresses given", "sigma1_kpa + sigma3_kpa, or confining_kpa + "
                         "axial_amplitude_kpa")
    sigma1_min = _num("loading.sigma1_min_kpa", table.get("sigma1_min_kpa", sigma3), sigma3, 1e5)
    if sigma1_max is None:
        sigma1_max = sigma1_min + 2.0 * amplitude
    if sigma1_max <= sigma1_min:
        raise InputError("loading.sigma1_min_kpa",
                         f"{plain(sigma1_min)} kPa is not below the peak {plain(sigma1_max)} kPa",
                         f"[{plain(sigma3)}, {plain(sigma1_max)})")
    return Loading(frequency, sigma3, sigma1_min, sigma1_max, style)


def _resolution(table) -> Resolution:
    table = _check_keys(table, RESOLUTION_KEYS, "resolution")
    explicit = {"target_particles", "coarse_graining", "min_particle_mm"} & set(table)
    preset = table.get("preset", "custom" if explicit else "smoke")
    if preset not in PRESETS:
        raise InputError("resolution.preset", f"unknown preset {plain(preset)}", ", ".join(PRESETS))
    if preset != "custom" and explicit:
        raise InputError(f"resolution.{sorted(explicit)[0]}", f"cannot be combined with preset {preset!r}",
                         "preset = 'custom' (or no preset) with explicit settings")
    defaults = PRESET_DEFAULTS[preset]
    target = table.get("target_particles", defaults.get("target_particles"))
    cg = table.get("coarse_graining", defaults.get("coarse_graining"))
    min_mm = table.get("min_particle_mm")
    if preset == "custom" and target is None and cg is None and min_mm is None:
        raise InputError("resolution", "custom resolution needs a setting",
                         "target_particles, coarse_graining or min_particle_mm")
    if target is not None and cg is not None:
        raise InputError("resolution.coarse_graining", "cannot be combined with target_particles",
                         "one of target_particles, coarse_graining")
    if "timestep_s" in table and "timestep_margin" in table:
        raise InputError("resolution.timestep_margin", "cannot be combined with timestep_s",
                         "one of timestep_s, timestep_margin")
    return Resolution(
        preset=preset,
        target_particles=None if target is None else check_int("resolution.target_particles", target, 10, 10_000_000),
        coarse_graining=None if cg is None else _num("resolution.coarse_graining", cg, 1, 100),
        min_particle_mm=None if min_mm is None else _num("resolution.min_particle_mm", min_mm, 0.05, 50,
                                                         lo_open=True),
        timestep_s=None if "timestep_s" not in table else _num("resolution.timestep_s", table["timestep_s"], 0,
                                                               1e-2, lo_open=True),
        timestep_margin=None if "timestep_margin" not in table else _num(
            "resolution.timestep_margin", table["timestep_margin"], 1, 100),
        density_scale=None if "density_scale" not in table else _num("resolution.density_scale",
                                                                     table["density_scale"], 1, 1000),
        prep_stiffness_scale=None if "prep_stiffness_scale" not in table else _num(
            "resolution.prep_stiffness_scale", table["prep_stiffness_scale"], 0, 1, lo_open=True),
    )


def to_input_dict(spec: CaseSpec) -> dict:
    """A self-contained input spec (inline gradation, explicit stresses) equal to ``spec``.

    Parsing it gives back the same :class:`CaseSpec` up to the preset name,
    so a run folder can regenerate its deck from its own copy.
    """
    res = {k: v for k, v in asdict(spec.resolution).items() if v is not None and k != "preset"}
    res["preset"] = "custom"
    load = spec.loading
    specimen = {"diameter_mm": spec.diameter_mm, "height_mm": spec.height_mm}
    if spec.cell != "cylinder":      # written only when set: cylinder folders' resolved specs stay as they were
        specimen["cell"] = spec.cell
    output = {"dump_cycles": list(spec.dump_cycles)}
    if load.monotonic:
        loading = {"kind": "monotonic", "sigma3_kpa": load.sigma3_kpa,
                   "axial_strain_percent": load.axial_strain_percent, "strain_rate_per_s": load.strain_rate_per_s}
    else:
        loading = {"frequency_hz": load.frequency_hz, "sigma3_kpa": load.sigma3_kpa,
                   "sigma1_kpa": load.sigma1_max_kpa, "sigma1_min_kpa": load.sigma1_min_kpa}
    if spec.snapshots != "auto":     # likewise
        output["snapshot_cycles"] = spec.snapshots if isinstance(spec.snapshots, str) else list(spec.snapshots)
    data = {
        "name": spec.name, "seed": spec.seed, "cycles": spec.cycles, "effects": list(spec.effects),
        "effect_parameters": spec.effect_parameters,
        "material": {"gradation": spec.gradation.to_dict(), "rock_content_percent": spec.rock_content_percent,
                     "n0": spec.n0, "density_kg_m3": spec.density_kg_m3, "max_size_mm": spec.max_size_mm},
        "loading": loading,
        "specimen": specimen,
        "resolution": res,
        "output": output,
    }
    if spec.contact:                 # written only when set, as the cell
        data["contact"] = spec.contact
    if load.monotonic:               # its stages follow from the strain
        del data["cycles"]
    return data
