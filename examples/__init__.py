"""The paper's maneuvers, the comparison maneuvers (``compare/``) and example scripts.

Installed as the package ``wristdrake.examples``; find a scenario by name with
:func:`wristdrake.scenarios.catalog.scenario_path` (``wristdrake simulate NAME`` does), and
run a script with ``python -m wristdrake.examples.analyze_my_run basic_coordinated``.
"""
