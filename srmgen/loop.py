"""The revision loop: diagnose, add the winner, calibrate it, diagnose again.

One diagnosis names the effect to add first (:mod:`srmgen.diagnose`); its
parameter is fitted (:mod:`srmgen.calibrate`, starting from the value the
diagnosis found most likely); the calibrated case is the model of the next
round, whose baseline then carries that effect. The loop stops when *none*
wins or after ``max_effects`` rounds. Each round works in its own folder
under the work folder, so a round's runs are reused when the loop is asked
again.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from . import calibrate as calibration, diagnose as diagnosis
from .errors import InputError
from .spec import load_spec


@dataclass(frozen=True)
class Round:
    case_file: Path
    diagnosis: diagnosis.Diagnosis
    calibration: calibration.Calibration | None

    def to_json(self) -> dict:
        return {"case_file": str(self.case_file), "diagnosis": self.diagnosis.to_json(),
                "calibration": None if self.calibration is None else self.calibration.to_json()}


@dataclass(frozen=True)
class Revisions:
    rounds: tuple[Round, ...]
    case_file: Path              # the model after the last round

    @property
    def found(self) -> list[dict]:
        """The effects added, in order, with their calibrated parameter."""
        return [{"effect": r.calibration.effect, "parameter": r.calibration.parameter, "value": r.calibration.value}
                for r in self.rounds if r.calibration is not None]

    def to_json(self) -> dict:
        return {"found": self.found, "case_file": str(self.case_file), "rounds": [r.to_json() for r in self.rounds]}


def diagnose_loop(meas_csv, case_path, max_effects: int = 2, effects=None, work_dir=None,
                  calibrate_runs: int = 4, **options) -> Revisions:
    """Up to ``max_effects`` rounds of diagnose - calibrate.

    ``options`` go to both :func:`srmgen.diagnose.diagnose` and
    :func:`srmgen.calibrate.calibrate` (``np``, ``workers``, ``replicates``,
    ``series``, ``quantities``); ``calibrate_runs`` is each calibration's
    ``max_runs``.
    """
    if not 1 <= max_effects <= 5:
        raise InputError("--max-effects", f"{max_effects}", "1..5")
    spec = load_spec(case_path)
    work = Path(work_dir or diagnosis.work_dir_for(spec))
    case, rounds = Path(case_path), []
    diagnose_only = {k: options.pop(k) for k in ("signature_seeds", "pairs") if k in options}
    for k in range(1, max_effects + 1):
        folder = work / f"round{k}"
        candidates = None if effects is None else [e for e in effects if e not in load_spec(case).effects]
        found = diagnosis.diagnose(meas_csv, case, effects=candidates, work_dir=folder, **options, **diagnose_only)
        if found.verdict == "none":
            rounds.append(Round(case, found, None))
            break
        start = found.best_parameters(found.verdict)
        fitted = calibration.calibrate(meas_csv, case, found.verdict, work_dir=folder, max_runs=calibrate_runs,
                                       out=work / f"round{k}-calibrated.toml", initial=next(iter(start.values()), None),
                                       **options)
        rounds.append(Round(case, found, fitted))
        case = fitted.case_file
    return Revisions(tuple(rounds), case)
