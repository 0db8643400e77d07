"""`wristdrake reproduce`: every maneuver of the paper, its figures and its report."""

import io
import json
import math
from pathlib import Path

import pytest

import wristdrake.apps.reproduce as mut
from wristdrake.analysis import plots
from wristdrake.apps import cli
from wristdrake.scenarios import scenario as scen


@pytest.fixture(scope="module")
def runs():
    """Every maneuver, simulated and analysed once for this module."""
    return mut.run_maneuvers()


@pytest.fixture(scope="module")
def reproduced(runs, tmp_path_factory):
    """One full `wristdrake reproduce` (low dpi) on those runs, recording every
    figure's axis labels."""
    out = tmp_path_factory.mktemp("reproduce")
    labels = {}
    original = plots.save

    def recording_save(fig, path, *, dpi=90):
        # Axes with neither label are the zoom insets of figs. 4 and 8.
        labels[Path(path).name] = [
            (ax.get_xlabel(), ax.get_ylabel())
            for ax in fig.axes
            if ax.get_xlabel() or ax.get_ylabel()
        ]
        original(fig, path, dpi=dpi)

    def precomputed(progress=None, names=None):
        for name in runs:
            if progress is not None:
                progress.step(f"run {name}")
        return runs

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plots, "save", recording_save)
        mp.setattr(mut, "run_maneuvers", precomputed)
        status = cli.main(["reproduce", "--out", str(out), "--dpi", "30", "--quiet"])
    return out, status, labels


def test_every_paper_result_holds(reproduced):
    # PAPER.md "Results" 1-6: each row measured from our runs, each holds.
    out, status, _ = reproduced
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["results"]
    assert [r["id"] for r in rows] == [1, 2, 3, 4, 5, 6]
    for r in rows:
        assert set(r) >= {"id", "paper", "measured", "holds"}
        assert r["holds"] is True, (r["id"], r["measured"])
    assert status == 0


def test_measured_numbers_are_the_papers(reproduced):
    out, _, _ = reproduced
    rows = {r["id"]: r["values"] for r in json.loads((out / "summary.json").read_text())["results"]}
    # Fig. 3a: sin 10 deg = 17.36 %; fig. 3d: 0.5 tan 12 deg = 0.1063 rad/s (eqs. 9, 12).
    assert rows[1]["fig3a_percent"] == pytest.approx(100 * math.sin(math.radians(10)), abs=1e-6)
    assert rows[1]["fig3d_rad_s"] == pytest.approx(0.5 * math.tan(math.radians(12)), abs=1e-6)
    # Fig. 4: the oscillation starts slightly beyond 3 s (pi/2 / 0.5 = 3.14 s of
    # counter-rotation, then the next control step) and flips every step (16 Hz).
    osc = rows[2]["oscillation"]
    assert 3.1 < osc["start_s"] < 3.3 and osc["frequency_hz"] == pytest.approx(16.0)
    # Fig. 7 / result 4: the lag is the counter-rotation's pi/2 / 0.5 s.
    assert rows[4]["lag_s"] == pytest.approx(math.pi, abs=1 / 32)


def test_report_has_the_table_and_the_figures(reproduced):
    out, _, labels = reproduced
    report = (out / "report.md").read_text()
    assert "| # | Paper | Measured | Holds |" in report
    for i in range(1, 7):
        assert f"\n| {i} | " in report
    for name in mut.FIGURES.values():
        path = out / name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f"]({name})" in report  # embedded
        # Every plotted axes has a y label with its unit in parentheses, and an x
        # label with its unit unless it shares the x axis of the panel below.
        for xlabel, ylabel in labels[name]:
            assert "(" in xlabel or xlabel == "", (name, xlabel)
            assert "(" in ylabel and ")" in ylabel, (name, ylabel)
        assert any(x for x, _ in labels[name]), name


def test_rows_are_measured_not_copied(runs):
    # Swap the coordinated run for the resolved-rate one: result 4 must fail (it is
    # decided on the run, not written in), and with it the conclusions (6).
    swapped = dict(runs, basic_coordinated=runs["basic_resolved_rate"])
    rows = {r.id: r for r in mut.evaluate(swapped)}
    assert rows[4].holds is False and rows[6].holds is False
    assert rows[1].holds is True and rows[5].holds is True


