"""Bad files and arguments: one-line errors naming the field or the value.

Each case is checked twice: from Python (a ``ValueError`` whose message names the
field) and through the command line (``wristdrake simulate``: exit status 2 and
exactly one line on stderr, ``wristdrake: error: ...``, naming the field), never
a traceback from inside Drake.
"""

import math
import re

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from wristdrake.apps import cli
from wristdrake.arms import model as arm
from wristdrake.control import controller as ctl
from wristdrake.scenarios import scenario as mut
from wristdrake.simulation import runner as simulation

ARM_SDF = (arm.models_dir() / "arm.sdf").read_text()


def _models(tmp_path):
    """Model files that are missing, malformed or lack what the controller needs."""
    files = {
        "broken.sdf": '<sdf version="1.9"><model name="x"><link name="a"/>',
        "garbage.sdf": "not xml at all {",
        "notamodel.txt": "hello",
        "no_joint4.sdf": ARM_SDF.replace("joint4", "jointX"),
        "no_probe.sdf": ARM_SDF.replace('<frame name="probe_tip"', '<frame name="probe_end"'),
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return tmp_path


# (case id, scenario YAML, a regular expression the one-line message must match)
SCENARIO_CASES = [
    ("malformed_yaml", "duration: [1, 2\n", r"not valid YAML at line 2"),
    # Text that cannot be written where a run goes (log.csv, metrics.json, a report,
    # one line of a terminal) is refused when the file is read, naming the field (a
    # lone surrogate failed after the whole run, naming no field, leaving files).
    (
        "name_lone_surrogate",
        'name: "\\ud800"\nduration: 1\n',
        r"name must be text that UTF-8 can encode, got '\\ud800'",
    ),
    ("name_nul", 'name: "a\\0b"\n', r"name must hold no control character.*'\\x00' at index 1"),
    ("name_newline", 'name: "a\\nb"\n', r"name must hold no control character"),
    ("name_esc", 'name: "\\e[31mred"\n', r"name must hold no control character.*'\\x1b'"),
    ("name_line_separator", 'name: "a\\Lb"\n', r"name must hold no control character"),
    ("hand_frame_nul", 'arm: {hand_frame: "tool\\0"}\n', r"arm\.hand_frame must hold no"),
    (
        "joint_name_surrogate",
        'arm: {joints: [a, b, c, d, e, "\\udfff"]}\n',
        r"arm\.joints\[5\] must be text that UTF-8 can encode",
    ),
    ("model_newline", 'model: "arm\\n.sdf"\n', r"model must hold no control character"),
    ("package_esc", 'packages: ["\\e"]\n', r"packages\[0\] must hold no control character"),
    ("model_arg_nul", 'model_args: {a: "x\\0"}\n', r"model_args\.a must hold no control"),
    (
        "model_arg_name_surrogate",
        'model_args: {"\\ud800": 1}\n',
        r"model_args: argument name must be text that UTF-8 can encode",
    ),
    # YAML 1.2 requires unique keys (PyYAML silently kept the last).
    (
        "duplicate_duration",
        "duration: 8\nname: x\nduration: 2\n",
        r"key 'duration' appears twice, at lines 1 and 3",
    ),
    (
        "duplicate_limit_joint",
        "position_limits_deg:\n  5: [-90, 90]\n  4: [-100, 100]\n  5: [-10, 10]\n",
        r"key 5 appears twice, at lines 2 and 4",
    ),
    (
        "duplicate_controller_block",
        "controller: {method: resolved_rate}\nduration: 1\ncontroller:\n  dead_band: 0.1\n",
        r"key 'controller' appears twice, at lines 1 and 3",
    ),
    (
        "duplicate_in_a_flow_mapping",
        "controller: {period: 0.1, period: 0.2}\n",
        r"'period'.*1 and 1",
    ),
    ("not_a_mapping", "[1, 2]\n", r"must be a mapping"),
    ("unknown_field", "durations: 8\n", r"unknown scenario field 'durations'"),
    ("unknown_controller_field", "controller: {eta: 0.1}\n", r"unknown controller field 'eta'"),
    (
        "unknown_segment_field",
        "command: [{start: 0, omega: [1, 0, 0]}]\n",
        r"command\[0\] has unknown field 'omega'",
    ),
    (
        "short_initial_positions",
        "initial_positions_deg: [0, 0, 0, 0, 0]\n",
        r"initial_positions_deg must have 6 entries, got 5",
    ),
    (
        "short_twist",
        "command: [{start: 0, twist: [1, 0, 0, 0, 0]}]\n",
        r"command\[0\]\.twist must have 6 entries, got 5",
    ),
    (
        "long_rate_limits",
        "controller: {rate_limits: [1, 1, 1, 1, 1, 1, 1]}\n",
        r"controller\.rate_limits must have 6 entries, got 7",
    ),
    (
        "limit_pair_length",
        "position_limits_deg: {4: [-10, 0, 10]}\n",
        r"position_limits_deg\.4 must have 2 entries, got 3",
    ),
    (
        "negative_rate_limit",
        "controller: {rate_limits: [0.5, 0.5, -0.5, 0.5, 0.5, 0.5]}\n",
        r"rate_limits\[2\] must be positive, got -0\.5",
    ),
    (
        "zero_rate_limit",
        "controller: {rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0]}\n",
        r"rate_limits\[5\] must be positive, got 0",
    ),
    (
        "infinite_rate_limit",
        "controller: {rate_limits: [1, 1, 1, 1, 1, .inf]}\n",
        r"controller\.rate_limits\[5\] must be a finite number, got inf",
    ),
    ("eta_zero", "controller: {dead_band: 0}\n", r"dead_band must be in \(0, 1\), got 0"),
    ("eta_one", "controller: {dead_band: 1}\n", r"dead_band must be in \(0, 1\), got 1"),
    ("eta_negative", "controller: {dead_band: -0.1}\n", r"dead_band must be in \(0, 1\)"),
    ("eta_above_one", "controller: {dead_band: 1.5}\n", r"dead_band must be in \(0, 1\)"),
    ("period_zero", "controller: {period: 0}\n", r"period must be a positive"),
    ("period_negative", "controller: {period: -0.03125}\n", r"period must be a positive"),
    ("period_nan", "controller: {period: .nan}\n", r"period must be a positive .* nan"),
    (
        "band_negative",
        "controller: {coordination_band_deg: -1}\n",
        r"coordination_band_deg must be positive",
    ),
    (
        "method_unknown",
        "controller: {method: pseudo_inverse}\n",
        r"method must be one of resolved_rate, coordinated; got 'pseudo_inverse'",
    ),
    ("method_not_string", "controller: {method: 5}\n", r"controller\.method must be a string"),
    (
        "limit_aware_not_bool",
        "controller: {limit_aware: 1}\n",
        r"controller\.limit_aware must be true or false, got 1",
    ),
    # YAML 1.2 (core schema): yes/no/on/off are words, not YAML 1.1's booleans.
    *[
        (
            f"limit_aware_{word}",
            f"controller: {{limit_aware: {word}}}\n",
            rf"controller\.limit_aware must be true or false, got '{word}'",
        )
        for word in ("yes", "no", "on", "off", "Yes", "OFF")
    ],
    ("integrator_unknown", "integrator: rk4\n", r"integrator must be one of ab2, euler"),
    (
        "limits_beyond_100_rad",
        "position_limits_deg: {4: [-10000, 10000]}\n",
        r"position_limits_deg\.4: \[-10000\.0, 10000\.0\] deg must lie within \+-5729\.6 deg",
    ),
    (
        "lower_above_upper",
        "position_limits_deg: {4: [10, -10]}\n",
        r"position_limits_deg\.4: lower 10\.0 must be below upper -10\.0",
    ),
    (
        "lower_equals_upper",
        "position_limits_deg: {2: [5, 5]}\n",
        r"position_limits_deg\.2: lower 5\.0 must be below upper 5\.0",
    ),
    ("joint_number", "position_limits_deg: {7: [-10, 10]}\n", r"joint 7 is not a joint number 1-6"),
    ("duration_zero", "duration: 0\n", r"duration must be positive"),
    ("duration_string", "duration: soon\n", r"duration must be a number, got 'soon'"),
    (
        "twist_nan",
        "command: [{start: 0, twist: [.nan, 0, 0, 0, 0, 0]}]\n",
        r"command\[0\]\.twist\[0\] must be a finite number, got nan",
    ),
    (
        "start_negative",
        "command: [{start: -1, twist: [1, 0, 0, 0, 0, 0]}]\n",
        r"command\[0\]\.start must be >= 0 s, got -1",
    ),
    (
        "starts_decrease",
        "command: [{start: 2, twist: [1, 0, 0, 0, 0, 0]}, {start: 1, twist: [0, 0, 0, 0, 0, 0]}]\n",
        r"command\[1\]\.start 1\.0 is before command\[0\]\.start",
    ),
    ("name_not_string", "name: 5\n", r"name must be a string, got 5"),
]

# Cases found when the diagram is built (the model and the limits it brings).
BUILD_CASES = [
    (
        "initial_outside_limits",
        "initial_positions_deg: [0, 0, 0, 0, 100, 0]\n",
        r"initial_positions_deg\[4\] = 100\.0 deg is outside the limits \[-95, 95\] deg of joint 5",
    ),
    ("model_missing", "model: {dir}/missing.sdf\n", r"model file '.*missing\.sdf' does not exist"),
    (
        "model_malformed_xml",
        "model: {dir}/broken.sdf\n",
        r"model '.*broken\.sdf' could not be parsed: .*XML",
    ),
    ("model_not_xml", "model: {dir}/garbage.sdf\n", r"model '.*garbage\.sdf' could not be parsed"),
    ("model_unknown_type", "model: {dir}/notamodel.txt\n", r"not a recognized type"),
]


@pytest.mark.parametrize(
    "text, pattern", [c[1:] for c in SCENARIO_CASES], ids=[c[0] for c in SCENARIO_CASES]
)
def test_load_scenario_names_the_field(text, pattern):
    """load_scenario raises ScenarioError (a ValueError), one line, naming the field."""
    with pytest.raises(ValueError) as info:
        mut.load_scenario(text=text)
    assert isinstance(info.value, mut.ScenarioError)
    message = str(info.value)
    assert "\n" not in message
    assert re.search(pattern, message), message


@pytest.mark.parametrize(
    "text, pattern", [c[1:] for c in BUILD_CASES], ids=[c[0] for c in BUILD_CASES]
)
def test_make_simulation_names_the_field(tmp_path, text, pattern):
    """The scenario loads; building its diagram raises a one-line ValueError."""
    s = mut.load_scenario(text=text.replace("{dir}", str(_models(tmp_path))))
    with pytest.raises(ValueError) as info:
        simulation.make_simulation(s)
    message = str(info.value)
    assert "\n" not in message
    assert re.search(pattern, message), message


@pytest.mark.parametrize(
    "text, pattern",
    [c[1:] for c in SCENARIO_CASES + BUILD_CASES],
    ids=[c[0] for c in SCENARIO_CASES + BUILD_CASES],
)
def test_cli_prints_one_line_and_exits_2(tmp_path, capfd, text, pattern):
    """``wristdrake simulate BAD.yaml``: exit 2, one line on stderr (Drake's own log
    output included, read at the file-descriptor level), nothing written."""
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace("{dir}", str(_models(tmp_path))))
    out = tmp_path / "out"
    status = cli.main(["simulate", str(path), "--out", str(out)])
    captured = capfd.readouterr()
    assert status == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("wristdrake: error: ")
    assert re.search(pattern, lines[0]), lines[0]
    assert not (out / "log.csv").exists()


