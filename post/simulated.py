"""The simulated side of a comparison: what a run folder or a seed set says per cycle.

A :class:`Simulation` is a complete run folder (or a seed set, its runs'
mean with their spread) read into its test conditions, named as in the
measurement schema (:mod:`post.measurements`), and one row per processed
cycle of the quantities a measurement can hold. Strains and porosities are
fractions (compression positive), the resilient modulus is in MPa, cycles
are load-cycle numbers N.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from post import cyclic, measurements
from post.rundir import compute
from srmgen import runfolder
from srmgen.errors import InputError, require_range
from srmgen.runfolder import RunFolder

#: The quantities of metrics.json's cycle rows (strains and porosity).
QUANTITIES = measurements.DEFORMATION_QUANTITIES
#: Every quantity a run is compared in: those and the cyclic ones (:data:`CYCLIC_COLUMNS`).
ALL_QUANTITIES = measurements.QUANTITIES
#: The per-cycle columns of :func:`post.cyclic.cycle_table` (and of metrics.json rows that carry them)
#: behind the cyclic quantities, in the measurement schema's units.
CYCLIC_COLUMNS = {"resilient_modulus": "resilient_modulus_mpa", "damping_ratio": "damping_ratio"}
_RUN_FIELD = "run folder"
_RUN_ALLOWED = "a complete run folder made by srmgen run"


@dataclass(frozen=True)
class Simulation:
    """What a comparison needs of one complete run folder.

    Attributes
    ----------
    path : Path
    name : str
        The folder's name (unique per run, unlike the case name).
    conditions : dict
        The test conditions in the measurement schema's names
        (:data:`post.measurements.CONDITIONS`); None where the run does not say.
    cycles : pandas.DataFrame
        One row per processed cycle: ``cycle`` and the :data:`ALL_QUANTITIES`
        (fractions, the resilient modulus in MPa; NaN where the run has none,
        e.g. resilient strain at N = 0). For a seed set, the mean over its runs.
    spread : pandas.DataFrame or None
        For a seed set (:func:`seed_simulation`): per cycle, the standard
        deviation over the runs (columns as ``cycles``, plus ``runs``, how many
        have the cycle); None for one run.
    members : tuple of Simulation
        For a seed set, its complete runs; empty for one run.
    cell : str
        The cell type of the run (``[specimen] cell``: ``"cylinder"`` or
        ``"periodic"``); which accumulation laws ``auto`` may choose depends on it.
    """

    path: Path
    name: str
    conditions: dict
    cycles: pd.DataFrame
    spread: pd.DataFrame | None = None
    members: tuple = ()
    cell: str = "cylinder"

    @property
    def last_cycle(self) -> int:
        return int(self.cycles["cycle"].max())

    @property
    def replicates(self) -> tuple:
        """The runs behind the values: the seed set's members, or this run alone."""
        return self.members or (self,)


def simulation(run_dir) -> Simulation:
    """Read a complete run folder: its conditions and per-cycle quantities.

    The metrics come from ``metrics.json`` if the folder was post-processed,
    else from :func:`post.rundir.compute` (a few seconds per run, cached).
    The resilient modulus and damping ratio come from the metrics' rows
    where they carry them (:data:`CYCLIC_COLUMNS`), else from the run's
    ``history.txt`` (:func:`post.cyclic.cycle_table`).

    Raises
    ------
    InputError
        ``run folder``: not a directory, not a run folder, or not complete
        (a failed run is refused: its last cycles are not a test result).
    """
    if runfolder.is_seed_set(run_dir):
        return seed_simulation(run_dir)
    run = RunFolder.open(run_dir, states=("complete",))
    metrics = _metrics(str(run.path.resolve()), (run.path / runfolder.STATUS_FILE).stat().st_mtime_ns)
    rows = [{"cycle": row["cycle"], **{q: row.get(CYCLIC_COLUMNS.get(q, q)) for q in ALL_QUANTITIES}}
            for row in _cycles(metrics, run.path)]
    if not rows:
        raise InputError(_RUN_FIELD, f"{run.path} has no processed cycle", _RUN_ALLOWED)
    cycles = pd.DataFrame(rows).astype(float)
    if cycles[list(CYCLIC_COLUMNS)].isna().all().all():
        cycles = _with_cyclic(cycles, run)
    return Simulation(run.path, run.path.name, run_conditions(run), cycles, cell=run.spec.cell)


