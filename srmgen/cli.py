"""The ``srmgen`` command line: a thin layer over the library API.

Each subcommand is one unit: a :func:`command` registration (its name, summary
and example) on its handler, with the function declaring its arguments just
above. The handler calls one library function and hands the data, and its
short human-readable table, to :func:`_emit`, which prints one or, with
``--json`` (every command takes it), the other. Bad input ends with one line
naming the field and exit 2.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from . import __version__, contact, gradation, porosity, roller
from .errors import InputError
from .liggghts import LiggghtsNotFound

EXIT_BAD_INPUT = 2
#: ran, but the answer is no (diff(1)'s "files differ"): a verdict failed, two runs' outputs differ
EXIT_NO = 1


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line naming the argument and what it takes, exit status 2.

    argparse's own messages (``argument --n0: invalid float value: 'x'``,
    ``the following arguments are required: --n0``) are reworded into the
    :class:`InputError` form ``FIELD: problem (allowed: ...)``: the field
    is the argument, the allowed part comes from the argument's definition
    (its choices, its type, its count of values, its help).
    """

    #: subcommand name -> parser, and the namespace attribute that holds the chosen one (set by build_parser)
    subcommands: dict | None = None
    subcommand_dest: str | None = None

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def parse_args(self, args=None, namespace=None):
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            chosen = self._chosen(parsed)
            options = sorted({o for a in chosen._actions for o in a.option_strings if o.startswith("--")})
            raise InputError(extras[0], f"unknown argument of {chosen.prog}", ", ".join(options) or "none")
        return parsed

    def _chosen(self, parsed) -> "Parser":
        """The innermost (sub)command parser that ``parsed`` went through."""
        parser = self
        while parser.subcommands and getattr(parsed, parser.subcommand_dest, None) in parser.subcommands:
            parser = parser.subcommands[getattr(parsed, parser.subcommand_dest)]
        return parser

    def _get_values(self, action, arg_strings):
        # argparse drops a lone "--" value, handing the option [] instead of a number
        if action.option_strings and action.nargs is None and arg_strings == ["--"]:
            raise argparse.ArgumentError(action, "expected one argument")
        return super()._get_values(action, arg_strings)

    def error(self, message):
        required = re.match(r"the following arguments are required: (.*)$", message)
        if required:
            names = required.group(1).split(", ")
            also = f" (also missing: {', '.join(names[1:])})" if len(names) > 1 else ""
            raise InputError(names[0], "missing" + also, self._allowed(self._action(names[0])))
        argument = re.match(r"argument ([^:]+): (.*)$", message)
        if argument:
            name = max(argument.group(1).split("/"), key=len)
            raise InputError(name, _reworded(argument.group(2)), self._allowed(self._action(name)))
        ambiguous = re.match(r"ambiguous option: (\S+) could match (.*)$", message)
        if ambiguous:
            raise InputError(ambiguous.group(1), "is ambiguous", f"one of {ambiguous.group(2)}")
        # the command itself as the field ("stress", "shapes show"); the prefix says "srmgen" already
        field = self.prog.removeprefix("srmgen").strip() or "arguments"
        raise InputError(field, message, f"the arguments `{self.prog} --help` lists")

    def _action(self, name: str):
        for action in self._actions:
            if name in action.option_strings or name in (action.dest, action.metavar):
                return action
        return None

    def _allowed(self, action) -> str:
        if action is None:
            return f"the arguments `{self.prog} --help` lists"
        if action.choices:
            return ", ".join(map(str, action.choices))
        kind = {float: "a number", int: "an integer"}.get(action.type, action.help or "a value")
        if isinstance(action.nargs, int) and isinstance(action.metavar, tuple):
            return f"{action.nargs} values {' '.join(action.metavar)}, each {kind}"
        return kind


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Help with each option's default (where it has one its help does not already state) and verbatim examples."""

    def _get_help_string(self, action):
        text = action.help or ""
        if (action.default not in (None, False, argparse.SUPPRESS) and "default" not in text
                and (action.option_strings or action.nargs in ("?", "*"))):
            value = f"{action.default:g}" if isinstance(action.default, float) else str(action.default)
            text += f" (default: {value.replace('%', '%%')})"
        return text


def _reworded(problem: str) -> str:
    """argparse's wording of a bad value, without the list of choices the allowed part gives."""
    bad_value = re.match(r"invalid (float|int|choice) value: (.*)$", problem) or \
        re.match(r"invalid (choice): (.*?)(?: \(choose from .*\))?$", problem)
    if bad_value:
        kind, value = bad_value.groups()
        return f"{value} is not " + {"float": "a number", "int": "an integer", "choice": "one of the choices"}[kind]
    return problem


def _strict(value):
    """``value`` with every NaN or infinity as None: JSON has no such numbers, and its readers refuse them."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_strict(v) for v in value]
    return value


def _print_json(data) -> None:
    """Print data as strictly valid JSON (no NaN); anything else JSON lacks (paths, dates) as text."""
    # round-trip through the encoder first, so numpy scalars and paths are plain values before the NaN check
    plain = json.loads(json.dumps(data, default=str))
    print(json.dumps(_strict(plain), indent=2, allow_nan=False))


def _emit(data, as_json: bool, lines: list[str]) -> None:
    """Print a command's data: as JSON with ``--json``, else as its text ``lines``."""
    if as_json:
        _print_json(data)
    else:
        print("\n".join(lines))