def test_cli_missing_scenario_file(tmp_path, capfd):
    """A scenario path that does not exist: exit 2, the path named."""
    status = cli.main(["simulate", str(tmp_path / "nope.yaml"), "--out", str(tmp_path)])
    err = capfd.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1
    assert "nope.yaml' does not exist" in err[0]


def test_cli_missing_argument(examples, capfd):
    """``wristdrake simulate`` without --out: exit 2, the argument named."""
    status = cli.main(["simulate", str(examples / "basic_coordinated.yaml")])
    err = capfd.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1
    assert "--out" in err[0]


# --- Python API: ControllerConfig and the controller's ports ---------------------


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(rate_limits=(0.5,) * 5), r"rate_limits must have 6 entries, got 5"),
        (dict(rate_limits=(0.5, 0.5, 0.5, -1.0, 0.5, 0.5)), r"rate_limits\[3\] must be positive"),
        (dict(rate_limits=(0.5, 0.5, 0.5, 0.5, 0.0, 0.5)), r"rate_limits\[4\] must be positive"),
        (dict(dead_band=0.0), r"dead_band must be in \(0, 1\), got 0\.0"),
        (dict(dead_band=1.0), r"dead_band must be in \(0, 1\), got 1\.0"),
        (dict(period=0.0), r"period must be a positive finite number, got 0\.0"),
        (dict(period=-1.0), r"period must be a positive finite number, got -1\.0"),
        (
            dict(position_lower=(0.0,) * 6, position_upper=(1.0, 1.0, -1.0, 1.0, 1.0, 1.0)),
            r"position limits of joint 3: lower 0\.0 must be below upper -1\.0",
        ),
        (dict(position_lower=(0.0,) * 7), r"position_lower must have 6 entries, got 7"),
        (dict(method="jacobian_transpose"), r"method must be one of"),
        (dict(integrator="rk4"), r"integrator must be one of ab2, euler; got 'rk4'"),
        (dict(limit_aware="yes"), r"limit_aware must be true or false, got 'yes'"),
    ],
)
def test_controller_config_names_the_field(kwargs, pattern):
    """ControllerConfig validates every field (one-line ValueError naming it)."""
    with pytest.raises(ValueError, match=pattern) as info:
        ctl.ControllerConfig(**kwargs)
    assert "\n" not in str(info.value)


