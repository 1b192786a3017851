"""The library of candidate physical effects.

An effect is one small module that says what physics it adds and how the
deck changes. It defines:

``NAME``        the name used in a case's ``effects = [...]``;
``SUMMARY``     a paragraph of physics: what the effect is and what it changes;
``PARAMETERS``  a tuple of :class:`Parameter` (default and bounds);
``apply(inputs, params) -> DeckInputs``
                the deck change: a new :class:`srmgen.deckinputs.DeckInputs`, usually with
                fragments from ``templates/effects/<NAME>/<hook>.j2`` appended to
                ``effects`` (hooks: :data:`HOOKS`) or with changed
                contact laws.

Built-in effects are the modules of this package (found by discovery: a new
module is a new effect). Others are found, in this order, in the modules of
every folder on ``SRMGEN_EFFECT_PATH`` (``os.pathsep`` separated) and in the
``srmgen.effects`` entry-point group, so a user adds an effect by writing one
such module (see ``docs/effects.md``); its fragments go in
``templates/effects/<NAME>/<hook>.j2`` beside the module.
"""
from __future__ import annotations

import importlib
import importlib.util
import math
import os
import pkgutil
from dataclasses import dataclass, replace
from functools import cache
from importlib import metadata
from pathlib import Path
from types import ModuleType
from typing import Callable

import jinja2

from ..errors import InputError, plain, require_range
from ..templating import TEMPLATE_DIR, environment

ENTRY_POINT_GROUP = "srmgen.effects"
#: Folders of fragments of the effects defined outside the package, by effect name (filled as they are found).
_OUTSIDE_TEMPLATES: dict[str, Path] = {}


#: Hook name -> where its fragments go.
HOOKS = {
    "pair_model": "appended to the model list of pair_style gran and fix wall/gran "
                  "(e.g. 'rolling_friction cdt'), on the same line",
    "materials": "after the material property/global fixes (add coefficients the "
                 "pair_model fragment needs)",
    "walls": "after the wall meshes and fix wall/gran are defined",
    "before_prep": "after insertion, before the specimen is compacted",
    "before_settle": "once the target porosity is reached and the full friction restored, before the "
                     "specimen settles at sigma3 (condition it: soak, soften)",
    "before_loading": "after preparation and the cycle-0 output, before the axial ramp; a resumed "
                      "run executes it too (e.g. switch an effect on for the loading only)",
    "every_history_point": "one command run between chunks of the cycles' run, at every history point "
                           "(LIGGGHTS run ... every), e.g. to refresh a per-atom property",
}


@dataclass(frozen=True)
class Fragment:
    """LIGGGHTS text an effect puts into the deck at one of :data:`HOOKS`."""

    hook: str
    text: str
    name: str = "effect"

    def __post_init__(self) -> None:
        if self.hook not in HOOKS:
            raise ValueError(f"unknown hook {self.hook!r}; hooks: {', '.join(HOOKS)}")


@dataclass(frozen=True)
class Parameter:
    name: str
    default: float
    lo: float
    hi: float
    unit: str
    doc: str
    log: bool = False          # calibration searches log(value): the value spans decades
    neutral: float | None = None   # the value at which the effect is absent (the baseline), if any

    def search_bounds(self) -> tuple[float, float]:
        """Bounds a calibration searches in; a log parameter bounded by 0 starts at default / 100."""
        lo = self.lo if not (self.log and self.lo <= 0) else self.default / 100.0
        return lo, self.hi

    def design_values(self) -> tuple[float, ...]:
        """Where an effect is first run: its default and halfway (in log for a log parameter)
        from the default to each search bound (two values when the default is a bound)."""
        lo, hi = self.search_bounds()
        if self.log:
            values = (self.default, math.sqrt(self.default * lo), math.sqrt(self.default * hi))
        else:
            values = (self.default, 0.5 * (self.default + lo), 0.5 * (self.default + hi))
        return tuple(dict.fromkeys(values))


@dataclass(frozen=True)
class Effect:
    name: str
    summary: str
    parameters: tuple[Parameter, ...]
    apply: Callable
    source: str

    def resolve_parameters(self, given: dict | None) -> dict[str, float]:
        """Defaults filled in, every value checked against its bounds.

        Raises
        ------
        InputError
            ``given`` is not a table, names an unknown parameter, or holds a
            value that is not a number (a string ``"0.1"`` too) or is out of bounds.
        """
        if given is None:
            given = {}
        if not isinstance(given, dict):
            raise InputError(f"effect_parameters.{self.name}", f"{plain(given)} is not a table",
                             "a table of {parameter = number}: " + (", ".join(p.name for p in self.parameters)
                                                                     or "none"))
        known = {p.name: p for p in self.parameters}
        unknown = sorted(set(given) - set(known))
        if unknown:
            raise InputError(f"effect_parameters.{self.name}.{unknown[0]}", "unknown parameter",
                             ", ".join(known) or "none")
        return {name: require_range(f"effect_parameters.{self.name}.{name}", given.get(name, p.default), p.lo, p.hi)
                for name, p in known.items()}


