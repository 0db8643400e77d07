"""wristdrake: resolved-rate hand velocity control through the wrist singularity, on Drake."""

__version__ = "0.3.0"  # the one place (pyproject.toml reads it)