def _user_diagram():
    builder = DiagramBuilder()
    from pydrake.multibody.plant import MultibodyPlant

    plant = builder.AddSystem(MultibodyPlant(0.0))
    handles = arm.add_arm(plant)
    plant.Finalize()
    return builder, plant, handles


@pytest.mark.parametrize("source, size", [("twist_source", 3), ("positions_source", 7)])
def test_add_wrist_controller_checks_port_sizes(source, size):
    """add_wrist_controller: a source port of the wrong size is a ValueError naming it."""
    builder, plant, handles = _user_diagram()
    port = builder.AddSystem(ConstantVectorSource(np.zeros(size))).get_output_port()
    with pytest.raises(ValueError, match=rf"{source} must be a port of size 6, got size {size}"):
        simulation.add_wrist_controller(
            builder, plant, handles, config=ctl.ControllerConfig(), **{source: port}
        )


@pytest.mark.parametrize("port_name", ["commanded_twist", "joint_positions"])
def test_direct_connect_with_wrong_size_is_a_one_line_drake_error(port_name):
    """builder.Connect by hand: Drake itself refuses at Connect time with a one-line
    RuntimeError that names the controller's port and both sizes (documented)."""
    builder = DiagramBuilder()
    controller = builder.AddSystem(ctl.WristRateController())
    source = builder.AddSystem(ConstantVectorSource(np.zeros(3)))
    with pytest.raises(RuntimeError) as info:
        builder.Connect(source.get_output_port(), controller.GetInputPort(port_name))
    message = str(info.value)
    assert "\n" not in message
    assert re.search(
        rf"Mismatched vector sizes .*\(size 3\) to input port {port_name} "
        r"of System .*WristRateController.*\(size 6\)",
        message,
    ), message


