"""The scenarios shipped with the package, found by name, and the maneuvers of each arm.

The source tree's top-level ``examples/`` folder is installed as the package
``wristdrake.examples`` (as ``models/`` is installed as ``wristdrake.models``), so the
same lookup works from a clone, an editable install and a wheel, whatever the working
directory. A scenario's name is its path inside that folder without ``.yaml``:
``basic_coordinated``, ``compare/lost_axis``.

>>> "basic_coordinated" in scenario_names()
True
>>> scenario_path("compare/lost_axis").name
'lost_axis.yaml'
"""

import importlib.resources
from pathlib import Path

from wristdrake.scenarios import scenario as scen


def examples_dir():
    """The folder of the shipped scenarios and example scripts (a ``Path``)."""
    return Path(str(importlib.resources.files("wristdrake.examples")))


def scenario_names():
    """Every shipped scenario's name, sorted (``compare/...`` after the paper's; the
    sweep specs of ``sweeps/`` are not scenarios)."""
    root = examples_dir()
    names = (p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml"))
    return sorted(
        (n for n in names if not n.startswith("sweeps/")),  # sweep specs
        key=lambda name: (name.count("/"), name),
    )


def scenario_path(name):
    """The file of the shipped scenario ``name`` (``.yaml`` may be given or not).

    Only the names of :func:`scenario_names` are found: a name is never joined onto
    the folder as a path, so ``../x`` or an absolute path finds nothing.

    Raises:
        ValueError: ``name`` is not a shipped scenario (the message lists them).
    """
    text = str(name)
    key = text[: -len(".yaml")] if text.endswith(".yaml") else text
    names = scenario_names()
    if key not in names:
        raise ValueError(f"{text!r} is not a shipped scenario; shipped: {', '.join(names)}")
    return examples_dir() / f"{key}.yaml"


def resolve_scenario(arg):
    """A scenario argument as a file to load: an existing file wins, then a shipped name.

    Args:
        arg: a path to a scenario YAML file, or a shipped scenario's name.

    Returns:
        ``arg`` itself when it names an existing file, else the shipped file.

    Raises:
        ValueError: neither (one line naming ``arg`` and listing the shipped names).
    """
    if not str(arg).strip():
        raise ValueError("scenario file name is empty")
    if Path(arg).exists():  # a file, or a folder the loader names as such
        return arg
    try:
        return scenario_path(arg)
    except ValueError:
        raise ValueError(
            f"scenario file {str(arg)!r} does not exist, and it is not a shipped "
            f"scenario ({', '.join(scenario_names())})"
        ) from None


def load_example(name):
    """The :class:`~wristdrake.scenarios.scenario.Scenario` of the shipped scenario ``name``."""
    return scen.load_scenario(scenario_path(name))


# name -> scenario file, relative to the examples folder.
MANEUVERS = {
    "basic": "basic_coordinated.yaml",
    "theta4_limit": "theta4_limit_coordinated.yaml",
    "oblique_theta6_0": "compare/oblique_theta6_0.yaml",
    "oblique_theta6_45": "compare/oblique_theta6_45.yaml",
    "oblique_theta6_135": "compare/oblique_theta6_135.yaml",
    "pass_through": "compare/pass_through.yaml",
    "combined_twist": "compare/combined_twist.yaml",
    "lost_axis": "compare/lost_axis.yaml",
}


# The maneuvers of each shipped arm: the paper's arm's set above, and for the
# industrial arms their singular tilt, combined twist and joint-4 limit cases.
ARM_MANEUVERS = {
    "paper": MANEUVERS,
    **{
        arm_name: {
            "singular_tilt": f"arms/{arm_name}_singular_tilt.yaml",
            "combined_twist": f"arms/{arm_name}_combined.yaml",
            "theta4_limit": f"arms/{arm_name}_theta4_limit.yaml",
        }
        for arm_name in ("abb_irb2400", "kuka_kr6r900sixx")
    },
}


PLANTS = ("kinematic", "dynamic")


def default_examples_dir():
    """The shipped scenarios' folder (package ``wristdrake.examples``)."""
    return examples_dir()


def load_maneuver(name, examples_dir=None, *, arm="paper", plant=None):
    """The :class:`~wristdrake.scenarios.scenario.Scenario` of maneuver ``name`` of ``arm``
    (:data:`ARM_MANEUVERS`), on the ``plant`` type given (default: the scenario's)."""
    maneuvers = ARM_MANEUVERS[arm]
    if name not in maneuvers:
        raise ValueError(
            f"unknown maneuver {name!r} for arm {arm!r}; known: {', '.join(maneuvers)}"
        )
    folder = Path(examples_dir) if examples_dir is not None else default_examples_dir()
    path = folder / maneuvers[name]
    if not path.is_file():
        raise ValueError(
            f"maneuver {name!r}: scenario file {str(path)!r} does not exist (pass --examples DIR)"
        )
    scenario = scen.load_scenario(path)
    if plant is not None:
        scenario.plant = scen.PlantScenario(type=plant)
        scen.check_scenario(scenario)
    return scenario
