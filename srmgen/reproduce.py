"""The study's reproduction: run its campaign (resumably), keep the record, regenerate the trend table.

``reproduce()`` sweeps ``decks/campaigns/paper.toml`` into a work folder (continuing it when it
exists: :func:`srmgen.sweep.sweep` with ``resume``), copies what the trend table needs, and
nothing heavier, into the record folder (``runs/paper``: per run its case, resolved case,
manifest, status, summary and metrics, but no dumps, restarts or history) and writes the table
and figures there (:func:`post.trends.write_trends`). The record alone regenerates the table.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from . import runfolder
from .ensemble import CASES_DIR, RUNS_DIR
from .errors import InputError
from .sweep import CAMPAIGN_FILE, TABLE_CSV, TABLE_JSON, sweep

DEFAULT_CAMPAIGN = Path("decks/campaigns/paper.toml")
DEFAULT_WORK = Path("campaigns/paper")
DEFAULT_RECORD = Path("runs/paper")
RECORD_FILES = ("case.toml", runfolder.RESOLVED_SPEC, runfolder.MANIFEST_FILE, runfolder.STATUS_FILE,
                runfolder.SUMMARY_FILE, runfolder.METRICS_FILE)


def reproduce(campaign: str | Path = DEFAULT_CAMPAIGN, work: str | Path = DEFAULT_WORK,
              record: str | Path = DEFAULT_RECORD, workers: int | None = None, np: int = 1,
              executor: str = "local", scheduler: str | None = None, show_progress: bool = True) -> Path:
    """Run (or continue) the campaign in ``work``, export its record to ``record``, write the trend table.

    ``executor``, ``scheduler``, ``workers`` and ``np`` are :func:`srmgen.sweep.sweep`'s. Returns
    the path of the record's ``trends.md``.
    """
    from post.trends import write_trends

    campaign, work = Path(campaign), Path(work)
    if not campaign.is_file():
        raise InputError("CAMPAIGN", f"{campaign} not found", "a campaign .toml (default decks/campaigns/paper.toml, "
                                                              "from the repository's root)")
    result = sweep(campaign, executor=executor, workers=workers, np=np, scheduler=scheduler, out=work,
                   resume=(work / CAMPAIGN_FILE).is_file(), show_progress=show_progress)
    export_record(result.folder, Path(record))
    return write_trends(record)


def export_record(folder: Path, record: Path) -> Path:
    """Copy a campaign folder's tables, cases and each run's RECORD_FILES to ``record``, replacing it whole."""
    record.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{record.name}.partial-", dir=record.parent))
    try:
        for name in (CAMPAIGN_FILE, TABLE_CSV, TABLE_JSON):
            shutil.copy2(folder / name, staging / name)
        shutil.copytree(folder / CASES_DIR, staging / CASES_DIR)
        # the campaign's cases only: a run set aside by --resume (<case>.stopped-k) stays in the work folder
        cases = sorted(p for p in (folder / RUNS_DIR).iterdir() if (folder / CASES_DIR / f"{p.name}.toml").is_file())
        for run_dir in cases:
            target = staging / RUNS_DIR / run_dir.name
            target.mkdir(parents=True)
            for name in RECORD_FILES:
                if (run_dir / name).is_file():
                    shutil.copy2(run_dir / name, target / name)
        old = None
        if record.exists():
            old = record.with_name(f".{record.name}.old-{os.getpid()}")
            os.rename(record, old)
        os.rename(staging, record)
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        raise runfolder.Unwritable("--out", record, exc) from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return record