@dataclass(frozen=True)
class Command:
    """One subcommand: its line in ``srmgen --help``, its arguments and its handler.

    Attributes
    ----------
    name : str
        The word after ``srmgen`` (or after its group's word: ``shapes show``).
    summary : str
        One line, lower case and without a full stop: ``srmgen --help`` lists it, and the
        command's own ``--help`` opens with it as a sentence.
    example : str
        A command line that runs it, shown in its ``--help``.
    arguments : callable or None
        ``arguments(parser)`` declares the command's arguments; ``--json`` is added after them.
    run : callable or None
        ``run(args)`` does the work and returns the exit status; None for a group.
    subcommands : list of Command
        A group's commands, in ``--help`` order (empty for a command that runs).
    """

    name: str
    summary: str
    example: str
    arguments: Callable[[Parser], None] | None = None
    run: Callable[[argparse.Namespace], int] | None = None
    subcommands: list[Command] = field(default_factory=list)


#: the top-level commands, in the order they are registered below: the order of ``srmgen --help``
COMMANDS: list[Command] = []


def command(name: str, summary: str, example: str, arguments: Callable[[Parser], None] | None = None,
            group: list[Command] = COMMANDS):
    """Register the decorated handler as a command of ``group`` (default: the top level); see :class:`Command`."""
    def register(run):
        group.append(Command(name, summary, example, arguments, run))
        return run
    return register


def command_group(name: str, summary: str, example: str) -> list[Command]:
    """Register a top-level command whose subcommands do the work; the list to register them in."""
    COMMANDS.append(Command(name, summary, example))
    return COMMANDS[-1].subcommands


@command("doctor", "check LIGGGHTS, MPI and the styles the decks need", "srmgen doctor")
def cmd_doctor(args) -> int:
    from . import doctor

    checks = doctor.run_checks()
    missing = [c for c in checks if not c.ok]
    lines = []
    for c in checks:
        lines.append(f"[{'ok' if c.ok else 'MISSING'}] {c.name}: {c.found}")
        if c.fix:
            lines.append(f"        fix: {c.fix}")
    lines.append("all checks passed" if not missing else f"{len(missing)} check(s) failed")
    _emit([asdict(c) for c in checks], args.json, lines)
    return 0 if not missing else 1


def _gradation_arguments(p) -> None:
    p.add_argument("file", help="CSV (size_mm,percent_passing) or TOML sieve curve")
    p.add_argument("--rock-content", type=float, metavar="P",
                   help="rescale to this rock content, percent (default: the curve's own)")
    p.add_argument("--max-size-mm", type=float, default=gradation.INSTRUMENT_MAX_MM,
                   help="instrument maximum size for the equal-mass substitution, mm")


@command("gradation", "descriptors and model fractions of a sieve curve",
         "srmgen gradation decks/gradation_jinan.toml --rock-content 30", _gradation_arguments)
def cmd_gradation(args) -> int:
    grad = gradation.load(args.file)
    original = gradation.descriptors(grad)
    model = gradation.substitute_oversize(grad, max_mm=args.max_size_mm)
    if args.rock_content is not None:
        model = gradation.with_rock_content(model, args.rock_content)
    fractions = gradation.model_fractions(model)
    data = {
        **asdict(original),
        "model": {
            **asdict(gradation.descriptors(model)),
            "curve": model.to_dict(),
            "fractions": [asdict(f) for f in fractions],
            "phase_mass_percent": gradation.phase_mass_percent(fractions),
        },
    }
    lines = [
        f"gradation {args.file}",
        f"  D10 {original.d10_mm:.4g} mm  D30 {original.d30_mm:.4g} mm  D60 {original.d60_mm:.4g} mm",
        f"  Cu {original.cu:.4g}  Cc {original.cc:.4g}  dmax {original.dmax_mm:g} mm  "
        f"rock content {original.rock_content_percent:.2f} %",
        f"model curve (oversize > {args.max_size_mm:g} mm substituted"
        + (f", rock content {args.rock_content:g} %" if args.rock_content is not None else "") + "):",
        *(f"  {f.lower_mm:6.3g}-{f.upper_mm:<6.3g} mm {f.mass_percent:6.2f} %  {f.phase}" for f in fractions),
    ]
    _emit(data, args.json, lines)
    return 0


def _stress_arguments(p) -> None:
    p.add_argument("--mode", choices=sorted(roller.MODES), help="the study's strong or weak setting (F0, f)")
    p.add_argument("--force-kn", type=float, help="vibratory force amplitude F0, kN (default: from --mode)")
    p.add_argument("--frequency-hz", type=float, help="vibration frequency, Hz (default: from --mode)")
    defaults = roller.Roller(force_kn=1.0, frequency_hz=1.0)
    p.add_argument("--drum-mass-kg", type=float, default=defaults.drum_mass_kg, help="drum mass, kg")
    p.add_argument("--drum-width-m", type=float, default=defaults.drum_width_m, help="drum width, m")
    p.add_argument("--contact-width-m", type=float, default=defaults.contact_width_m,
                   help="drum-soil contact width, m")
    p.add_argument("--k0", type=float, default=defaults.k0, help="lateral pressure coefficient K0")


@command("stress", "roller setting to triaxial stresses (Formula 12)",
         "srmgen stress --force-kn 410 --frequency-hz 29 --k0 0.4", _stress_arguments)
def cmd_stress(args) -> int:
    # the drum and K0 apply to a mode as to an explicit force and frequency
    drum = {"drum_mass_kg": args.drum_mass_kg, "drum_width_m": args.drum_width_m,
            "contact_width_m": args.contact_width_m, "k0": args.k0}
    if args.mode:
        if args.force_kn is not None or args.frequency_hz is not None:
            raise InputError("--mode", "cannot be combined with --force-kn/--frequency-hz",
                             "either --mode strong|weak, or --force-kn with --frequency-hz")
        setting = roller.mode(args.mode, **drum)
    else:
        if args.force_kn is None or args.frequency_hz is None:
            raise InputError("stress", "no roller setting given",
                             "--mode strong|weak, or both --force-kn and --frequency-hz")
        setting = roller.Roller(force_kn=args.force_kn, frequency_hz=args.frequency_hz, **drum)
    result = roller.stress(setting)
    _emit(asdict(result), args.json, [
        f"roller: F0 {setting.force_kn:g} kN at {setting.frequency_hz:g} Hz, drum {setting.drum_mass_kg:g} kg, "
        f"{setting.drum_width_m:g} m x {setting.contact_width_m:g} m contact, K0 {setting.k0:.4g}",
        f"  sigma_p = {result.sigma_p_kpa:.1f} kPa   sigma_3 = {result.sigma3_kpa:.1f} kPa",
    ])
    return 0


