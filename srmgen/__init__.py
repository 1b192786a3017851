"""srmgen: soil-rock mixture dynamic triaxial tests in LIGGGHTS (deck generator, runner, post-processor)."""

# the one place the version is written: pyproject.toml reads it from here
__version__ = "0.1.0"
