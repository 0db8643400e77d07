"""The scenarios shipped with the package, found by name.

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
    """The :class:`~wristdrake.scenario.Scenario` of the shipped scenario ``name``."""
    from wristdrake import scenario as scen

    return scen.load_scenario(scenario_path(name))
