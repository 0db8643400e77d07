"""The scenarios shipped with the package, found by name, and the maneuvers of each arm.

The source tree's top-level ``examples/`` folder is installed as the package
``wristdrake.examples`` (as ``models/`` is installed as ``wristdrake.models``), so the
same lookup works from a clone, an editable install and a wheel, whatever the working
directory. A scenario's name is its path inside that folder without ``.yaml``:
``basic_coordinated``, ``compare/lost_axis``; a file of named scenarios (a set,
:func:`wristdrake.scenarios.load_scenario`) ships each under its own name, its path
``FILE#NAME`` (``dead_band_1e-3``, the five dead bands of ``dead_band.yaml``; their
``.yaml`` names of before, ``dead_band_1e-3.yaml``, are found too).

>>> scenario_path("dead_band_1e-3").name
'dead_band.yaml#dead_band_1e-3'

>>> "basic_coordinated" in scenario_names()
True
>>> scenario_path("compare/lost_axis").name
'lost_axis.yaml'
"""

import importlib.resources
import re
from pathlib import Path

from wristdrake.scenarios import scenario as scen

_SET_LINE = re.compile(r"^scenarios:", re.M)


def examples_dir():
    """The folder of the shipped scenarios and example scripts (a ``Path``)."""
    return Path(str(importlib.resources.files("wristdrake.examples")))


def _shipped():
    """{name: file} of every shipped scenario: a file's path inside the folder without
    ``.yaml``, and each named scenario of a set file (``dead_band.yaml`` holds
    ``dead_band_1e-5`` ... ``dead_band_1e-1``) as ``FILE#NAME``."""
    root = examples_dir()
    out = {}
    for p in root.rglob("*.yaml"):
        name = p.relative_to(root).with_suffix("").as_posix()
        if name.startswith("sweeps/"):  # sweep specs
            continue
        text = p.read_text()
        # Only a file with a top-level scenarios: line is read (a set, as shipped).
        members = scen.set_names(scen.parse_yaml(text)) if _SET_LINE.search(text) else None
        if members is None:
            out[name] = p
        for member in members or ():
            folder = name.rpartition("/")[0]
            out[f"{folder}/{member}" if folder else member] = Path(f"{p}#{member}")
    return out


def scenario_names():
    """Every shipped scenario's name, sorted (``compare/...`` after the paper's; the
    sweep specs of ``sweeps/`` are not scenarios)."""
    return sorted(_shipped(), key=lambda name: (name.count("/"), name))


def scenario_path(name):
    """The file of the shipped scenario ``name`` (``.yaml`` may be given or not).

    A named scenario of a set file is ``FILE#NAME``, which
    :func:`wristdrake.scenarios.load_scenario` reads. Only the names of
    :func:`scenario_names` are found: a name is never joined onto
    the folder as a path, so ``../x`` or an absolute path finds nothing.

    Raises:
        ValueError: ``name`` is not a shipped scenario (the message lists them).
    """
    text = str(name)
    key = text[: -len(".yaml")] if text.endswith(".yaml") else text
    shipped = _shipped()
    if key not in shipped:
        names = scenario_names()
        raise ValueError(f"{text!r} is not a shipped scenario; shipped: {', '.join(names)}")
    return shipped[key]


def resolve_scenario(arg):
    """A scenario argument as a file to load: an existing file wins, then a shipped name.

    Args:
        arg: a path to a scenario YAML file (``FILE#NAME``: the scenario ``NAME`` of
            a set file), or a shipped scenario's name.

    Returns:
        ``arg`` itself when it names an existing file, else the shipped file.

    Raises:
        ValueError: neither (one line naming ``arg`` and listing the shipped names).
    """
    if not str(arg).strip():
        raise ValueError("scenario file name is empty")

    if Path(arg).exists() or Path(scen.split_member(arg)[0]).exists():
        return arg  # a file (FILE#NAME: a set's), or a folder the loader names as such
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
