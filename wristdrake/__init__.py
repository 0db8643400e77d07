"""wristdrake: resolved-rate hand velocity control through the wrist singularity, on Drake."""

__version__ = "0.1.0"