def _porosity_arguments(p) -> None:
    p.add_argument("--n0", type=float, required=True, help="initial porosity, fraction (required)")
    p.add_argument("--rock-content", type=float, required=True, metavar="P", help="rock content, percent (required)")


@command("porosity", "stone/soil split of an initial porosity (Tables 5-7)",
         "srmgen porosity --n0 0.25 --rock-content 30", _porosity_arguments)
def cmd_porosity(args) -> int:
    result = porosity.split(args.n0, args.rock_content)
    data = {"b": result.b, "a": result.a, "n_stone": result.n_stone, "n_soil": result.n_soil,
            "n0": result.n0, "rock_content_percent": result.rock_content_percent}
    _emit(data, args.json, [
        f"n0 {result.n0:g}, rock content {result.rock_content_percent:g} %",
        f"  stone volume fraction b = {result.b:.4f}   soil volume fraction a = {result.a:.4f}",
        f"  stone-phase porosity {result.n_stone:.4f}   soil-phase porosity {result.n_soil:.4f}",
    ])
    return 0


def _contact_arguments(p) -> None:
    p.add_argument("phase_1", choices=["soil", "stone"], help="phase of the first particle")
    p.add_argument("phase_2", choices=["soil", "stone", "wall"], help="phase of the second particle, or a wall")
    p.add_argument("--radius-1-mm", type=float, required=True, help="radius of the first particle, mm (required)")
    p.add_argument("--radius-2-mm", type=float,
                   help="radius of the second particle, mm (default: --radius-1-mm; not with a wall)")
    p.add_argument("--density-kg-m3", type=float, default=2650.0, help="particle density, kg/m3")
    p.add_argument("--damping-ratio", type=float, default=0.3, help="critical damping ratio of the contact")


@command("contact", "Table 8 to hooke/stiffness kn, kt for given radii",
         "srmgen contact soil stone --radius-1-mm 1 --radius-2-mm 6", _contact_arguments)
def cmd_contact(args) -> int:
    kinds = [contact.AtomType(1, args.phase_1, args.radius_1_mm / 1e3, args.density_kg_m3)]
    if args.phase_2 == "wall" and args.radius_2_mm is not None:
        raise InputError("--radius-2-mm", "a wall has no radius", "only with a second particle: soil or stone")
    if args.phase_2 == "wall":
        kinds.append(contact.AtomType(2, "wall"))
    else:
        radius_2 = args.radius_2_mm if args.radius_2_mm is not None else args.radius_1_mm
        kinds.append(contact.AtomType(2, args.phase_2, radius_2 / 1e3, args.density_kg_m3))
    law = contact.contact_law(kinds[0], kinds[1], damping_ratio=args.damping_ratio)
    _emit(asdict(law), args.json, [
        f"{args.phase_1}-{args.phase_2}: kn {law.kn_n_per_m:.6g} N/m  kt {law.kt_n_per_m:.6g} N/m  "
        f"friction {law.friction:g}  gamman {law.gamman_per_s:.4g} 1/s  gammat {law.gammat_per_s:.4g} 1/s",
    ])
    return 0


def _generate_arguments(p) -> None:
    p.add_argument("case", help="case spec (.toml)")
    p.add_argument("--out", help="run folder to create (default: runs/<name>-<time>)")
    p.add_argument("--force", action="store_true",
                   help="generate a case that asks more sigma1/sigma3 than its particle model carried "
                        "(default: refused, exit 2)")


@command("generate", "write a run folder (deck, meshes, manifest) from a case spec",
         "srmgen generate decks/smoke.toml --out runs/smoke-1", _generate_arguments)
def cmd_generate(args) -> int:
    from . import capacity, runfolder
    from .generate import generate
    from .resolve import resolve
    from .spec import load_spec

    # the capacity check and the cost estimate are the command's, not the library's: `run`,
    # sweeps and diagnoses generate study cases that are meant to show a failure
    case = resolve(load_spec(args.case))
    table = capacity.read_table()
    if not args.force:
        capacity.check_case(case, table)
    folder = generate(args.case, out=args.out)
    _emit({"run_dir": str(folder), **runfolder.read_json(folder / runfolder.MANIFEST_FILE)}, args.json, [str(folder)])
    for line in capacity.describe(case, table):
        print(f"srmgen: {line}", file=sys.stderr)
    return 0


def _run_arguments(p) -> None:
    p.add_argument("target", help="case spec (.toml) or run folder")
    p.add_argument("--np", type=int, default=None,
                   help="MPI ranks (default: 2 for sphere-only specimens of 5000 particles or more, else 1, as the "
                        "benchmarks found faster; on --resume, as before)")
    p.add_argument("--resume", action="store_true", help="continue a killed or crashed run from its last restart")
    p.add_argument("--out", default=None, help="run folder to generate a case into (default: runs/<name>-<time>)")
    p.add_argument("--oversubscribe", action="store_true", help="allow more ranks than cores")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="run the case at N seeds (the case's, then diagnose's offsets), each its own run folder "
                        "under the --out folder, with their mean and spread per cycle (seed_metrics.json); "
                        "--np defaults to 1 then")
    p.add_argument("--workers", type=int, default=None, help="with --seeds: runs at a time (default cores // np)")
    p.add_argument("--packing-from", default=None, metavar="RUN",
                   help="start the loading from the prepared specimen of the run folder RUN, whose deck prepares the "
                        "same specimen (same preparation_key in its manifest), instead of preparing one "
                        "(default: prepare)")


