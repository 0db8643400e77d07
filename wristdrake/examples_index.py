"""The scenarios shipped with the package, found by name.

The source tree's top-level ``examples/`` folder is installed as the package
``wristdrake.examples`` (as ``models/`` is installed as ``wristdrake.models``), so the
same lookup works from a clone, an editable install and a wheel, whatever the working
directory. A scenario's name is its path inside that folder without ``.yaml``:
``basic_coordinated``, ``compare/lost_axis``; a file of named scenarios (a set,
:func:`wristdrake.scenario.load_scenario`) ships each under its own name, its path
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

_SET_LINE = re.compile(r"^scenarios:", re.M)


def examples_dir():
    """The folder of the shipped scenarios and example scripts (a ``Path``)."""
    return Path(str(importlib.resources.files("wristdrake.examples")))


def _shipped():
    """{name: file} of every shipped scenario: a file's path inside the folder without
    ``.yaml``, and each named scenario of a set file (``dead_band.yaml`` holds
    ``dead_band_1e-5`` ... ``dead_band_1e-1``) as ``FILE#NAME``."""
    from wristdrake import scenario as scen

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
    :func:`wristdrake.scenario.load_scenario` reads. Only the names of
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
    from wristdrake import scenario as scen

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
    """The :class:`~wristdrake.scenario.Scenario` of the shipped scenario ``name``."""
    from wristdrake import scenario as scen

    return scen.load_scenario(scenario_path(name))
