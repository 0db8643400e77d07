"""The method's one parameter type and its checks (wristdrake.control.config), and the scenario
block that spells it in the file's units."""

import dataclasses
import math

import numpy as np
import pytest

import wristdrake.control.config as mut
from wristdrake.arms import model as arm
from wristdrake.control import controller, resolved_rate
from wristdrake.scenarios import scenario as scen


@pytest.mark.parametrize(
    "x, number, finite",
    [
        (1, True, True),
        (1.5, True, True),
        (np.float32(0.25), True, True),
        (np.int64(3), True, True),
        (np.float64("nan"), True, False),
        (math.inf, True, False),
        (10**400, True, False),  # float() overflows: not finite, and no OverflowError
        (2**1024 - 1, True, False),  # 1024 bits, still beyond the largest float
        (True, False, False),
        (np.bool_(True), False, False),
        ("1.5", False, False),
        (None, False, False),
    ],
)
def test_is_number_takes_numpy_scalars_and_refuses_bools(x, number, finite):
    assert mut.is_number(x) is number
    assert mut.is_finite_number(x) is finite


def test_numpy_scalars_are_stored_as_floats_and_bools():
    c = mut.ControllerConfig(
        dead_band=np.float32(0.5), period=np.int64(1), limit_aware=np.bool_(True)
    )
    assert type(c.dead_band) is float and c.dead_band == 0.5
    assert type(c.period) is float and c.period == 1.0
    assert c.limit_aware is True


@pytest.mark.parametrize(
    "kwargs, field, pattern",
    [
        (dict(dead_band=True), "dead_band", r"^dead_band must be in \(0, 1\), got True$"),
        (
            dict(period=10**400),
            "period",
            r"^period must be a positive finite number, got an integer of 401 digits$",
        ),
        (dict(period=2**1024 - 1), "period", r"^period must be a positive finite number"),
        (dict(coordination_band=2**1024 - 1), "coordination_band", r"^coordination_band must"),
        (
            dict(rate_limits=(2**1024 - 1,) * 6),
            "rate_limits",
            r"^rate_limits\[0\] must be a finite",
        ),
        (
            dict(rate_limits=(math.inf,) * 6),
            "rate_limits",
            r"^rate_limits\[0\] must be a finite number, got inf$",
        ),
        (dict(limits_from_model=(True,)), "limits_from_model", r"set by the constructor"),
        (dict(coordination_band=math.pi / 2), "coordination_band", r"below pi/2 rad"),
        (dict(rate_limits=(0.5,) * 5 + (np.nan,)), "rate_limits", r"^rate_limits\[5\] must be"),
        (dict(method=5), "method", r"^method must be one of resolved_rate, coordinated; got 5$"),
        (dict(compiled=1), "compiled", r"^compiled must be true or false, got 1$"),
    ],
)
def test_a_bad_value_is_a_parameter_error_naming_the_field(kwargs, field, pattern):
    with pytest.raises(mut.ParameterError, match=pattern) as info:
        mut.ControllerConfig(**kwargs)
    assert info.value.field == field and isinstance(info.value, ValueError)


def test_the_controller_module_exports_the_one_type():
    assert controller.ControllerConfig is mut.ControllerConfig
    assert controller.METHODS is mut.METHODS


def test_the_scenario_block_defaults_are_the_configs():
    """The file's defaults are the config's (written once): the default scenario gives
    exactly ControllerConfig() with the scenario's AB2 integrator and given limits."""
    limits = dict(
        lower=mut.DEFAULT_LOWER, upper=mut.DEFAULT_UPPER, rate_limits=mut.PAPER_RATE_LIMITS
    )
    got = scen.controller_config(scen.Scenario(), **limits)
    assert got == dataclasses.replace(mut.ControllerConfig(), integrator="ab2")
    # 0.01 deg in the file is the config's band to the last bit.
    assert scen.ControllerScenario().coordination_band_deg == 0.01
    assert got.coordination_band == mut.ControllerConfig().coordination_band