@command("run", "run a case or a generated run folder in LIGGGHTS", "srmgen run decks/smoke.toml --np 1",
         _run_arguments)
def cmd_run(args) -> int:
    from . import runfolder
    from .run import resume, run

    if args.packing_from is not None and (args.resume or args.seeds is not None):
        raise InputError("--packing-from", f"given with {'--resume' if args.resume else '--seeds'}",
                         "--packing-from only when one case starts")
    if args.seeds is not None:
        return _run_seeds(args)
    if args.workers is not None:
        raise InputError("--workers", f"{args.workers} without --seeds", "--workers only with --seeds N")
    if args.resume:
        folder = resume(args.target, np=args.np, show_progress=not args.quiet, oversubscribe=args.oversubscribe)
    else:
        folder = run(args.target, np=args.np, show_progress=not args.quiet, out=args.out,
                     oversubscribe=args.oversubscribe, packing_from=args.packing_from)
    summary = runfolder.read_json(folder / runfolder.SUMMARY_FILE)
    _emit({"run_dir": str(folder), **summary}, args.json, [
        f"{folder}: {summary['status']}" + (f" ({summary['failure']})" if summary.get("failure") else ""),
        *(f"  {key}: {summary[key]}" for key in (
            "particles", "achieved_porosity", "achieved_rock_content", "cycles_done", "sigma3_error_max",
            "axial_amplitude_error_max", "peak_stress_ratio", "wall_time_s", "particle_steps_per_s")
          if key in summary)])
    if summary.get("signal"):
        return 128 + signal.Signals[summary["signal"]].value     # as a shell reports a signalled command
    return 0 if summary["status"] == "complete" else 1


def _run_seeds(args) -> int:
    """``srmgen run CASE --seeds N``: the replicates' statuses and the set's summary."""
    from .runfolder import SEED_METRICS_FILE
    from .seeds import run_seeds

    if args.resume:
        raise InputError("--seeds", "given with --resume", "--seeds N for a case; run it again to continue a set")
    found = run_seeds(args.target, args.seeds, out=args.out, np=1 if args.np is None else args.np,
                      workers=args.workers)
    _emit({"seed_set": str(found.path), "seed_metrics": str(found.path / SEED_METRICS_FILE), **found.to_json()},
          args.json, [
              f"{found.path}: {len(found.complete)}/{len(found.replicates)} seeds complete",
              *(f"  seed {r.seed}: {r.status}" + (f" ({r.reason})" if r.reason else "") + f"  {r.run_dir}"
                for r in found.replicates),
              f"  mean and spread per cycle: {found.path / SEED_METRICS_FILE}"])
    return 0 if len(found.complete) == len(found.replicates) else 1


def _sweep_arguments(p) -> None:
    p.add_argument("campaign", metavar="CAMPAIGN.toml", help="campaign file (.toml): base case and grid")
    p.add_argument("--executor", choices=["local", "dask"], default="local", help="where the cases run")
    p.add_argument("--workers", type=int, default=None, help="cases at a time (default: cpu count // np)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per case")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, with --executor dask (default: a local cluster)")
    p.add_argument("--out", help="campaign folder to create (default: campaigns/<name>-<time>)")
    p.add_argument("--resume", action="store_true",
                   help="continue the campaign folder --out: keep its finished cases, resume or run the others")


@command("sweep", "run every case of a campaign (base case x grid of overrides) and tabulate",
         "srmgen sweep decks/campaigns/smoke_frequency.toml --workers 2", _sweep_arguments)
def cmd_sweep(args) -> int:
    from .sweep import describe, sweep

    try:
        result = sweep(args.campaign, executor=args.executor, workers=args.workers, np=args.np,
                       scheduler=args.scheduler, out=args.out, show_progress=not args.json, resume=args.resume)
    except KeyboardInterrupt:
        # only the dask executor lets Ctrl-C through (its workers die of it); the cases stopped themselves
        print("srmgen: error: sweep interrupted; each running case stopped and marked its run failed",
              file=sys.stderr)
        return 130
    done = sum(case.status == "complete" for case in result.cases)
    lines = [f"{result.folder}: {done}/{len(result.cases)} cases complete"]
    for case in result.cases:
        if case.plastic_axial_strain is not None:
            detail = f"  plastic strain {100 * case.plastic_axial_strain:.4g} %"
        else:
            detail = f" ({case.failure})" if case.failure else ""
        lines.append(f"  {case.name} ({describe(case.values)}): {case.status}{detail}")
    lines.append(f"  table {result.table_csv}, plot {result.plot}")
    _emit({"campaign_dir": str(result.folder), "table_csv": str(result.table_csv),
           "table_json": str(result.table_json), "plot": str(result.plot), "cases": result.rows()}, args.json, lines)
    return 0 if result.ok else 1


def _diff_arguments(p) -> None:
    p.add_argument("a", help="a run folder")
    p.add_argument("b", help="the run folder to compare it with")


@command("diff", "inputs and metrics of two run folders side by side", "srmgen diff runs/smoke-a runs/smoke-b",
         _diff_arguments)
def cmd_diff(args) -> int:
    from .diff import diff

    result = diff(args.a, args.b)
    lines = []
    for section, title in (("inputs", "inputs (resolved spec)"), ("files", "input files (sha256)"),
                           ("outputs", "outputs (summary, metrics)")):
        rows = result[section]
        lines.append(f"{title}: {'identical' if not rows else f'{len(rows)} differ'}")
        for d in rows:
            delta = f"  (delta {d.delta:+.6g})" if d.delta is not None else ""
            a, b = (str(v)[:16] + "..." if section == "files" and v else v for v in (d.a, d.b))
            lines.append(f"  {d.key}: {a}  |  {b}{delta}")
    _emit({k: [{"key": d.key, "a": d.a, "b": d.b, "delta": d.delta} for d in v] for k, v in result.items()},
          args.json, lines)
    # the answer a script wants is whether the runs came out the same; differing inputs are shown above
    return EXIT_NO if result["outputs"] else 0