def seed_simulation(set_dir) -> Simulation:
    """A seed set (``srmgen run CASE --seeds N``) as one simulation: the mean over its complete runs per
    cycle, their standard deviation as :attr:`Simulation.spread`.

    Raises
    ------
    InputError
        ``seed set``: not one, or fewer than two complete runs (no spread).
    """
    found = runfolder.SeedSet.open(set_dir)
    members = tuple(simulation(r.run_dir) for r in found.complete)
    if len(members) < 2:
        raise InputError("seed set", f"{found.path} has {len(members)} complete run(s)",
                         ">= 2 complete runs (a spread needs two)")
    stacked = pd.concat([m.cycles for m in members], ignore_index=True)
    grouped = stacked.groupby("cycle")
    mean = grouped.mean().reset_index()
    spread = grouped.std(ddof=1).reset_index().assign(runs=grouped.size().to_numpy())
    return Simulation(found.path, found.path.name, members[0].conditions, mean, spread, members, members[0].cell)


def _with_cyclic(cycles: pd.DataFrame, run: RunFolder) -> pd.DataFrame:
    """``cycles`` with the cyclic quantities from the run's history (NaN for cycles it lacks).

    For metrics.json written before it carried them: the loops are read from the history.
    """
    frequency = run.spec.loading.frequency_hz
    if run.history is None or frequency is None:
        return cycles                                  # nothing to read the loops from: NaN, as before
    table = cyclic.cycle_table(run.history, frequency).set_index("N")
    out = cycles.copy()
    for quantity, column in CYCLIC_COLUMNS.items():
        out[quantity] = out["cycle"].map(table[column]).astype(float)
    return out


@functools.lru_cache(maxsize=64)
def _metrics(path: str, status_mtime_ns: int) -> dict:
    # Keyed on the status file's time too, so a resumed (rewritten) folder is read afresh.
    metrics_path = Path(path) / runfolder.METRICS_FILE
    return runfolder.read_json(metrics_path) if metrics_path.exists() else compute(path)


def _cycles(metrics: dict, path: Path) -> list[dict]:
    """``metrics.json``'s per-cycle rows, each with its cycle number and numbers (or null) for the quantities."""
    rows = metrics.get("cycles")
    number = (int, float)
    good = isinstance(rows, list) and all(
        isinstance(row, dict) and isinstance(row.get("cycle"), number) and not isinstance(row.get("cycle"), bool)
        and all(row.get(c) is None or isinstance(row.get(c), number)
                for c in (CYCLIC_COLUMNS.get(q, q) for q in ALL_QUANTITIES)) for row in rows)
    if not good:
        raise InputError(_RUN_FIELD, f"{path / runfolder.METRICS_FILE}: cycles is not a list of rows with a cycle "
                         "number", "cycles = [{cycle: N, porosity: ..., ...}], as srmgen post writes it")
    return rows


def run_conditions(run: RunFolder) -> dict:
    """A run's test conditions, named as in the measurement schema (the roller mode as the user named it)."""
    return spec_conditions(run.spec, run.roller_mode)


def spec_conditions(spec, mode: str | None = None) -> dict:
    """The test conditions of a case (:class:`srmgen.spec.CaseSpec`), as :func:`run_conditions` gives a run's.

    ``mode``: the roller mode as named (default: the case's own, if it names one).
    """
    load = spec.loading
    if mode is None and load.style.startswith("mode:"):
        mode = load.style.removeprefix("mode:")
    return {"frequency_hz": load.frequency_hz, "sigma3_kpa": load.sigma3_kpa, "sigma1_min_kpa": load.sigma1_min_kpa,
            "sigma1_max_kpa": load.sigma1_max_kpa, "mode": mode,
            "rock_content_percent": spec.rock_content_percent, "n0": spec.n0, "diameter_mm": spec.diameter_mm,
            "height_mm": spec.height_mm}



def synthetic_measurements(run_dir, series_id: str, noise_rel: float = 0.0, seed: int = 0,
                           quantities=QUANTITIES) -> pd.DataFrame:
    """A run's per-cycle quantities as a measurement table (tidy schema), with noise.

    For twin experiments: a model run stands in for a laboratory test. Each
    value gets Gaussian noise of ``noise_rel`` times its magnitude, which is
    also written as its ``uncertainty``. The run's conditions fill the
    condition columns, so the table matches runs of the same case. By
    default the strains and porosity (the twin experiments' evidence); pass
    :data:`ALL_QUANTITIES` for the cyclic moduli too.
    """
    require_range("noise_rel", noise_rel, 0.0, 1.0)
    sim = simulation(run_dir)
    rng = np.random.default_rng(seed)
    rows = []
    for q in quantities:
        known = sim.cycles[["cycle", q]].dropna()
        known = known[known["cycle"] > 0]          # the schema's cycles start at N > 0
        sd = noise_rel * known[q].abs().to_numpy()
        values = known[q].to_numpy() + rng.normal(0.0, 1.0, len(known)) * sd
        rows.append(pd.DataFrame({"series_id": series_id, "quantity": q, "cycle": known["cycle"].to_numpy(),
                                  "value": values, "unit": measurements.STORED_UNIT[q], "uncertainty": sd}))
    table = pd.concat(rows, ignore_index=True)
    for name in measurements.CONDITIONS:
        table[name] = sim.conditions.get(name)
    return table