@pytest.mark.parametrize(
    "text, pattern",
    [
        (
            "controller: {coordination_band_deg: 90}\n",
            r"^controller\.coordination_band_deg must be positive and below 90 \(deg\), got 90\.0$",
        ),
        (
            "controller: {coordination_band_deg: .nan}\n",
            r"^controller\.coordination_band_deg must be positive .*, got nan$",
        ),
        ("integrator: rk4\n", r"^integrator must be one of ab2, euler; got 'rk4'$"),
        (
            "controller: {dead_band: 2.0}\n",
            r"^controller: dead_band must be in \(0, 1\), got 2\.0$",
        ),
    ],
)
def test_the_scenario_names_the_files_field(text, pattern):
    """The config's check, named as the file spells the field (degrees for the band,
    the integrator as the scenario's own field)."""
    with pytest.raises(scen.ScenarioError, match=pattern):
        scen.load_scenario(text=text)


def test_the_canonical_view_keeps_limits_beyond_100_rad():
    """ABB IRB 2400: joint 3's canonical offset (pi/2) maps a model limit of +-100 rad
    (the widest a config takes) beyond 100 rad; the view holds
    ArmKinematics.canonical_limits of them as they are, not checked again."""
    plant, handles = arm.make_arm_plant(
        url="package://wristdrake/abb_irb2400.urdf", spec=arm.ArmSpec(hand_frame="tool0")
    )
    kin = arm.fit_arm_kinematics(plant, handles)
    wide = (resolved_rate.MAX_ABS_LIMIT,) * 6
    c = mut.ControllerConfig(position_lower=tuple(-x for x in wide), position_upper=wide, arm=kin)
    lo, hi = kin.canonical_limits(c.position_lower, c.position_upper)
    assert max(np.max(np.abs(lo)), np.max(np.abs(hi))) > resolved_rate.MAX_ABS_LIMIT
    assert c.canonical.position_lower == tuple(lo)
    assert c.canonical.position_upper == tuple(hi)
    assert c.canonical.arm.canonical_is_model
    assert c.position_lower == tuple(-x for x in wide)  # the config itself is unchanged


def test_replace_keeps_the_limits_the_model_gives():
    # dataclasses.replace() of a config whose limits are the model's keeps them the
    # model's (add_wrist_controller takes them from the plant); a limit the copy
    # changes is given.
    base = mut.ControllerConfig()
    assert base.limits_from_model == (True, True, True)
    assert dataclasses.replace(base, method="resolved_rate").limits_from_model == (True, True, True)
    changed = dataclasses.replace(base, rate_limits=(1.0,) * 6)
    assert changed.limits_from_model == (False, True, True)
    assert changed.rate_limits == (1.0,) * 6
    given = mut.ControllerConfig(rate_limits=(0.5,) * 6)
    assert given.limits_from_model == (False, True, True)
    assert dataclasses.replace(given, dead_band=0.1).limits_from_model == (False, True, True)
    assert given == base  # the flags are not part of the parameters' equality


def test_every_parameter_has_its_schema_and_the_file_view_is_made_from_it():
    """Each field (but the constructor's limits_from_model) carries its doc, unit, check
    and file key; the scenario's controller block has exactly the file keys, with the
    config's defaults in the file's unit (degrees: the config's radians / DEG)."""
    names = [f.name for f in dataclasses.fields(mut.ControllerConfig)]
    assert [f.name for f in mut.PARAMETERS] == [n for n in names if n != "limits_from_model"]
    for f in mut.PARAMETERS:
        assert f.metadata["doc"] and isinstance(f.metadata["check"], mut.Check), f.name
        key = f.metadata["file_key"]
        assert key is None or key.endswith("_deg") == (f.metadata["file_scale"] == mut.DEG)
    view = scen.ControllerScenario()
    keys = [key for _, key, _ in mut.file_parameters()]
    assert [f.name for f in dataclasses.fields(scen.ControllerScenario)] == keys
    assert keys == [
        "method",
        "dead_band",
        "coordination_band_deg",
        "rate_limits",
        "period",
        "arm_singular_threshold",
        "arm_max_damping",
        "limit_aware",
        "singular_tolerance_deg",
    ]
    assert view.rate_limits is None  # the model's
    assert view.singular_tolerance_deg == 0.0 and view.period == 1 / 32
    assert math.isclose(
        view.coordination_band_deg * mut.DEG, mut.ControllerConfig().coordination_band
    )


