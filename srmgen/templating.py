"""Rendering the Jinja2 templates in ``templates/``.

LIGGGHTS syntax lives in template files; Python only fills in numbers.
``StrictUndefined`` turns a missing variable into an error instead of a
silently empty command.
"""
from __future__ import annotations

from functools import lru_cache
import jinja2

from .resources import TEMPLATES_DIR

TEMPLATE_DIR = TEMPLATES_DIR
# The cell's templates name each other without their folder; all others by path from templates/.
SEARCH_PATH = (TEMPLATE_DIR / "triaxial", TEMPLATE_DIR)


def fmt(value) -> str:
    """Stable text for a number in a deck: 10 significant digits, no ``-0``, no locale."""
    if isinstance(value, bool):
        raise TypeError("bool is not a number here")
    if isinstance(value, int):
        return str(value)
    text = f"{float(value):.10g}"
    return "0" if text == "-0" else text


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader([str(p) for p in SEARCH_PATH]),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["fmt"] = fmt
    env.filters["g"] = fmt
    return env


def render(name: str, **variables) -> str:
    """Render ``templates/<name>`` with the given variables."""
    return environment().get_template(name).render(**variables)