def _metrics_arguments(p) -> None:
    p.add_argument("--dump", required=True, help="dump custom file (id x y z radius ...) (required)")
    p.add_argument("--contacts", help="dump local file of compute pair/gran/local (default: contacts from overlaps)")
    p.add_argument("--box", type=float, nargs=6, metavar=("XLO", "XHI", "YLO", "YHI", "ZLO", "ZHI"),
                   help="a box cell for the porosity, in the dump's units (default: the run's cell when the dump is "
                        "in an srmgen run folder, else the dump's box)")
    p.add_argument("--cylinder", type=float, nargs=5, metavar=("XC", "YC", "RADIUS", "ZLO", "ZHI"),
                   help="a vertical cylinder cell for the porosity instead of a box")


@command("metrics", "porosity, coordination and fabric of the last snapshot of any dump",
         "srmgen metrics --dump dump.particles --contacts dump.contacts --box 0 1 0 1 0 1", _metrics_arguments)
def cmd_metrics(args) -> int:
    from pathlib import Path

    from post.metrics import snapshot_metrics

    for flag, path in (("--dump", args.dump), ("--contacts", args.contacts)):
        if path is not None and not Path(path).is_file():
            raise InputError(flag, f"{path!r} does not exist", "an existing LIGGGHTS dump file")
    # snapshot_metrics names the flag of the bad input (--dump, --contacts, --box) itself
    data = snapshot_metrics(args.dump, args.contacts, box=args.box, cylinder=args.cylinder)
    lines = [f"{args.dump} (timestep {data['timestep']}): {data['particles']} particles, {data['contacts']} contacts "
             f"({data['contact_source']})",
             f"  porosity {_number(data['porosity'], '.4f')} ({_cell_text(data)})   coordination "
             f"{_number(data['coordination_number'], '.3f')}   mechanical coordination "
             f"{_number(data['mechanical_coordination_number'], '.3f')} ({data['rattlers']} rattlers)",
             "  fabric " + "  ".join("[" + " ".join(_number(v, "+.3f") for v in row) + "]" for row in data["fabric"])]
    if data.get("vertical_force_share") is not None:
        lines.append(f"  vertical force share {data['vertical_force_share']:.3f}")
    _emit(data, args.json, lines)
    return 0


def _cell_text(data: dict) -> str:
    """The cell the porosity is of, as ``srmgen metrics`` prints it."""
    if data["cylinder"] is not None:
        xc, yc, radius, zlo, zhi = data["cylinder"]
        shape = f"cylinder axis ({xc:g}, {yc:g}) radius {radius:.6g} z {zlo:.6g} to {zhi:.6g}"
    else:
        shape = "box " + " ".join(f"{v:.6g}" for v in data["box"])
    return f"{shape}: {data['cell_source']}"


def _number(value, spec: str) -> str:
    """A metric for the text output; "n/a" where it is undefined (None: no contacts, every particle a rattler)."""
    return "n/a" if value is None else format(value, spec)


def _run_dir_argument(p) -> None:
    p.add_argument("run_dir", help="a finished run folder")


@command("post", "metrics.json, pictures and VTK files of a finished run folder", "srmgen post runs/smoke-1",
         _run_dir_argument)
def cmd_post(args) -> int:
    from post.pictures import post_process

    result = post_process(args.run_dir)
    _emit(result["metrics"], args.json, [f"wrote {result['metrics_path']}", *(
        f"  report/{item['file']}: {item['title']}" for item in result["figures"] + result["vtk"])])
    return 0


@command("report", "one HTML page with the metrics and pictures of a run folder", "srmgen report runs/smoke-1",
         _run_dir_argument)
def cmd_report(args) -> int:
    from post.report import write_report

    report = write_report(args.run_dir)
    _emit({"run_dir": str(report.parent.parent), "report": str(report)}, args.json, [str(report)])
    return 0


SHAPES = command_group("shapes", "stone templates: show them, import scans", "srmgen shapes show --out stones.png")


def _check_spheres(spherefill, n: int) -> None:
    try:
        spherefill.check_budget(n)
    except ValueError as exc:
        raise InputError("--spheres", str(exc), "1..1000") from None


def _shapes_show_arguments(p) -> None:
    p.add_argument("--out", default="stones.png", help="PNG file to write")
    p.add_argument("--spheres", type=int, default=20, help="spheres per stone (1..1000)")
    p.add_argument("--no-fill", action="store_true", help="draw the stones without their sphere fills")


@command("show", "render the stone templates and their sphere fills to PNG",
         "srmgen shapes show --spheres 30 --out stones.png", _shapes_show_arguments, group=SHAPES)
def cmd_shapes_show(args) -> int:
    from . import shapes, spherefill

    _check_spheres(spherefill, args.spheres)
    paths = shapes.template_paths()
    meshes = shapes.load_templates()
    fills = None if args.no_fill else _fills(spherefill, meshes, args.spheres)
    image = shapes.render_templates(args.out, meshes=meshes, fills=fills)
    _emit({"image": str(image), "templates": [
        {"stl": str(path), "spheres": None if fill is None else len(fill.radii_m),
         "volume_error": None if fill is None else fill.volume_error,
         "moment_error": None if fill is None else list(map(float, fill.moment_error))}
        for path, fill in zip(paths, fills or [None] * len(paths))]}, args.json, [str(image)])
    return 0