def test_add_arm_missing_file_names_it(tmp_path):
    """arm.add_arm with a path that does not exist: ValueError naming the path."""
    from pydrake.multibody.plant import MultibodyPlant

    missing = str(tmp_path / "arm_v2.sdf")
    with pytest.raises(ValueError, match=re.escape(f"model file {missing!r} does not exist")):
        arm.add_arm(MultibodyPlant(0.0), url=missing)


def test_integrator_rejects_initial_positions_outside_limits():
    """JointRateIntegrator names the joint and the value (rad)."""
    from wristdrake.station.integrator import JointRateIntegrator

    with pytest.raises(
        ValueError, match=r"initial_positions\[4\] = .*2\.0.* rad is outside .* of joint 5"
    ):
        JointRateIntegrator(
            period=1 / 32,
            scheme="ab2",
            lower=[-1.0] * 6,
            upper=[1.0] * 6,
            initial_positions=[0, 0, 0, 0, 2.0, 0],
        )
    with pytest.raises(ValueError, match=r"period must be a positive number of seconds"):
        JointRateIntegrator(
            period=math.inf,
            scheme="ab2",
            lower=[-1.0] * 6,
            upper=[1.0] * 6,
            initial_positions=[0.0] * 6,
        )


@pytest.mark.parametrize("source, size", [("twist_source", 3), ("positions_source", 7)])
def test_a_refused_add_wrist_controller_leaves_the_builder_as_it_was(source, size):
    """A port refused by add_wrist_controller adds nothing: the corrected retry on the same
    builder builds (before, the refused call had added the controller, and the retry
    ended the interpreter in Drake's NamesAreUniqueAndNonEmpty, a SystemExit)."""
    builder, plant, handles = _user_diagram()
    before = len(builder.GetSystems())
    port = builder.AddSystem(ConstantVectorSource(np.zeros(size))).get_output_port()
    with pytest.raises(ValueError, match=rf"{source} must be a port of size 6"):
        simulation.add_wrist_controller(
            builder, plant, handles, config=ctl.ControllerConfig(), **{source: port}
        )
    assert len(builder.GetSystems()) == before + 1  # the bad source only
    assert not builder.HasSubsystemNamed("controller")
    good = builder.AddSystem(ConstantVectorSource(np.zeros(6))).get_output_port()
    simulation.add_wrist_controller(
        builder, plant, handles, config=ctl.ControllerConfig(), **{source: good}
    )
    diagram = builder.Build()
    assert diagram.GetSubsystemByName("controller") is not None


