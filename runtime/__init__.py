"""robolang's runtime: planning, exports, simulation, controller and the command line."""

__version__ = "0.1.0"  # the one place the version is written (pyproject reads it)