def _fills(spherefill, meshes, spheres: int) -> list:
    """The stones' sphere fills, a progress line each on stderr (filling takes most of ``shapes show``)."""
    from .progress import Tally

    tally, fills = Tally(len(meshes), "stone filled", prefix="shapes show"), []
    for mesh in meshes:
        fills.append(spherefill.fill(mesh, spheres))
        tally.finished(f"{len(fills[-1].radii_m)} spheres, volume error {100 * fills[-1].volume_error:.1f} %")
    return fills


def _shapes_import_arguments(p) -> None:
    p.add_argument("scans", nargs="+", metavar="SCAN.stl", help="scanned stone meshes (STL)")
    p.add_argument("--out", default="templates/stones/user", help="folder for the repaired STL and the templates")
    p.add_argument("--spheres", type=int, default=20, help="spheres per stone (1..1000)")
    p.add_argument("--disjoint", action="store_true", help="non-overlapping spheres (for multisphere/break)")


@command("import", "repair scanned STL stones and fill them with spheres",
         "srmgen shapes import scan.stl --spheres 20 --out my_stones", _shapes_import_arguments, group=SHAPES)
def cmd_shapes_import(args) -> int:
    from pathlib import Path

    from . import multisphere, shapes, spherefill

    _check_spheres(spherefill, args.spheres)
    out = Path(args.out)
    written = []
    for scan in args.scans:
        try:
            mesh = shapes.import_scan(scan)
            clump = spherefill.fill(mesh, args.spheres, overlapping=not args.disjoint)
        except ValueError as exc:
            raise InputError(f"scan {scan}", str(exc), "a closed, single-body STL with volume") from None
        out.mkdir(parents=True, exist_ok=True)
        stem = Path(scan).stem
        (out / f"{stem}.stl").write_bytes(shapes.stl_bytes(mesh))
        template = out / f"{stem}_n{args.spheres}{'_disjoint' if args.disjoint else ''}.txt"
        multisphere.write_template(clump, template)
        written.append({"scan": str(scan), "stl": str(out / f"{stem}.stl"), "template": str(template),
                        "volume_error": clump.volume_error, "moment_error": list(map(float, clump.moment_error)),
                        "surface_mean_deviation": clump.surface_mean_dev_m})
    _emit({"templates": written}, args.json, [
        f"{w['scan']}: {w['template']}  volume error {100 * w['volume_error']:+.2f} %  moment errors "
        + " ".join(f"{100 * e:+.1f} %" for e in w["moment_error"]) for w in written])
    return 0


@command("effects", "the candidate physical effects a case can switch on", "srmgen effects --json")
def cmd_effects(args) -> int:
    from . import effects

    library = effects.available()
    data = {name: {"summary": e.summary, "source": e.source,
                   "parameters": [asdict(p) for p in e.parameters]} for name, e in library.items()}
    lines = []
    for name, e in library.items():
        lines.append(f"{name}  ({e.source})")
        lines.extend(f"    {line}" for line in e.summary.splitlines())
        lines.extend(f"    - {p.name} = {p.default:g} {p.unit} in [{p.lo:g}, {p.hi:g}]: {p.doc}" for p in e.parameters)
    _emit(data, args.json, lines)
    return 0


def _compare_arguments(p) -> None:
    p.add_argument("measurements", metavar="MEAS.csv", help="measurements (CSV, docs/compare.md)")
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="complete run folders")
    p.add_argument("--tolerance", type=float, default=0.10, help="relative error allowed")
    p.add_argument("--out", default="compare", help="folder for the plots")
    p.add_argument("--map", action="append", metavar="SERIES=RUN_DIR",
                   help="pair a measured series with a run folder explicitly, repeatable "
                        "(default: by the runs' settings)")
    p.add_argument("--extrapolate", nargs="?", const="auto", default=None, metavar="LAW|auto",
                   help="compare measured points beyond the simulated cycles with an accumulation law fitted to "
                        "the runs (logarithmic, power, shakedown; auto, the default LAW: lowest AICc among the "
                        "laws whose band held in the benchmark), reported apart (default: no extrapolation)")
    p.add_argument("--fit-from", type=float, default=2.0, metavar="N",
                   help="first cycle the law is fitted from (cycle 1 is the bedding-in)")


@command("compare", "measured data against run folders: errors, where the model fails, plots",
         "srmgen compare meas.csv runs/lab_5hz-1 --map 5Hz=runs/lab_5hz-1", _compare_arguments)
def cmd_compare(args) -> int:
    from post.compare import compare, main_text

    series_map = {}
    for item in args.map or []:
        series, sep, run_dir = item.partition("=")
        if not sep or not series or not run_dir:
            raise InputError("--map", f"{item!r} is not SERIES=RUN_DIR", "SERIES=RUN_DIR, repeatable")
        series_map[series] = run_dir
    result = compare(args.measurements, args.run_dirs, tolerance=args.tolerance, out_dir=args.out,
                     series_map=series_map or None, extrapolate=args.extrapolate, first_cycle=args.fit_from)
    _emit(result.to_json(), args.json, [main_text(result)])
    return 0 if result.passed else EXIT_NO


def _names(values) -> list[str] | None:
    """Names given as repeated words or comma lists: ``--effects a b`` or ``--effects a,b``."""
    return [n for v in values for n in v.split(",") if n] if values else None


def _run_options(p) -> None:
    """The options of the commands that run a case many times (``diagnose``, ``calibrate``), after their own."""
    p.add_argument("--work-dir", default=None, help="where the runs go and are reused from "
                                                   "(default: runs/diagnose-<case>)")
    p.add_argument("--replicates", type=int, default=4, help="baseline seeds for the noise model (default 4)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per run (default 1)")
    p.add_argument("--workers", type=int, default=None, help="runs at a time (default: cores / np)")
    p.add_argument("--series", nargs="+", default=None, help="measured series to use (default: those matching)")
    p.add_argument("--quantities", nargs="+", default=None, help="measured quantities to use (default: all)")