def _bad_sources(builder):
    """(keyword arguments, error type, message pattern) of calls add_wrist_controller
    refuses: each argument named, before anything is added."""
    from pydrake.common.value import Value
    from pydrake.systems.primitives import ConstantValueSource, Integrator

    stray = ConstantVectorSource(np.zeros(6))  # not added to the builder
    q = builder.AddSystem(Integrator(6))
    text = builder.AddSystem(ConstantValueSource(Value("x")))
    return [
        (
            dict(twist_source=stray.get_output_port()),
            ValueError,
            r"twist_source: the port 'y0' "
            r"is of a system that is not in this builder",
        ),
        (
            dict(positions_source=stray.get_output_port()),
            ValueError,
            r"positions_source: the "
            r"port 'y0' is of a system that is not in this builder",
        ),
        (dict(twist_source="y0"), TypeError, r"twist_source must be an output port.*'y0'"),
        (
            dict(positions_source=q.get_input_port()),
            TypeError,
            r"positions_source must be an "
            r"output port",
        ),
        (
            dict(twist_source=text.get_output_port()),
            ValueError,
            r"twist_source must be a port "
            r"of size 6, got an abstract-valued port",
        ),
        (dict(config={"dead_band": 1e-3}), TypeError, r"config must be a ControllerConfig.*dict"),
        (dict(config=None), TypeError, r"config must be a ControllerConfig.*NoneType"),
    ]


