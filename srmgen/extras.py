"""Optional dependencies (the ``viz`` and ``dask`` extras), imported only where used.

pyvista/VTK is about 570 MB and 2 s to import, and only renders (``srmgen shapes show``, the
report's 3D views); Dask only runs ``srmgen sweep --executor dask``.
Without them everything else works; the command that needs one says which extra to install.
"""
from __future__ import annotations

import importlib
import os
from types import ModuleType

from .errors import InputError


def require(module: str, extra: str, field: str, what: str) -> ModuleType:
    """Import ``module`` of the optional ``extra``, or refuse ``field`` in one line.

    Parameters
    ----------
    module : str
        Module to import (``"pyvista"``, ``"distributed"``).
    extra : str
        The srmgen extra that installs it (``"viz"``, ``"dask"``).
    field : str
        The option or command that needs it, named in the error.
    what : str
        What it is needed for.

    Raises
    ------
    srmgen.errors.InputError
        ``module`` is not installed.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise InputError(field, f"{what} needs {module}, which is not installed",
                         f"with pip install 'srmgen[{extra}]'") from None


def offscreen_pyvista(field: str, what: str) -> ModuleType:
    """pyvista set up for headless rendering, or the one-line refusal of :func:`require`.

    VTK 9 picks its OpenGL window at run time; EGL (Mesa's libegl1 +
    libegl-mesa0 + libgl1-mesa-dri) needs no X server, so it is preferred
    over X, which only warns and falls back when DISPLAY is unset.
    """
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    pyvista = require("pyvista", "viz", field, what)
    pyvista.OFF_SCREEN = True
    return pyvista