def _diagnose_arguments(p) -> None:
    p.add_argument("measurements", metavar="MEAS.csv", help="measurements (CSV, docs/compare.md)")
    p.add_argument("case", metavar="CASE.toml", help="the model case (.toml)")
    p.add_argument("--effects", nargs="+", default=None, help="candidate effects (default: all the case lacks)")
    p.add_argument("--signature-seeds", type=int, default=2,
                   help="specimens each candidate's signature is measured on (default 2)")
    p.add_argument("--no-pairs", action="store_true", help="weigh single effects only, not pairs acting together (and make no joint runs of "
                        "pairs: each weighed pair costs one run per signature specimen)")
    p.add_argument("--max-effects", type=int, default=1,
                   help="rounds of diagnose, add the winner, calibrate it, diagnose again (default 1: diagnose only)")
    _run_options(p)


@command("diagnose", "which candidate effect explains the misfit to measurements",
         "srmgen diagnose meas.csv decks/diagnose_smoke.toml --effects rolling_resistance", _diagnose_arguments)
def cmd_diagnose(args) -> int:
    from .diagnose import diagnose

    if args.max_effects != 1:
        return _diagnose_loop(args)
    try:
        result = diagnose(args.measurements, args.case, effects=_names(args.effects), replicates=args.replicates,
                          work_dir=args.work_dir, np=args.np, workers=args.workers, series=_names(args.series),
                          quantities=_names(args.quantities), signature_seeds=args.signature_seeds,
                          pairs=not args.no_pairs)
    except RuntimeError as exc:
        print(f"srmgen: diagnosis failed: {exc}", file=sys.stderr)
        return 1
    data = result.to_json()
    lines = [f"{'effect':22s} {'parameter':>26s} {'explained':>9s} {'2 dlogL':>8s} {'S/N':>6s} {'P(present)':>10s}"
             "  resolvable range"]
    for c in data["ranking"]:
        value = f"{c['parameter']} = {c['value']:.3g}" if c["parameter"] else "on"
        span = (f"{c['resolvable_range'][0]:.3g}..{c['resolvable_range'][1]:.3g}" if c["resolvable_range"]
                else "not resolvable")
        lines.append(f"{c['effect']:22s} {value:>26s} {100 * c['explained_fraction']:8.0f}% {c['delta_deviance']:8.1f} "
                     f"{c['signal_to_noise']:6.1f} {100 * c['confidence']:9.0f}%  {span}")
    lines += ["", f"verdict: {' + '.join(data['verdicts']) or 'none'} (confidence {100 * data['confidence']:.0f} %)",
              data["statement"]]
    _emit(data, args.json, lines)
    return 0


def _diagnose_loop(args) -> int:
    from .loop import diagnose_loop

    try:
        result = diagnose_loop(args.measurements, args.case, max_effects=args.max_effects, effects=_names(args.effects),
                               work_dir=args.work_dir, replicates=args.replicates, np=args.np, workers=args.workers,
                               series=_names(args.series), quantities=_names(args.quantities),
                               signature_seeds=args.signature_seeds, pairs=not args.no_pairs)
    except RuntimeError as exc:
        print(f"srmgen: diagnosis failed: {exc}", file=sys.stderr)
        return 1
    data = result.to_json()
    lines = [f"round {k}: {r['diagnosis']['verdict']} (confidence {100 * r['diagnosis']['confidence']:.0f} %)"
             + (f" -> {r['calibration']['parameter']} = {r['calibration']['value']:.4g}" if r["calibration"] else "")
             for k, r in enumerate(data["rounds"], start=1)]
    lines += [f"effects added: {', '.join(f['effect'] for f in data['found']) or 'none'}",
              f"final case: {data['case_file']}"]
    _emit(data, args.json, lines)
    return 0


def _calibrate_arguments(p) -> None:
    p.add_argument("measurements", metavar="MEAS.csv", help="measurements (CSV, docs/compare.md)")
    p.add_argument("case", metavar="CASE.toml", help="the model case (.toml)")
    p.add_argument("--effect", required=True, help="the effect to add and fit (required)")
    p.add_argument("--parameter", default=None, help="its parameter to fit (default: its first)")
    p.add_argument("--max-runs", type=int, default=6, help="runs of the effect at most")
    p.add_argument("--out", default=None, help="calibrated case file (default: <work dir>/<case>-calibrated.toml)")
    _run_options(p)


@command("calibrate", "fit an effect's parameter to measurements; ledger and plot",
         "srmgen calibrate meas.csv decks/diagnose_smoke.toml --effect rolling_resistance", _calibrate_arguments)
def cmd_calibrate(args) -> int:
    from .calibrate import calibrate

    try:
        result = calibrate(args.measurements, args.case, args.effect, parameter=args.parameter,
                           work_dir=args.work_dir, np=args.np, workers=args.workers, replicates=args.replicates,
                           max_runs=args.max_runs, out=args.out, series=_names(args.series),
                           quantities=_names(args.quantities))
    except RuntimeError as exc:
        print(f"srmgen: calibration failed: {exc}", file=sys.stderr)
        return 1
    data = result.to_json()
    lines = [f"{args.effect}.{data['parameter']} = {data['value']:.4g}",
             f"misfit (RMS of residual / noise): baseline {data['baseline_error_rms']:.3g} -> "
             f"{data['error_rms']:.3g} ({100 * data['error_reduction']:.0f} % less)",
             f"calibrated case: {data['case_file']}", f"ledger: {data['ledger']}", f"plot: {data['plot']}"]
    _emit(data, args.json, lines)
    return 0


def _demo_arguments(p) -> None:
    p.add_argument("--out", default=None, help="run folder (default: runs/smoke-<time>)")