def test_scenarios_are_the_example_files(examples):
    # The maneuvers reproduce runs are the ones shipped as examples/*.yaml (a file of
    # named scenarios, examples/dead_band.yaml, by its names).
    scenarios = mut.paper_scenarios()
    files = sorted(examples.glob("*.yaml"))
    if not files:
        pytest.skip(f"{examples} not present")
    shipped = set()
    for path in files:
        for name in scen.set_names(scen.parse_yaml(path.read_text())) or [path.stem]:
            shipped.add(name)
            if name in scenarios:
                ours = scenarios[name]
                theirs = scen.load_scenario(path, name=None if name == path.stem else name)
                ours.name = theirs.name
                assert ours == theirs, name
    assert shipped >= set(scenarios) - {"theta4_extended_range_resolved_rate"}
    assert {f"dead_band_1e-{k}" for k in range(1, 6)} <= shipped


def test_progress_bar_counts_to_the_total():
    stream = io.StringIO()
    bar = mut.Progress(3, stream=stream, name="reproduce")
    for label in ("a", "b", "c"):
        bar.step(label)
    bar.finish()
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("reproduce [") and lines[0].endswith("0/3 a")
    assert "3/3 done" in lines[-1]


def test_one_progress_printer_for_reproduce_and_sweep():
    """reproduce, sweep and simulate share the one printer (apps.cli.Progress); as the
    sweep's callback off a terminal it writes a line per 10 % and the last, with the
    errors; simulate's percent lines wait ``interval_s`` of wall time between them."""
    from wristdrake.apps import cli as dispatcher
    from wristdrake.apps import simulate, sweep

    assert mut.Progress is sweep.Progress is simulate.Progress is dispatcher.Progress
    stream = io.StringIO()
    bar = dispatcher.Progress(stream=stream, name="simulate", interval_s=3600.0)
    bar.percent(0.5, "t = 1.0 of 2 s simulated")  # within the first hour: nothing
    assert stream.getvalue() == ""
    bar = dispatcher.Progress(stream=stream, name="simulate")
    bar.percent(0.5, "t = 1.0 of 2 s simulated")
    assert stream.getvalue() == "simulate: 50% (t = 1.0 of 2 s simulated)\n"
    stream = io.StringIO()
    bar = dispatcher.Progress(stream=stream, lines=10)
    for done in range(1, 101):
        bar(done, 100, done // 50)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11, lines  # the first run, then 10 %, 20 %, ..., 100 %
    assert lines[-1].startswith("[" + "#" * 30 + "] 100/100 runs, 2 errors")
    assert "s left" in lines[0] and "s left" not in lines[-1]


def test_bad_dpi_is_one_line_and_status_2(tmp_path, capsys):
    assert cli.main(["reproduce", "--out", str(tmp_path), "--dpi", "0"]) == 2
    assert "--dpi must be positive" in capsys.readouterr().err


def test_reproduce_then_simulate_into_its_folder_is_refused(reproduced, tmp_path, capsys):
    # A folder holds one run: simulate into reproduce's folder refuses in one line naming
    # the folder and a file of reproduce's (the first it records), and touches nothing.
    import shutil

    from wristdrake import outputs

    out = tmp_path / "out"
    shutil.copytree(reproduced[0], out)
    record = json.loads((out / outputs.MANIFEST).read_text())
    assert record == {"command": "reproduce", "files": list(mut.OUTPUT_FILES)}
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert cli.main(["simulate", "basic_coordinated", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(
        f"wristdrake: error: --out {str(out)!r} holds the output of 'wristdrake reproduce' "
        "('fig3_borderlines.png')"
    ), err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_simulate_then_reproduce_into_its_folder_is_refused_before_any_run(
    tmp_path, capsys, monkeypatch
):
    from wristdrake import outputs

    out = tmp_path / "out"
    assert cli.main(["simulate", "basic_coordinated", "--out", str(out), "--no-metrics"]) == 0

    def no_runs(*args, **kwargs):
        raise AssertionError("ran the maneuvers into a refused folder")

    monkeypatch.setattr(mut, "run_maneuvers", no_runs)
    capsys.readouterr()
    assert cli.main(["reproduce", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"wristdrake: error: --out {str(out)!r} holds the output of 'wristdrake simulate' "
        "('log.csv'); a folder holds one run: choose another folder, or remove that output "
        "first\n"
    )
    assert sorted(p.name for p in out.iterdir()) == [outputs.MANIFEST, "log.csv"]
    assert mut.OUTPUT_FILES == outputs.COMMAND_FILES["reproduce"]
