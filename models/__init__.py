"""Model files of the paper's arm (``package://wristdrake/arm.sdf``)."""