def _from_module(module: ModuleType, source: str, outside: bool = True) -> Effect:
    for attr in ("NAME", "SUMMARY", "PARAMETERS", "apply"):
        if not hasattr(module, attr):
            raise InputError("effects", f"effect module {source} lacks {attr}", "NAME, SUMMARY, PARAMETERS, apply")
    if outside and getattr(module, "__file__", None):
        _OUTSIDE_TEMPLATES.setdefault(module.NAME, Path(module.__file__).resolve().parent / "templates")
    return Effect(module.NAME, module.SUMMARY.strip(), tuple(module.PARAMETERS), module.apply, source)


def built_in_names() -> tuple[str, ...]:
    """The effect modules of this package, in name order."""
    return tuple(sorted(m.name for m in pkgutil.iter_modules(__path__) if not m.name.startswith("_")))


def _path_modules() -> list[Effect]:
    found = []
    for folder in filter(None, os.environ.get("SRMGEN_EFFECT_PATH", "").split(os.pathsep)):
        for path in sorted(Path(folder).glob("*.py")):
            spec = importlib.util.spec_from_file_location(f"srmgen_user_effect_{path.stem}", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            found.append(_from_module(module, str(path)))
    return found


@cache
def _entry_point_modules() -> tuple[Effect, ...]:
    return tuple(_from_module(ep.load(), f"entry point {ep.name}")
                 for ep in metadata.entry_points(group=ENTRY_POINT_GROUP))


def available() -> dict[str, Effect]:
    """Every effect that can be named in a case, by name."""
    effects = {}
    for name in built_in_names():
        effects[name] = _from_module(importlib.import_module(f"{__name__}.{name}"), f"srmgen.effects.{name}",
                                     outside=False)
    for effect in (*_path_modules(), *_entry_point_modules()):
        effects.setdefault(effect.name, effect)
    return effects


def check(names, parameters: dict | None = None) -> dict[str, dict[str, float]]:
    """Check a case's ``effects`` and ``effect_parameters``; the parameters per effect, defaults filled in.

    Parameters
    ----------
    names : list of str
        The effects, each known and listed once (an effect twice would put
        its fixes into the deck twice).
    parameters : dict, optional
        ``{effect: {parameter: number}}`` for effects among ``names``.

    Raises
    ------
    InputError
        Naming ``effects``, ``effect_parameters`` or the dotted parameter.
    """
    return _checked(names, parameters, available())


def _checked(names, parameters, library: dict[str, Effect]) -> dict[str, dict[str, float]]:
    if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
        raise InputError("effects", f"{plain(names)} is not a list of names",
                         "a list of effect names: " + ", ".join(sorted(library)))
    for i, name in enumerate(names):
        if name not in library:
            raise InputError("effects", f"unknown effect {name!r}", ", ".join(sorted(library)))
        if name in names[:i]:
            raise InputError("effects", f"{name!r} is listed twice", "each effect once")
    parameters = {} if parameters is None else parameters
    if not isinstance(parameters, dict):
        raise InputError("effect_parameters", f"{plain(parameters)} is not a table",
                         "a table of {effect: {parameter = number}}")
    extra = sorted(set(parameters) - set(names))
    if extra:
        raise InputError(f"effect_parameters.{extra[0]}", "parameters for an effect the case does not use",
                         ", ".join(names) or "no effects")
    return {name: library[name].resolve_parameters(parameters.get(name)) for name in names}


def apply_all(inputs, names, parameters: dict | None = None):
    """Apply the named effects in order (checked by :func:`check`); returns the changed deck inputs."""
    library = available()      # once: it runs the modules on SRMGEN_EFFECT_PATH
    resolved = _checked(names, parameters, library)
    for name in names:
        inputs = library[name].apply(inputs, resolved[name])
    return inputs


def fragment(effect_name: str, hook: str, **variables):
    """A deck fragment from ``templates/effects/<effect>/<hook>.j2`` for the given hook: srmgen's
    templates, or those beside the module of an effect defined outside the package."""
    env = environment()
    if effect_name in _OUTSIDE_TEMPLATES:
        env = env.overlay(loader=jinja2.ChoiceLoader([env.loader,
                                                      jinja2.FileSystemLoader(str(_OUTSIDE_TEMPLATES[effect_name]))]))
    text = env.get_template(f"effects/{effect_name}/{hook}.j2").render(**variables)
    return Fragment(hook=hook, text=text, name=effect_name)


def with_fragments(inputs, *fragments):
    return replace(inputs, effects=tuple(inputs.effects) + tuple(fragments))


def pair_matrix(inputs, value_for_pair: Callable[[int, int], float]) -> list[float]:
    """Row-major n x n matrix of a per-type-pair property, as LIGGGHTS reads it."""
    n = inputs.n_types
    return [value_for_pair(i, j) for i in range(1, n + 1) for j in range(1, n + 1)]


def phases(inputs, i: int, j: int) -> tuple[str, str]:
    """The phases ("soil", "stone", "wall") of the two atom types of a contact."""
    return phase_of(inputs, i), phase_of(inputs, j)


def phase_of(inputs, atom_type: int) -> str:
    if atom_type in (inputs.wall_atom_type, inputs.panel_atom_type):
        return "wall"
    return next(pc.phase for pc in inputs.particle_classes if atom_type in pc.atom_types)


__all__ = ["Parameter", "Effect", "available", "check", "apply_all", "fragment", "with_fragments", "pair_matrix",
           "phase_of", "phases", "TEMPLATE_DIR"]