@pytest.mark.parametrize(
    "field, hostile",
    [
        (f.name, hostile)
        for f in mut.PARAMETERS
        for hostile in ("1e-3", None, [1.0] * 5, float("nan"))
        # None is "the model's" for the limits
        if not (hostile is None and f.name in ("rate_limits", "position_lower", "position_upper"))
    ],
)
def test_each_fields_check_refuses_a_hostile_value_in_one_line_naming_it(field, hostile):
    """Text, null, a short list, NaN: every field's schema check refuses them (none of
    them is valid anywhere) with a ParameterError that names the field first."""
    with pytest.raises(mut.ParameterError) as info:
        mut.ControllerConfig(**{field: hostile})
    assert info.value.field == field
    message = str(info.value)
    assert message.startswith(field) and "\n" not in message, message


def test_kernel_values_are_the_fields_as_the_kernel_reads_them():
    """By field name: the choices and the flag as 1.0 / 0.0, the numbers as stored, the
    limits as the canonical view's, the filter as arm_filter."""
    c = mut.ControllerConfig(
        method="resolved_rate", integrator="ab2", limit_aware=False, dead_band=1e-3
    )
    got = mut.kernel_values(c)
    assert (got["method"], got["integrator"], got["limit_aware"]) == (0.0, 1.0, 0.0)
    assert got["dead_band"] == 1e-3 and got["rate_limits"] == c.rate_limits
    assert got["position_lower"] == c.canonical.position_lower
    assert (got["arm_singular_threshold"], got["arm_max_damping"]) == c.arm_filter
    assert "arm" not in got and "compiled" not in got
    assert mut.kernel_values(mut.ControllerConfig())["method"] == 1.0  # coordinated


def test_the_parameter_table_in_the_docs_is_the_generated_one():
    """docs/controller.md holds parameter_table() between its markers, as generated (to
    refresh it, paste wristdrake.control.config.parameter_table() there)."""
    from pathlib import Path

    page = (Path(__file__).parents[2] / "docs" / "controller.md").read_text()
    start = "<!-- parameter-table: wristdrake.control.config.parameter_table() -->\n"
    assert page.count(start) == 1
    committed = page.split(start)[1].split("<!-- /parameter-table -->")[0]
    assert committed == mut.parameter_table()
    for f in mut.PARAMETERS:  # one row per field, as the schema says
        assert f"| `{f.name}` |" in committed


@pytest.mark.parametrize("scheme", ["ab2", "euler"])
def test_a_config_alone_says_euler_and_a_scenarios_config_its_integrator(scheme):
    """The two defaults differ on purpose (docs/controller.md's table): a config alone
    cannot know its diagram's integrator and says "euler" (a rate held over the period);
    a scenario's default is the paper's AB2, and every simulation the library builds
    gives its controller the scheme of the integrator it builds."""
    from wristdrake.simulation import runner

    assert mut.ControllerConfig().integrator == "euler"
    assert scen.Scenario().integrator == "ab2"
    assert scen.load_scenario(data={}).integrator == "ab2"
    sim = runner.make_simulation(scen.load_scenario(data={"integrator": scheme}))
    assert sim.controller.config.integrator == scheme
    assert sim.integrator._ab2 == (scheme == "ab2")  # the integrator built: that scheme
