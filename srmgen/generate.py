"""Case spec to a run folder: deck, meshes, resolved spec and manifest.

Everything a rerun needs is inside the folder: ``case.toml`` is the
user's file as given, ``case.resolved.toml`` the same case made
self-contained (inline gradation, explicit stresses), from which
``srmgen generate`` writes a byte-identical deck.
"""
from __future__ import annotations

import getpass
import platform
import sys
from dataclasses import asdict
from pathlib import Path

import tomli_w

from . import __version__, deck, deckplan, liggghts, runfolder, specimen
from .inputfiles import read_text
from .particlekinds import PARTICLE_KINDS
from .resolve import ResolvedCase, resolve
from .spec import CaseSpec, load_spec, to_input_dict

RUNS_ROOT = Path("runs")


def _loading_axial_servo(plan: deckplan.Plan) -> dict:
    """The platen's gains during the loading, as the manifest records them: the plan's, with a
    gain schedule's speed cap and the schedule itself where it has one."""
    gains = asdict(plan.axial_servo)
    if plan.axial_schedule is not None:
        gains.update(vel_max_m_s=plan.axial_schedule.vel_max_m_s, schedule=asdict(plan.axial_schedule))
    return gains


def srmgen_version() -> str:
    # the package's own version, not the installed distribution's: a checkout on PYTHONPATH may differ from it
    return __version__


def manifest(case: ResolvedCase, source: Path, folder: Path, deck_files: list[Path]) -> dict:
    """What a rerun needs to know, with a hash of every input file."""
    spec = case.spec
    inputs = [runfolder.ORIGINAL_SPEC, runfolder.RESOLVED_SPEC, *(str(p.relative_to(folder)) for p in deck_files)]
    try:
        lig_version = liggghts.version()
    except liggghts.LiggghtsNotFound:
        lig_version = "not installed"
    return {
        "case": spec.name,
        "cycles": spec.cycles,
        "source_spec": str(source),
        "gradation_source": spec.gradation_source,
        "seeds": {"case": spec.seed},
        "srmgen_version": srmgen_version(),
        "liggghts_version": lig_version,
        "python": sys.version.split()[0],
        "host": platform.node(),
        "user": getpass.getuser(),
        "command": sys.argv,
        "created": runfolder.now_iso(),
        "input_hashes": runfolder.file_hashes(folder, inputs),
        "deck": deck.DECK_NAME,
        "particles": case.design.particles,
        "coarse_graining": case.design.coarse_graining,
        "timestep": asdict(case.timestep),
        # the platen's speed limit (the cylinder's; the periodic cell's platen is its own plan's)
        **({"axial_servo": _loading_axial_servo(deckplan.plan(case.inputs))} if case.spec.cell == "cylinder" else {}),
        "preparation_key": deck.preparation_key(case.inputs),
        **({"inertia": asdict(case.inertia)} if case.inertia else {}),
        # solid volume per sphere volume of each atom type (clump spheres overlap)
        "atom_types": [{"atom_type": pc.atom_type, "phase": pc.phase, "kind": pc.kind,
                        "volume_factor": float(pc.params.get("overlap_factor", 1.0)),
                        "spheres_per_particle": float(PARTICLE_KINDS[pc.kind].spheres_per_particle(pc))}
                       for pc in case.inputs.particle_classes],
        "design": {"classes": [asdict(c) for c in case.design.classes],
                   "rock_content_percent": case.design.rock_content_percent,
                   "solid_volume_m3": case.design.solid_volume_m3,
                   "specimen_volume_m3": case.design.specimen_volume_m3,
                   # the sieve curve the classes were drawn from (oversize substituted, rock content set)
                   "target_curve": specimen.model_curve(case.spec).to_dict()},
    }


def write_case(case: ResolvedCase, source_text: str, source: Path, folder: Path) -> list[Path]:
    """Write the whole run folder content into ``folder`` (which must be empty)."""
    (folder / runfolder.ORIGINAL_SPEC).write_text(source_text)
    (folder / runfolder.RESOLVED_SPEC).write_text(tomli_w.dumps(to_input_dict(case.spec)))
    deck_files = deck.write_deck(case.inputs, folder)
    # made here rather than by the deck's `shell mkdir` (mode 0750 whatever the umask)
    for name in (runfolder.DUMPS_DIR, runfolder.RESTART_DIR):
        (folder / name).mkdir(mode=runfolder.DIR_MODE, exist_ok=True)
    (folder / runfolder.LOCK_FILE).touch(mode=runfolder.FILE_MODE)
    runfolder.write_json_atomic(folder / runfolder.MANIFEST_FILE, manifest(case, source, folder, deck_files))
    runfolder.set_status(folder, "generated")
    return deck_files


def generate(case_path: str | Path, out: str | Path | None = None, runs_root: Path = RUNS_ROOT) -> Path:
    """Check the case, resolve it and write a new run folder; returns its path."""
    case_path = Path(case_path)
    spec: CaseSpec = load_spec(case_path)
    case = resolve(spec)
    destination = Path(out) if out else runfolder.default_run_dir(runs_root, spec.name)
    with runfolder.Staging(destination) as staging:
        write_case(case, read_text(case_path, "case", "a UTF-8 TOML case file"), case_path, staging.path)
        return staging.commit()
