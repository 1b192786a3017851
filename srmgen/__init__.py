"""srmgen: soil-rock mixture dynamic triaxial tests in LIGGGHTS (deck generator, runner, post-processor).

``srmgen.load_run(path)`` opens a finished run folder as pandas tables (:mod:`srmgen.results`).
"""

# the one place the version is written: pyproject.toml reads it from here
__version__ = "0.1.0"

__all__ = ["Run", "__version__", "load_run"]


def __getattr__(name):
    # on first use: `import srmgen` (every CLI call) should not pay for pandas
    if name in ("Run", "load_run"):
        from . import results
        return getattr(results, name)
    raise AttributeError(f"module 'srmgen' has no attribute {name!r}")
