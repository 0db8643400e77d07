"""One name per helper: each shared helper defined once in the package, imported elsewhere.

Read from the source with ``ast`` (module-level assignments, functions and classes), so a
second copy under the same name, or under its former name, fails here.
"""

import ast
import math
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "wristdrake"

# name -> the one module (path under wristdrake/) that defines it.
HELPERS = {
    "DEG": "control/config.py",
    "rotation_angle": "arms/kinematics.py",
    "Progress": "apps/cli.py",
    "Status": "control/status.py",
    "Mode": "control/status.py",
    "Fault": "control/status.py",
}
# Former names of those helpers (or copies of pydrake's systems): defined nowhere now.
GONE = ("_rotation_angle", "ProgressBar", "_progress", "_PassThrough", "PassThrough")


def _definitions():
    """name -> the modules (paths under wristdrake/) defining it at module level."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                names = [node.name]
            elif isinstance(node, ast.Assign):
                names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            else:
                continue
            for name in names:
                found.setdefault(name, []).append(str(path.relative_to(PACKAGE)))
    return found


DEFINITIONS = _definitions()


@pytest.mark.parametrize("name", sorted(HELPERS))
def test_each_helper_is_defined_once(name):
    assert DEFINITIONS.get(name) == [HELPERS[name]]


@pytest.mark.parametrize("name", GONE)
def test_former_names_are_gone(name):
    assert name not in DEFINITIONS, DEFINITIONS.get(name)


def test_the_importers_use_the_one_deg():
    """scenarios, reproduce and teleop read DEG from control.config (the same object),
    and it is pi/180 (a degree in radians)."""
    from wristdrake.apps import reproduce, teleop
    from wristdrake.control import config
    from wristdrake.scenarios import scenario

    assert scenario.DEG is reproduce.DEG is teleop.DEG is config.DEG
    assert config.DEG * 180.0 == pytest.approx(math.pi, rel=1e-15)


def test_the_station_fans_the_rates_out_with_drakes_pass_through():
    """The dynamic station's ``rates`` system is pydrake's PassThrough of size 6 with
    ports u and y (those of the LeafSystem it replaced); the exported input keeps its
    name ``joint_rates``."""
    from pydrake.systems.primitives import PassThrough

    from wristdrake.scenarios import catalog
    from wristdrake.station import station

    s = catalog.load_example("basic_coordinated")
    s.plant.type = "dynamic"
    diagram = station.make_station(s).diagram
    rates = diagram.GetSubsystemByName("rates")
    assert isinstance(rates, PassThrough)
    assert (rates.get_input_port().get_name(), rates.get_output_port().get_name()) == ("u", "y")
    assert rates.get_input_port().size() == 6
    assert diagram.GetInputPort("joint_rates").size() == 6


# Modules split in two or more: the former module still reads every public name of the
# modules its code went to (``from wristdrake.arms import model as arm;
# arm.fit_arm_kinematics``, ``from wristdrake.sweeps import engine as sweep;
# sweep.load_spec``: docs/arms.md, docs/sweeps.md).
SPLITS = {
    "arms/model.py": ("arms/fit.py",),
    "sweeps/engine.py": ("sweeps/spec.py", "sweeps/report.py", "sweeps/cluster.py"),
}


def _module(path):
    import importlib

    return importlib.import_module("wristdrake." + path.removesuffix(".py").replace("/", "."))


@pytest.mark.parametrize("former", sorted(SPLITS))
def test_a_split_module_still_reads_the_names_that_left_it(former):
    old = _module(former)
    for path in SPLITS[former]:
        new = _module(path)
        names = [n for n, where in DEFINITIONS.items() if path in where and not n.startswith("_")]
        assert names, path
        for name in names:
            assert getattr(old, name) is getattr(new, name), (former, path, name)
    with pytest.raises(AttributeError, match="'no_such_name'"):
        old.no_such_name  # noqa: B018
