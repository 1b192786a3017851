"""Where srmgen finds the data it ships: deck templates, stone templates, default decks.

In a checkout they are the repository's top-level folders (``templates/``,
``decks/``), kept there so that they are edited and reviewed as part of the
project, not as package internals. A wheel carries the same folders inside
the package as ``srmgen/_data/<name>`` (``pyproject.toml`` maps them there),
because an installed package has no repository beside it. Every module asks
:func:`data_dir` instead of climbing from its own ``__file__``.
"""
from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """The folder of shipped data called ``name`` (``"templates"`` or ``"decks"``).

    Parameters
    ----------
    name : str
        A top-level data folder of the repository.

    Returns
    -------
    pathlib.Path
        ``srmgen/_data/<name>`` in an installed wheel, else ``<checkout>/<name>``.
    """
    installed = _PACKAGE / "_data" / name
    # the wheel's copy first: next to an installed package, ``../templates`` could be anyone's folder
    return installed if installed.is_dir() else _PACKAGE.parent / name


TEMPLATES_DIR = data_dir("templates")
DECKS_DIR = data_dir("decks")