@pytest.mark.parametrize("case", range(7))
def test_a_refused_source_or_config_leaves_the_builder_as_it_was(case):
    """A port of a system outside the builder, a name given as a port, an input port, an
    abstract port, a mapping as config: a TypeError or ValueError naming the argument,
    nothing added, and the corrected call on the same builder builds (before: the stray
    port's RuntimeError came after the controller was added, so the retry was refused
    with "the builder already holds a system named 'controller'"; text and a dict were
    AttributeErrors)."""
    builder, plant, handles = _user_diagram()
    kwargs, error, pattern = _bad_sources(builder)[case]
    before = len(builder.GetSystems())
    call = {"config": ctl.ControllerConfig(), **kwargs}
    with pytest.raises(error, match=pattern) as info:
        simulation.add_wrist_controller(builder, plant, handles, **call)
    assert "\n" not in str(info.value)
    assert len(builder.GetSystems()) == before
    assert not builder.HasSubsystemNamed("controller")
    good = builder.AddSystem(ConstantVectorSource(np.zeros(6))).get_output_port()
    simulation.add_wrist_controller(
        builder, plant, handles, config=ctl.ControllerConfig(), twist_source=good
    )
    assert builder.Build().GetSubsystemByName("controller") is not None


def test_a_plant_outside_the_builder_is_refused_before_anything_is_added():
    from pydrake.multibody.plant import MultibodyPlant

    builder = DiagramBuilder()
    plant = MultibodyPlant(0.0)  # not added to the builder
    handles = arm.add_arm(plant)
    plant.Finalize()
    with pytest.raises(ValueError, match=r"plant is not a system of this builder"):
        simulation.add_wrist_controller(builder, plant, handles, config=ctl.ControllerConfig())
    assert len(builder.GetSystems()) == 0
    with pytest.raises(TypeError, match=r"builder must be a DiagramBuilder"):
        simulation.add_wrist_controller(None, plant, handles, config=ctl.ControllerConfig())


def test_add_wrist_controller_refuses_a_name_the_builder_holds():
    """A second controller under a name already in the builder: a ValueError naming it,
    before anything is added (not Drake's SystemExit at Build)."""
    builder, plant, handles = _user_diagram()
    simulation.add_wrist_controller(builder, plant, handles, config=ctl.ControllerConfig())
    before = len(builder.GetSystems())
    with pytest.raises(ValueError, match=r"name 'controller': the builder already holds"):
        simulation.add_wrist_controller(builder, plant, handles, config=ctl.ControllerConfig())
    assert len(builder.GetSystems()) == before
    second = simulation.add_wrist_controller(
        builder, plant, handles, config=ctl.ControllerConfig(), name="second"
    )
    assert second.get_name() == "second"


@pytest.mark.parametrize(
    "twist", ["[1.0e155, 0, 0, 0, 0, 0]", "[0, 0, 0, 1.0e155, 0, 0]", "[0, -1.0e300, 0, 0, 0, 0]"]
)
def test_a_command_too_large_to_analyse_is_one_line_exit_2(tmp_path, capsys, twist):
    # Found by a hostile run: a finite twist of 1e155 ran, then the analysis of its
    # ideal motion overflowed (an IndexError traceback; for a linear one an internal
    # message naming nothing). The scenario check now names the value.
    path = tmp_path / "big.yaml"
    path.write_text(f"duration: 1.0\ncommand: [{{start: 0, twist: {twist}}}]\n")
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "is beyond +-1e+100" in err, err
    assert not (tmp_path / "out").exists()


def test_a_command_at_the_scenario_bound_runs_and_is_analysed(tmp_path):
    # 1e100 rad/s and m/s (MAX_SCENARIO_TWIST): scaled by the controller, analysed.
    path = tmp_path / "ok.yaml"
    path.write_text("duration: 1.0\ncommand: [{start: 0, twist: [1.0e100, 0, 0, 0, 0, 1.0e100]}]\n")
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "metrics.json").exists()
