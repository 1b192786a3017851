"""A finished run folder for notebooks: ``srmgen.load_run(path)``.

The per-cycle metrics are those ``srmgen post`` wrote to ``metrics.json`` (read, not
recomputed, so a notebook shows the numbers of the report); the dumps are read when a
cycle's particles, contacts or wall contacts are asked for, as they can be large.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from . import runfolder
from .errors import InputError


@dataclass(frozen=True)
class Run:
    """One run folder's results as pandas tables.

    Attributes
    ----------
    path : Path
        The run folder.
    name : str
        The case name.
    status : str
        ``complete`` or ``failed``.
    metrics : pandas.DataFrame
        One row per post-processed cycle (index ``cycle``), the columns of
        ``metrics.json``'s ``cycles`` (``porosity``, ``coordination_number``,
        ``resilient_axial_strain``, ``plastic_axial_strain``, ... with units in
        their names; tensors such as ``fabric`` as nested lists).
    final : dict
        ``metrics.json``'s ``final``: the last cycle and the changes since cycle 0.
    summary : dict
        ``summary.json``: what the runner measured and decided.
    history : pandas.DataFrame or None
        ``history.txt`` (None if a failed run wrote none): the deck's samples of the loading (``step``, ``time_s``,
        ``cycle``, ``z_top_m``, ``sig_axial_pa``, ...).
    dumps : dict of int to dict of str to Path
        The dump files of each dumped cycle (``particles``, ``contacts``,
        ``wallcontacts``, ``mesh``).
    phases : dict of int to str
        Atom type -> phase (``stone``, ``lumpy``, ``soil`` ...), from the manifest.
    """

    path: Path
    name: str
    status: str
    metrics: pd.DataFrame
    final: dict
    summary: dict
    history: pd.DataFrame | None
    dumps: dict
    phases: dict

    @property
    def cycles(self) -> list[int]:
        """The cycles whose dumps the folder keeps."""
        return sorted(self.dumps)

    def particles(self, cycle: int) -> pd.DataFrame:
        """The particles at the end of ``cycle`` (``id type x y z radius vx ... fx ...``, m, m/s, N).

        A ``phase`` column names each particle's phase (:attr:`phases`).
        """
        table = self._snapshot(cycle, "particles").data.copy()
        table["phase"] = table["type"].map(self.phases)
        return table

    def contacts(self, cycle: int) -> pd.DataFrame:
        """The particle-particle contacts at the end of ``cycle`` (:func:`post.readers.contact_table`)."""
        from post.readers import contact_table

        return contact_table(self._snapshot(cycle, "contacts"))

    def walls(self, cycle: int) -> pd.DataFrame:
        """The particle-wall contacts at the end of ``cycle`` (``mesh_id tri_id particle_id fx ...``)."""
        from post.readers import contact_table

        return contact_table(self._snapshot(cycle, "wallcontacts"), wall=True)

    def _snapshot(self, cycle: int, kind: str):
        from post.readers import last_snapshot

        if cycle not in self.dumps:
            raise InputError("cycle", f"{cycle!r} has no dumps in {self.path}",
                             f"one of {', '.join(map(str, self.cycles)) or 'none'}")
        return last_snapshot(self.dumps[cycle][kind])


def load_run(path) -> Run:
    """Open a finished, post-processed run folder for analysis.

    Parameters
    ----------
    path : str or Path
        A run folder made by ``srmgen run`` and post-processed by ``srmgen post``
        (or ``srmgen report``).

    Returns
    -------
    Run

    Raises
    ------
    srmgen.errors.InputError
        Not a finished run folder, or one without ``metrics.json`` (named, with the command that writes it).

    Examples
    --------
    >>> run = srmgen.load_run("runs/smoke-20261216-...")      # doctest: +SKIP
    >>> run.metrics[["porosity", "resilient_axial_strain"]]     # doctest: +SKIP
    >>> run.particles(run.cycles[-1]).groupby("phase").radius.describe()   # doctest: +SKIP
    """
    folder = runfolder.RunFolder.open(path)
    metrics = folder.metrics
    if metrics is None:
        raise InputError("run folder", f"{folder.path / runfolder.METRICS_FILE} is missing",
                         f"a post-processed run folder: srmgen post {folder.path}")
    try:
        table = pd.DataFrame(metrics["cycles"]).set_index("cycle")
        final = metrics["final"]
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError("run folder", f"{folder.path / runfolder.METRICS_FILE}: no per-cycle table ({exc})",
                         "metrics.json as srmgen post writes it") from None
    phases = {int(t["atom_type"]): t["phase"] for t in folder.manifest.get("atom_types", [])}
    return Run(path=folder.path, name=folder.name, status=folder.status["status"], metrics=table,
               final=final, summary=folder.summary, history=folder.history, dumps=folder.dumps,
               phases=phases)
