"""Shipped scenarios found by name (package ``wristdrake.examples``), from any folder."""

import json
from pathlib import Path

import pytest

import wristdrake.scenarios.catalog as mut
from wristdrake.apps import cli, reproduce
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen

SOURCE_EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_names_are_the_yaml_files_of_the_examples_folder():
    # Independent listing: the source tree's examples/ folder, walked here, each file of
    # named scenarios (a top-level scenarios: mapping, read with PyYAML) by its names.
    import yaml

    files = set()
    for p in SOURCE_EXAMPLES.rglob("*.yaml"):
        name = p.relative_to(SOURCE_EXAMPLES).with_suffix("").as_posix()
        data = yaml.safe_load(p.read_text())
        if isinstance(data, dict) and "scenarios" in data:
            files |= set(data["scenarios"])
        else:
            files.add(name)
    files = {f for f in files if not f.startswith("sweeps/")}  # sweep specs, not scenarios
    assert set(mut.scenario_names()) == files
    assert {f"dead_band_1e-{k}" for k in range(1, 6)} <= files
    assert {"basic_coordinated", "theta4_limit_coordinated", "compare/lost_axis"} <= files


def test_path_of_a_name_with_or_without_suffix():
    assert (
        mut.scenario_path("basic_coordinated").read_text()
        == (SOURCE_EXAMPLES / "basic_coordinated.yaml").read_text()
    )
    assert mut.scenario_path("compare/lost_axis.yaml") == mut.scenario_path("compare/lost_axis")


@pytest.mark.parametrize(
    "name",
    [
        "nope",
        "../examples/basic_coordinated",
        "compare/../basic_coordinated",
        str(SOURCE_EXAMPLES / "missing"),
        "",
        "compare",
        "__init__",
    ],
)
def test_only_shipped_names_are_found(name):
    with pytest.raises(ValueError, match="is not a shipped scenario"):
        mut.scenario_path(name)


def test_every_compare_maneuver_and_paper_scenario_is_shipped():
    names = set(mut.scenario_names())
    assert {m.removesuffix(".yaml") for m in examples_index.MANEUVERS.values()} <= names
    assert set(reproduce.PAPER_MANEUVERS) <= names


def test_simulate_runs_a_shipped_name_from_an_empty_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "basic_coordinated", "--out", "o"]) == 0
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    # Paper fig. 7: the hand waits pi/2 / 0.5 rad/s = 3.14 s, then completes the motion.
    assert metrics["completed"] is True
    assert metrics["lag_s"] == pytest.approx(3.14159, abs=0.01)
    assert "completed True" in capsys.readouterr().out


def test_a_file_path_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "basic_coordinated").write_text("name: mine\nduration: 1.0\n")
    assert cli.main(["simulate", "basic_coordinated", "--out", "o"]) == 0
    t = (tmp_path / "o" / "log.csv").read_text().strip().splitlines()
    # 1 s at the 1/32 s period: rows t = 0 ... 1, not the shipped 8 s maneuver.
    assert len(t) - 1 == 33


def test_an_unknown_name_is_one_line_and_status_2(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", "../basic_coordinated", "--out", "o"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("wristdrake: error: ")
    assert "'../basic_coordinated' does not exist" in err[0]
    assert not (tmp_path / "o").exists()


def test_load_example_is_load_scenario_of_the_file():
    assert mut.load_example("compare/lost_axis") == scen.load_scenario(
        SOURCE_EXAMPLES / "compare" / "lost_axis.yaml"
    )


def test_reproduce_extended_range_variant_is_the_limit_maneuver_with_joint4_widened():
    s = reproduce.paper_scenarios()
    base, wide = s["theta4_limit_resolved_rate"], s["theta4_extended_range_resolved_rate"]
    assert base.position_limits_deg == {4: [-135.0, 135.0]}
    assert wide.position_limits_deg == {4: [-270.0, 270.0]}
    wide.position_limits_deg, wide.name = base.position_limits_deg, base.name
    assert wide == base