@command("demo", "the default case end to end", "srmgen demo --out runs/demo", _demo_arguments)
def cmd_demo(args) -> int:
    from .demo import demo

    # the text is the lines demo prints as it goes; with --json they are not printed (stdout is the
    # JSON) and the data follows at the end; the progress bar stays on stderr
    result = demo(out=args.out, echo=None if args.json else print)
    if args.json:
        _print_json(result)
    return 0 if result["status"] == "complete" else 1


def _reproduce_arguments(p) -> None:
    p.add_argument("campaign", metavar="CAMPAIGN.toml", nargs="?", default="decks/campaigns/paper.toml",
                   help="the reproduction campaign (default: decks/campaigns/paper.toml)")
    p.add_argument("--work", default="campaigns/paper",
                   help="the campaign folder the runs live in, continued when it exists (default: campaigns/paper)")
    p.add_argument("--out", default="runs/paper",
                   help="the record: tables, each run's metrics (no dumps), trend table, figures (default: runs/paper)")
    p.add_argument("--executor", choices=["local", "dask"], default="local", help="where the cases run")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, with --executor dask (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, help="cases at a time (default: cpu count // np)")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per case")
    p.add_argument("--table-only", action="store_true", help="only regenerate the trend table and figures of --out")


@command("reproduce", "run the study's campaign (resumable) and regenerate its trend table",
         "srmgen reproduce --table-only", _reproduce_arguments)
def cmd_reproduce(args) -> int:
    from post.trends import require_results, write_trends
    from .reproduce import reproduce

    if args.table_only:
        table = write_trends(require_results(args.out, "--out"))
    else:
        table = reproduce(args.campaign, work=args.work, record=args.out, workers=args.workers, np=args.np,
                          executor=args.executor, scheduler=args.scheduler, show_progress=not args.json)
    data = json.loads((table.parent / "trends.json").read_text())
    lines = [f"{row['verdict']:>15}  {row['finding']}\n{'':>17}{row['measured']}" for row in data["findings"]]
    lines.append(f"table {table}")
    _emit({"table": str(table), **data}, args.json, lines)
    return 0


def _recommend_arguments(p) -> None:
    p.add_argument("--rock-content", type=float, required=True, metavar="R", help="rock content (percent by mass)")
    p.add_argument("--n0", type=float, required=True, metavar="X", help="initial porosity (fraction)")
    p.add_argument("--target-porosity", type=float, default=None, metavar="P",
                   help="the porosity to reach: the cycles each mode needs")
    p.add_argument("--campaign", action="append", default=None, metavar="DIR",
                   help="a campaign record or folder (repeatable; default: runs/paper)")


@command("recommend", "which roller mode compacts a mixture in fewer cycles, from campaigns",
         "srmgen recommend --rock-content 40 --n0 0.30 --target-porosity 0.33", _recommend_arguments)
def cmd_recommend(args) -> int:
    from post.recommend import advise, verdict
    from post.trends import read_runs, require_results

    runs = []
    for folder in args.campaign or ["runs/paper"]:
        runs += read_runs(require_results(folder, "--campaign"))
    advice = advise(runs, args.rock_content, args.n0, args.target_porosity)
    sentence = verdict(advice, args.target_porosity)
    lines = [f"R {args.rock_content:g} %, n0 {args.n0:g}" +
             (f", target porosity {args.target_porosity:g}" if args.target_porosity is not None else "")]
    for a in advice:
        target = ("" if args.target_porosity is None else
                  f"; cycles to the target: {a.cycles_to_target_mean:.0f} +- {a.cycles_to_target_sd:.0f}"
                  if a.cycles_to_target_mean is not None else f"; target {a.reached}")
        lines.append(f"  {a.mode}: porosity {a.initial_porosity_mean:.4f} -> {a.final_porosity_mean:.4f} "
                     f"+- {a.final_porosity_sd:.4f} after {a.cycles} cycles{target}  "
                     f"[{', '.join(a.corners)}; {a.seeds} seeds each]")
    lines.append(sentence)
    _emit({"rock_content_percent": args.rock_content, "n0": args.n0, "target_porosity": args.target_porosity,
           "modes": [asdict(a) for a in advice], "verdict": sentence}, args.json, lines)
    return 0


def build_parser() -> Parser:
    """The ``srmgen`` parser: ``--version`` and every registered command (:data:`COMMANDS`)."""
    parser = Parser(prog="srmgen", description="Soil-rock mixture dynamic triaxial tests in LIGGGHTS.",
                    epilog="example:\n  srmgen run decks/smoke.toml\n\n`srmgen COMMAND --help` describes a command.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    _add_commands(parser, COMMANDS, "command")
    return parser


def _add_commands(parser: Parser, commands: list[Command], dest: str) -> None:
    """``commands`` as the subcommands of ``parser``, the chosen one's name in ``args.<dest>``; groups nest."""
    sub = parser.add_subparsers(dest=dest, required=True, parser_class=Parser)
    parser.subcommands, parser.subcommand_dest = sub.choices, dest
    for c in commands:
        # one line in `srmgen --help`; that line as a sentence and the example in the command's own --help
        p = sub.add_parser(c.name, help=c.summary, description=c.summary[0].upper() + c.summary[1:] + ".",
                           epilog=f"example:\n  {c.example}")
        if c.subcommands:          # a group leaves the choice, and --json, to its commands
            _add_commands(p, c.subcommands, f"{c.name}_command")
            continue
        if c.arguments is not None:
            c.arguments(p)
        # every command prints data, so every command takes --json, declared here only
        p.add_argument("--json", action="store_true", help="print the data as JSON instead of a table")
        p.set_defaults(func=c.run)


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        status = args.func(args)
        sys.stdout.flush()       # here, so that a closed pipe is met inside the handler below
        return status
    except BrokenPipeError:
        # the reader left (``srmgen ... --json | head``): stop quietly, as a command killed by SIGPIPE
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except InputError as exc:
        print(f"srmgen: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except LiggghtsNotFound as exc:
        print(f"srmgen: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
