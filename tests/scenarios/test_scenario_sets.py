"""A scenario file of named scenarios (a set: examples/dead_band.yaml) and the one
type-driven check of a scenario file's shape (wristdrake.scenarios.scenario)."""

import dataclasses
import typing
from pathlib import Path

import pytest

import wristdrake.scenarios.scenario as mut
from wristdrake.apps import cli, reproduce
from wristdrake.scenarios import catalog as examples_index

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
# Paper fig. 6: the basic resolved-rate maneuver with eta = 1e-5 ... 1e-1.
ETAS = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1)


@pytest.mark.parametrize("eta", ETAS)
def test_each_dead_band_scenario_is_the_basic_resolved_rate_one_with_its_eta(eta):
    """The five named scenarios of dead_band.yaml are basic_resolved_rate.yaml (the
    paper's basic maneuver, resolved rate, eta = 1e-5) with fig. 6's eta and a name:
    by the old name, by FILE#NAME and by name=."""
    name = reproduce.dead_band_name(eta)
    got = examples_index.load_example(name)
    want = mut.load_scenario(EXAMPLES / "basic_resolved_rate.yaml")
    want.controller.dead_band = eta
    want.name = f"dead band eta = {name.removeprefix('dead_band_')} (fig. 6)"
    assert got == want
    assert mut.load_scenario(f"{EXAMPLES / 'dead_band.yaml'}#{name}") == got
    assert mut.load_scenario(EXAMPLES / "dead_band.yaml", name=name) == got
    assert examples_index.load_example(f"{name}.yaml") == got  # the old file's name


def test_reproduce_loads_the_six_paper_maneuvers_from_the_shipped_files():
    s = reproduce.paper_scenarios()
    assert set(reproduce.PAPER_MANEUVERS) <= set(s)
    assert [s[reproduce.dead_band_name(e)].controller.dead_band for e in ETAS] == list(ETAS)


def test_a_set_merges_each_scenario_over_common_key_by_key():
    text = """
common:
  duration: 2.0
  controller: {method: resolved_rate, dead_band: 0.1}
  command: [{start: 0, twist: [0.5, 0, 0, 0, 0, 0]}]
scenarios:
  a: {controller: {dead_band: 0.2}}
  b: {command: [{start: 0, twist: [0, 0.5, 0, 0, 0, 0]}], duration: 1.0}
"""
    a = mut.load_scenario(text=text, name="a")
    b = mut.load_scenario(text=text, name="b")
    assert (a.controller.method, a.controller.dead_band, a.duration) == ("resolved_rate", 0.2, 2)
    assert (b.controller.dead_band, b.duration, b.command[0].twist[1]) == (0.1, 1.0, 0.5)
    assert len(b.command) == 1  # a list is replaced, not appended to


@pytest.mark.parametrize(
    "text, name, pattern",
    [
        ("scenarios: {a: {}}\n", None, r"holds the named scenarios a and no name; give one"),
        ("scenarios: {a: {}}\n", "b", r"holds the named scenarios a and no scenario 'b'"),
        ("duration: 1.0\n", "a", r"is one scenario, not a set of named ones; leave out #a"),
        ("scenarios: {}\n", "a", r"scenarios is empty"),
        ("scenarios: [a, b]\n", "a", r"scenarios must be a mapping, got \['a', 'b'\]"),
        ("scenarios: {a: 5}\n", "a", r"scenario set: a must be a mapping of fields"),
        ("scenarios: {a b: {}}\n", "a b", r"the name 'a b' must be letters, digits and _\.\+-"),
        ("scenarios: {a: {}}\ncommon: 5\n", "a", r"common must be a mapping, got 5"),
        ("scenarios: {a: {}}\nduration: 1\n", "a", r"only the fields common, scenarios; got 'dur"),
        ("scenarios: {a: {bogus: 1}}\n", "a", r"unknown scenario field 'bogus'"),
        (
            "common: {controller: {dead_band: 2}}\nscenarios: {a: {}}\n",
            "a",
            r"controller: dead_band must be in \(0, 1\), got 2",
        ),
    ],
)
def test_a_bad_set_or_name_is_one_line_naming_it(text, name, pattern):
    with pytest.raises(mut.ScenarioError, match=pattern) as info:
        mut.load_scenario(text=text, name=name)
    assert "\n" not in str(info.value)


def test_simulate_a_set_file_without_a_name_is_one_line_and_status_2(tmp_path, capsys):
    status = cli.main(["simulate", str(EXAMPLES / "dead_band.yaml"), "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "\n" not in err
    assert err.startswith("wristdrake: error: scenario file ")
    assert "dead_band_1e-5, dead_band_1e-4, dead_band_1e-3, dead_band_1e-2, dead_band_1e-1" in err


def test_a_set_member_path_resolves_as_given():
    arg = f"{EXAMPLES / 'dead_band.yaml'}#dead_band_1e-2"
    assert examples_index.resolve_scenario(arg) == arg
    assert examples_index.scenario_path("dead_band_1e-2") == Path(
        arg.replace(str(EXAMPLES), str(examples_index.examples_dir()))
    )


def _fields(schema, prefix=""):
    """(dotted name, type) of every field of the scenario's dataclasses, walked here."""
    for f in dataclasses.fields(schema):
        tp = typing.get_type_hints(schema)[f.name]
        if dataclasses.is_dataclass(tp):
            yield from _fields(tp, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", tp


FIELDS = list(_fields(mut.Scenario))


def _text(name, value):
    *blocks, key = name.split(".")
    data = {key: value}
    for block in reversed(blocks):
        data = {block: data}
    return data


@pytest.mark.parametrize("name", [n for n, _ in FIELDS])
@pytest.mark.parametrize(
    "hostile",
    [{"x": [1]}, [[1, 2]], "1e400x", 10**400],
    ids=["mapping", "nested_list", "word", "int_of_400_digits"],
)
def test_every_field_refuses_a_value_of_the_wrong_shape_in_one_line_naming_it(name, hostile):
    """A mapping, a list of lists, a word, an integer of 400 digits: no field of a
    scenario takes all of them; each refused value gives one ScenarioError line that
    names the field (its dotted name) and is not a traceback of the typed load."""
    if hostile == {"x": [1]} and name in ("model_args", "position_limits_deg"):
        hostile = {"x": [[1]]}  # mappings by nature: a bad entry instead
    if (
        isinstance(hostile, str)
        and name in ("name", "model", "integrator")
        or (name.startswith("arm.") and name.endswith("frame") and isinstance(hostile, str))
    ):
        hostile = 10**400  # text is these fields' type
    with pytest.raises(mut.ScenarioError) as info:
        mut.load_scenario(data=_text(name, hostile))
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    key = name.split(".")[-1]
    assert key in message, message


def _default_of(name):
    """The default value of the dotted field ``name``, as a file writes it."""
    value = dataclasses.asdict(mut.Scenario())
    for part in name.split("."):
        value = value[part]
    return value


@pytest.mark.parametrize("name", [n for n, _ in FIELDS])
@pytest.mark.parametrize(
    "hostile",
    [{"x": [1]}, [[1, 2]], "1e400x", 10**400],
    ids=["mapping", "nested_list", "word", "int_of_400_digits"],
)
def test_common_is_read_by_the_same_reader_even_where_every_member_overrides_it(name, hostile):
    """A field of the wrong shape in ``common:`` is refused, named ``common.FIELD``, even
    when the only member sets that field itself (before: accepted, never read)."""
    if hostile == {"x": [1]} and name in ("model_args", "position_limits_deg"):
        hostile = {"x": [[1]]}
    if (
        isinstance(hostile, str)
        # text is these fields' type (the method's and integrator's names are checked
        # on each member, test_a_range_error_of_a_value_from_common_says_so)
        and name in ("name", "model", "integrator", "controller.method")
        or (name.startswith("arm.") and name.endswith("frame") and isinstance(hostile, str))
    ):
        hostile = 10**400
    own = _text(name, _default_of(name))
    data = {"common": _text(name, hostile), "scenarios": {"a": own}}
    mut.load_scenario(data={"scenarios": {"a": own}}, name="a")  # the member alone loads
    with pytest.raises(mut.ScenarioError) as info:
        mut.load_scenario(data=data, name="a")
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    assert f"common.{name}" in message, message


@pytest.mark.parametrize(
    "common, own, pattern",
    [
        # A block that is not a mapping, replaced whole by the member's mapping.
        ({"controller": 5}, {"controller": {"dead_band": 0.1}}, r"^common\.controller must be a"),
        ({"nonsense": 1}, {}, r"^unknown common field 'nonsense'"),
        ({"controller": {"nonsense": 1}}, {}, r"^unknown common\.controller field 'nonsense'"),
        ({"duration": "x"}, {"duration": 2.0}, r"^common\.duration must be a number, got 'x'"),
    ],
)
def test_a_bad_common_block_is_named_common(common, own, pattern):
    with pytest.raises(mut.ScenarioError, match=pattern):
        mut.load_scenario(data={"common": common, "scenarios": {"a": own}}, name="a")


@pytest.mark.parametrize(
    "common, own, pattern, from_common",
    [
        ({"duration": -1.0}, {}, r"^duration must be positive \(s\), got -1\.0", True),
        ({"duration": 1.0}, {"duration": -1.0}, r"^duration must be positive", False),
        ({"controller": {"dead_band": 2.0}}, {"controller": {"period": 0.01}}, "dead_band", True),
        ({"controller": {"dead_band": 2.0}}, {"controller": {"dead_band": 3.0}}, "3.0", False),
        ({"integrator": "rk4"}, {}, r"^integrator must be one of ab2, euler", True),
        ({"position_limits_deg": {5: [10, -10]}}, {}, r"^position_limits_deg\.5: lower", True),
    ],
)
def test_a_range_error_of_a_value_from_common_says_so(common, own, pattern, from_common):
    """A value of the right type but out of range, checked on the merged member: the
    message says when it is common:'s (the member does not set the field)."""
    with pytest.raises(mut.ScenarioError, match=pattern) as info:
        mut.load_scenario(data={"common": common, "scenarios": {"a": own}}, name="a")
    note = "(from common:, which scenario a does not override)"
    assert str(info.value).endswith(note) == from_common, str(info.value)
