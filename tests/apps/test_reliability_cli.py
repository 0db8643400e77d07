"""Reliability, second round: the command line and the files it writes.

One test per item of the issue (items 8, 9, 10, 12, 14, 15 and the command-line
part of 17), then the edges of the packaging issue (numbers in YAML, relative
model paths, --wait, --html, bench). Every failure is one line
``wristdrake: error: ...`` naming the value, exit status 2, and nothing
half-written.
"""

import re
import shutil
import socket
from pathlib import Path

import numpy as np
import pytest

from wristdrake import outputs
from wristdrake.analysis import metrics as analysis
from wristdrake.apps import bench, cli, soak
from wristdrake.apps import simulate as simulate_command
from wristdrake.arms import model as arm
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

BASIC = str(EXAMPLES / "basic_coordinated.yaml")


def _one_error_line(capfd, status):
    """The single ``wristdrake: error:`` line of a refused command."""
    err = capfd.readouterr().err.strip().splitlines()
    assert status == 2, err
    assert len(err) == 1, err
    assert err[0].startswith("wristdrake: error: "), err[0]
    return err[0]


def _bad_places(tmp_path):
    """An existing regular file, a path under it, and a place no one can create."""
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder\n")
    return {
        "existing_file": a_file,
        "under_a_file": a_file / "out",
        "uncreatable": "/proc/wristdrake-no-such-dir/out",
    }


# --- item 8: --out, --json and --html naming a place that cannot be used ---------


@pytest.mark.parametrize("kind", ["existing_file", "under_a_file", "uncreatable"])
@pytest.mark.parametrize(
    "command", [["simulate", BASIC], ["reproduce", "--quiet"], ["compare", "--quiet"]]
)
def test_item08_out_is_a_file(tmp_path, capfd, monkeypatch, command, kind):
    """``--out`` that is a file, under a file or uncreatable: one line naming it, exit 2,
    before any run (a run would take minutes: it is made to fail the test)."""
    from wristdrake.apps import compare, reproduce

    def no_run(*args, **kwargs):
        raise AssertionError("the command ran before checking --out")

    monkeypatch.setattr(reproduce, "run_maneuvers", no_run)
    monkeypatch.setattr(compare, "compare", no_run)
    place = str(_bad_places(tmp_path)[kind])
    line = _one_error_line(capfd, cli.main(command + ["--out", place]))
    assert "--out" in line and place in line, line


def test_item08_bench_json_names_a_directory(tmp_path, capfd, monkeypatch):
    """``bench --json DIR``: one line naming DIR, before the minutes of measuring."""

    def no_measure(**kwargs):
        raise AssertionError("bench measured before checking --json")

    monkeypatch.setattr(bench, "measure", no_measure)
    line = _one_error_line(capfd, cli.main(["bench", "--json", str(tmp_path)]))
    assert f"--json {str(tmp_path)!r} is a folder" in line, line
    a_file = _bad_places(tmp_path)["existing_file"]
    line = _one_error_line(capfd, cli.main(["bench", "--json", str(a_file / "b.json")]))
    assert "which is a file" in line, line


def test_item08_html_names_a_directory(tmp_path, capfd):
    """``simulate --html DIR``: one line naming DIR; nothing written to --out."""
    out = tmp_path / "out"
    line = _one_error_line(
        capfd, cli.main(["simulate", BASIC, "--out", str(out), "--html", str(tmp_path)])
    )
    assert f"--html {str(tmp_path)!r} is a folder" in line, line
    assert not (out / "log.csv").exists()


# --- item 9: teleop --port ----------------------------------------------------------


@pytest.mark.parametrize("port", [22, 0, 1023, 65536, -1])
def test_item09_teleop_port_outside_1024_65535(capfd, port):
    line = _one_error_line(capfd, cli.main(["teleop", "--port", str(port), "--duration", "0"]))
    assert f"--port must be a TCP port in 1024-65535, got {port}" in line, line


def test_item09_teleop_port_in_use(capfd):
    """A port another program listens on (a socket of this test): one line, exit 2."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        line = _one_error_line(capfd, cli.main(["teleop", "--port", str(port), "--duration", "0"]))
    assert f"--port {port} is not free" in line, line


# --- item 10: soak --hours ----------------------------------------------------------


@pytest.mark.parametrize("hours", ["inf", "-inf", "nan", "1e9", "0", "-1"])
def test_item10_soak_hours_must_be_finite(capfd, monkeypatch, hours):
    """Non-finite or absurd hours are refused before any run (a run fails the test)."""

    def no_run(**kwargs):
        raise AssertionError(f"soak started with --hours {hours}")

    monkeypatch.setattr(soak, "soak", no_run)
    line = _one_error_line(capfd, cli.main(["soak", f"--hours={hours}"]))
    assert "--hours must be a finite number in (0, 100]" in line, line
    assert repr(float(hours)) in line, line


# --- item 12: a bool is not a joint number ------------------------------------------


@pytest.mark.parametrize(
    "key, shown", [("true", "True"), ("false", "False"), ("yes", "'yes'"), ("on", "'on'")]
)
def test_item12_bool_joint_key_is_refused(key, shown):
    """true/false are booleans, and True == 1 in Python: refused, named; yes/on are
    text in YAML 1.2 (booleans in YAML 1.1): refused as text."""
    with pytest.raises(
        scen.ScenarioError, match=rf"position_limits_deg: joint {shown} is not a joint number"
    ):
        scen.load_scenario(text=f"position_limits_deg: {{{key}: [-10, 10]}}\n")


def test_item12_joint_keys_as_numbers_or_digit_strings():
    """``4:`` and ``"4":`` are joint 4 (the same limits in force); both at once is refused."""
    as_int = scen.load_scenario(text="position_limits_deg: {4: [-10, 10]}\n")
    as_str = scen.load_scenario(text="position_limits_deg: {'4': [-10, 10]}\n")
    for s in (as_int, as_str):
        lower, upper = scen.apply_limit_overrides(s, [-1.0] * 6, [1.0] * 6)
        np.testing.assert_allclose([lower[3], upper[3]], np.radians([-10, 10]))
        np.testing.assert_allclose(lower[:3] + lower[4:], [-1.0] * 5)
    with pytest.raises(scen.ScenarioError, match="joint 4 is given twice"):
        scen.load_scenario(text="position_limits_deg: {4: [-10, 10], '4': [-5, 5]}\n")


# --- item 14: a failed or interrupted run leaves nothing misleading ------------------


def _good_run(out):
    assert cli.main(["simulate", BASIC, "--out", str(out)]) == 0
    return (out / "log.csv").read_text(), (out / "metrics.json").read_text()


def test_item14_too_short_duration_names_the_field_and_keeps_the_earlier_run(tmp_path, capfd):
    """Shorter than one control period: one line naming ``duration``; the folder still
    holds the earlier run's log.csv and metrics.json, untouched."""
    out = tmp_path / "out"
    before = _good_run(out)
    short = tmp_path / "short.yaml"
    short.write_text("duration: 0.01\n")
    capfd.readouterr()
    line = _one_error_line(capfd, cli.main(["simulate", str(short), "--out", str(out)]))
    assert "duration 0.01 s is shorter than one control period" in line, line
    assert ((out / "log.csv").read_text(), (out / "metrics.json").read_text()) == before


def test_item14_sigint_while_writing_leaves_no_partial_log(tmp_path, capfd, monkeypatch):
    """Ctrl-C in the middle of writing log.csv: exit 130, no log.csv (not even cut), no
    metrics.json from the earlier run, no temporary file left."""
    out = tmp_path / "out"
    _good_run(out)
    calls = {"n": 0}
    fmt = simulation._fmt

    def interrupted_fmt(x):
        calls["n"] += 1
        if calls["n"] == 100 * 16:  # row 100 of 257
            raise KeyboardInterrupt
        return fmt(x)

    monkeypatch.setattr(simulation, "_fmt", interrupted_fmt)
    assert cli.main(["simulate", BASIC, "--out", str(out)]) == 130
    assert calls["n"] == 1600
    assert sorted(p.name for p in out.iterdir()) == []


def test_item14_failed_analysis_leaves_no_file_of_either_run(tmp_path, monkeypatch):
    """The analysis fails after the simulation: neither the earlier run's files nor a
    new log.csv stay behind to be read as one run."""
    out = tmp_path / "out"
    _good_run(out)

    def broken(log):
        raise RuntimeError("analysis failed")

    monkeypatch.setattr(analysis, "analyze", broken)
    with pytest.raises(RuntimeError, match="analysis failed"):
        cli.main(["simulate", BASIC, "--out", str(out)])
    assert sorted(p.name for p in out.iterdir()) == []


# --- item 15: empty scenario files ----------------------------------------------------


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "---\n", "# a\n# b\n"])
def test_item15_empty_or_comment_only_scenario_is_the_defaults(tmp_path, capfd, text):
    """Every field is optional: an empty file is the default scenario (the basic
    coordinated maneuver), from Python and through the command line."""
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    assert scen.load_scenario(path) == scen.Scenario()
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 0
    log = simulation.read_csv(tmp_path / "out" / "log.csv")
    # The default: 8 s at 1/32 s, 257 rows; eq. 14 at the zero pose: 4 and 6 at -/+ M.
    assert len(log["t"]) == 257 and log["v4"][0] == -0.5 and log["v6"][0] == 0.5


# --- item 17 (command line): --no-metrics and progress ---------------------------------


def test_item17_no_metrics_skips_the_analysis(tmp_path, capsys, monkeypatch):
    """``--no-metrics``: log.csv only, no metrics.json (an earlier one removed), the line
    says so, and the analysis is not called."""
    out = tmp_path / "out"
    _good_run(out)

    def no_analysis(log):
        raise AssertionError("analysed with --no-metrics")

    monkeypatch.setattr(analysis, "analyze", no_analysis)
    capsys.readouterr()
    assert cli.main(["simulate", BASIC, "--out", str(out), "--no-metrics"]) == 0
    line = capsys.readouterr().out.strip()
    assert "metrics skipped (--no-metrics)" in line and str(out / "log.csv") in line
    assert sorted(p.name for p in out.iterdir()) == [outputs.MANIFEST, "log.csv"]
    assert len(simulation.read_csv(out / "log.csv")["t"]) == 257


def test_item17_progress_on_a_long_run(tmp_path, capfd, monkeypatch):
    """A run longer than the threshold prints progress lines to stderr; its log is the
    one :func:`simulation.simulate` gives, sample for sample. Short runs stay quiet."""
    text = "duration: 2.0\n"
    path = tmp_path / "s.yaml"
    path.write_text(text)
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "quiet")]) == 0
    assert capfd.readouterr().err == ""
    monkeypatch.setattr(simulate_command, "PROGRESS_MIN_DURATION_S", 1.0)
    monkeypatch.setattr(simulate_command, "PROGRESS_INTERVAL_S", 0.0)
    assert cli.main(["simulate", str(path), "--out", str(tmp_path / "long")]) == 0
    err = capfd.readouterr().err.splitlines()
    progress = [line for line in err if line.startswith("simulate: ") and "%" in line]
    assert progress and progress[-1] == "simulate: 100% (t = 2.0 of 2 s simulated)", err
    assert any(line.startswith("simulate: analysing 65 steps") for line in err), err
    expected = simulation.simulate(scen.load_scenario(text=text))
    got = simulation.read_csv(tmp_path / "long" / "log.csv")
    np.testing.assert_array_equal(got["t"], expected.t)
    np.testing.assert_array_equal(np.column_stack([got[f"q{i}"] for i in range(1, 7)]), expected.q)


# --- log.csv: status and fault columns -------------------------------------------------


def test_log_csv_has_status_and_fault_columns(tmp_path):
    """After scale: the controller's status bits and fault code, integers, equal to the
    RunLog's (fig. 9's maneuver: joint 4 reaches its limit, status set), then the status
    by name."""
    s = scen.load_scenario(EXAMPLES / "theta4_limit_coordinated.yaml")
    log = simulation.simulate(s)
    log.write_csv(tmp_path / "log.csv")
    lines = (tmp_path / "log.csv").read_text().splitlines()
    assert lines[0].split(",")[-4:] == ["scale", "status", "fault", "status_names"]
    assert simulation.LOG_COLUMNS[-2:] == ("status", "fault")
    back = simulation.read_csv(tmp_path / "log.csv")
    np.testing.assert_array_equal(back["status"], log.status.astype(int))
    np.testing.assert_array_equal(back["fault"], log.fault.astype(int))
    assert back["status"].dtype.kind == "i" and np.any(back["status"] != 0)
    for line in lines[1:]:
        status, fault = line.split(",")[-3:-1]
        assert status.isdigit() and fault.isdigit(), line


def test_read_csv_reads_logs_without_status_and_fault(tmp_path):
    """A log.csv written before the two columns existed (ending at ``scale``) reads."""
    log = simulation.simulate(scen.load_scenario(text="duration: 1.0\n"))
    log.write_csv(tmp_path / "new.csv")
    old = [
        ",".join(line.split(",")[:-3]) for line in (tmp_path / "new.csv").read_text().splitlines()
    ]
    (tmp_path / "old.csv").write_text("\n".join(old) + "\n")
    back = simulation.read_csv(tmp_path / "old.csv")
    assert "status" not in back and "fault" not in back
    np.testing.assert_array_equal(back["q5"], log.q[:, 4])
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="is not a wristdrake log.csv"):
        simulation.read_csv(tmp_path / "other.csv")


# --- numbers in YAML ----------------------------------------------------------------------

# Each field with a template; the value is placed where {v} is.
NUMBER_FIELDS = {
    "duration": ("duration: {v}", lambda s: s.duration),
    "initial_positions_deg": (
        "initial_positions_deg: [0, 0, 0, {v}, 0, 0]",
        lambda s: s.initial_positions_deg[3],
    ),
    "command.start": (
        "command: [{{start: {v}, twist: [0.5, 0, 0, 0, 0, 0]}}]",
        lambda s: s.command[0].start,
    ),
    "command.twist": (
        "command: [{{start: 0, twist: [0, 0, 0, 0, {v}, 0]}}]",
        lambda s: s.command[0].twist[4],
    ),
    "controller.dead_band": ("controller: {{dead_band: {v}}}", lambda s: s.controller.dead_band),
    "controller.coordination_band_deg": (
        "controller: {{coordination_band_deg: {v}}}",
        lambda s: s.controller.coordination_band_deg,
    ),
    "controller.rate_limits": (
        "controller: {{rate_limits: [1, {v}, 1, 1, 1, 1]}}",
        lambda s: s.controller.rate_limits[1],
    ),
    "controller.period": ("controller: {{period: {v}}}", lambda s: s.controller.period),
    "controller.arm_singular_threshold": (
        "controller: {{arm_singular_threshold: {v}}}",
        lambda s: s.controller.arm_singular_threshold,
    ),
    "controller.arm_max_damping": (
        "controller: {{arm_max_damping: {v}}}",
        lambda s: s.controller.arm_max_damping,
    ),
    "position_limits_deg": (
        "position_limits_deg: {{4: [-300, {v}]}}",
        lambda s: s.position_limits_deg[4][1],
    ),
}
# Spellings of a number (each valid in every field: a value in (0, 1) for the dead
# band, small ones for the period); the expected value is Python's float() of it.
SPELLINGS = {
    "duration": ["1e1", "1E1", "1.0e1", "1.e+1", "+3.5", "2", ".5e1", "1.0e2"],
    "initial_positions_deg": ["1e1", "1E1", "1.0e1", ".5", "-2", "+3.5", "-1.5e1"],
    "command.start": ["1e-3", "1E0", "1.0e0", ".5", "+3.5", "2"],
    "command.twist": ["1e-3", "1E3", "1.0e9", ".5", "-2", "+3.5"],
    "controller.dead_band": ["1e-3", "1E-3", "1.0e-3", ".5", "+0.25", "1.0e-12"],
    "controller.coordination_band_deg": ["1e-3", "1E-3", "1.0e-2", ".5", "+3.5", "2"],
    "controller.rate_limits": ["1e-3", "1E3", "1.0e0", ".5", "+3.5", "2"],
    "controller.period": ["1e-3", "1E-2", "3.125e-2", ".5", "+0.25"],
    "controller.arm_singular_threshold": ["1e-3", "1E-2", "2.0e-2", ".5", "+3.5"],
    "controller.arm_max_damping": ["1e-3", "1E-2", "2.0e-2", ".5", "+3.5", "0"],
    "position_limits_deg": ["1e2", "1E2", "1.5e2", ".5", "-2", "+3.5"],
}


@pytest.mark.parametrize("field, spelling", [(f, v) for f, vs in SPELLINGS.items() for v in vs])
def test_every_spelling_of_a_number_is_that_number(field, spelling):
    """YAML 1.1 reads ``1e-3`` and ``1.0e9`` as strings; every field takes them as the
    number Python's ``float()`` reads, from both readings of the file."""
    template, get = NUMBER_FIELDS[field]
    s = scen.load_scenario(text=template.format(v=spelling) + "\n")
    assert get(s) == float(spelling)
    assert isinstance(get(s), float)


@pytest.mark.parametrize("field", list(NUMBER_FIELDS))
@pytest.mark.parametrize(
    "spelling",
    ["abc", "true", "nan", "inf", ".inf", "-.inf", ".nan", "'1.5'", "1:30", "1_000", "null"],
)
def test_only_numbers_are_numbers(field, spelling):
    """Text, bools, nan/inf in any spelling, sexagesimal and quoted numbers are refused
    with one line naming the field (no field allows nan or inf)."""
    template, _ = NUMBER_FIELDS[field]
    with pytest.raises(scen.ScenarioError) as info:
        scen.load_scenario(text=template.format(v=spelling) + "\n")
    message = str(info.value)
    assert "\n" not in message
    name = field.split(".")[-1]
    assert name in message or field.split(".")[0] in message, message


def test_leading_zero_is_decimal_not_octal():
    """``010`` is ten (YAML 1.2), not YAML 1.1's octal eight; ``0x10`` is sixteen."""
    assert scen.load_scenario(text="duration: 010\n").duration == 10.0
    assert scen.load_scenario(text="duration: 0x10\n").duration == 16.0


@pytest.mark.parametrize(
    "spelling, value",
    [
        ("true", True),
        ("True", True),
        ("TRUE", True),
        ("false", False),
        ("False", False),
        ("FALSE", False),
    ],
)
def test_booleans_are_yaml_1_2_booleans(spelling, value):
    """The YAML 1.2 core schema's booleans (true/false in three cases) are booleans."""
    text = f"controller: {{limit_aware: {spelling}}}\n"
    assert scen.load_scenario(text=text).controller.limit_aware is value


@pytest.mark.parametrize("word", ["yes", "no", "on", "off", "Yes", "NO", "On", "OFF"])
def test_yaml_1_1_boolean_words_are_text(word):
    """YAML 1.1 reads yes/no/on/off as booleans; YAML 1.2 as the strings they spell."""
    assert scen.parse_yaml(f"name: {word}\n") == {"name": word}
    assert scen.load_scenario(text=f"name: {word}\n").name == word


# --- a relative model path is taken from the scenario's folder -----------------------------


def test_relative_model_path_is_from_the_scenario_folder(tmp_path, monkeypatch):
    models = tmp_path / "models"
    models.mkdir()
    shutil.copy(arm.models_dir() / "arm.sdf", models / "my_arm.sdf")
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    (scenarios / "s.yaml").write_text("duration: 1.0\nmodel: ../models/my_arm.sdf\n")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    s = scen.load_scenario(scenarios / "s.yaml")
    assert s.model == str(models / "my_arm.sdf")
    simulation.make_simulation(s, log=False)  # the file is found and fits
    # Absolute paths and package:// URLs are kept as written.
    for model in (str(models / "my_arm.sdf"), "package://wristdrake/arm.sdf"):
        (scenarios / "t.yaml").write_text(f"model: {model}\n")
        assert scen.load_scenario(scenarios / "t.yaml").model == model


# --- --wait, --html, bench -----------------------------------------------------------------


@pytest.mark.parametrize("wait", ["5", "0"])
def test_wait_without_meshcat_is_an_error(tmp_path, capfd, wait):
    out = tmp_path / "out"
    line = _one_error_line(capfd, cli.main(["simulate", BASIC, "--out", str(out), "--wait", wait]))
    assert "--wait needs --meshcat" in line, line
    assert not out.exists()


def test_html_alone_prints_the_url_once_and_ends_with_the_page(tmp_path, capfd):
    """``--html`` without ``--meshcat``: one Meshcat URL in all the output (Drake's own
    log line included, read at the file-descriptor level); the last line names the page."""
    page = tmp_path / "out" / "run.html"
    assert cli.main(["simulate", BASIC, "--out", str(tmp_path / "out"), "--html", str(page)]) == 0
    captured = capfd.readouterr()
    assert (captured.out + captured.err).count("http://") == 1, captured
    assert captured.out.strip().splitlines()[-1].endswith(str(page))
    assert page.read_text().lstrip().startswith("<")


def test_bench_report_prints_figures_without_goals():
    """Each figure with what it is measured against; no goal printed as if failing."""
    c = {"median_us": 40.0, "p99_us": 90.0, "mean_us": 45.0, "step_us": 120.0}
    m = {
        "duration_s": 8.0,
        "period_s": 1 / 32,
        "repeats": 1,
        "floor_step_us": 3.0,
        "controllers": {"coordinated": c},
        "step_us": 120.0,
        "update_us": 40.0,
        "diffik_update_us": 125.0,
        "update_ratio_to_diffik": 0.32,
        "step_ratio_to_floor": 40.0,
        "rtf_32hz": 260.4,
        "step_1khz_us": 130.0,
        "rtf_1khz": 7.7,
        "floor_1khz_step_us": 3.1,
        "solve_step_us": 20.0,
        "diffik_call_us": 90.0,
    }
    text = bench.report(m)
    assert "target" not in text
    assert "(40.00 x floor)" in text
    assert "0.32 (40.0 us / 125.0 us)" in text


@pytest.mark.parametrize(
    "args, effort, repeats",
    [([], "FULL", None), (["--quick"], "QUICK", None), (["--quick", "--repeats", "3"], "QUICK", 3)],
)
def test_bench_quick_chooses_the_short_effort(capfd, monkeypatch, args, effort, repeats):
    """``bench --quick`` measures with :data:`bench.QUICK` (one repeat unless --repeats
    says otherwise); every figure of the full run is measured, on less."""
    seen = {}

    def fake_measure(**kw):
        seen.update(kw)
        raise ValueError("stop before measuring")

    monkeypatch.setattr(bench, "measure", fake_measure)
    _one_error_line(capfd, cli.main(["bench", *args]))
    assert seen["effort"] is getattr(bench, effort) and seen["repeats"] == repeats
    q, full = bench.QUICK, bench.FULL
    assert (q.repeats, full.repeats) == (1, 5)
    assert q.duration_s < 8.0 and full.duration_s is None  # the basic maneuver is 8 s
    assert q.calls < 2000 and not q.compile and q.sweep_samples < full.sweep_samples


def test_bench_quick_cuts_the_maneuver_not_the_period():
    basic = scen.load_scenario(BASIC)
    short = bench.shortened(basic, bench.QUICK.duration_s)
    assert short.duration == 1.0 and basic.duration == 8.0  # the scenario itself unchanged
    assert short.controller.period == basic.controller.period == 0.03125
    assert simulation.num_steps(short) == 32  # 1 s at 1/32 s
    assert bench.shortened(basic, None).duration == 8.0


def test_bench_help_names_quick(capsys):
    with pytest.raises(SystemExit):
        cli.main(["bench", "--help"])
    assert "--quick" in capsys.readouterr().out


# --- numbers as text: Python's float() and int() read 1_0 as 10 ---------------------------


@pytest.mark.parametrize(
    "command, option, kind",
    [
        (["compare", "--out", "{out}", "--quiet"], "--singular-tolerance-deg", "a number"),
        (["simulate", BASIC, "--out", "{out}"], "--realtime", "a number"),
        (["simulate", BASIC, "--out", "{out}", "--meshcat"], "--wait", "a number"),
        (["soak"], "--hours", "a number"),
        (["soak"], "--seed", "a whole number"),
        (["reproduce", "--out", "{out}", "--quiet"], "--dpi", "a whole number"),
        (["bench"], "--repeats", "a whole number"),
        (["sweep", "spec.yaml", "--out", "{out}"], "--limit", "a whole number"),
        (["sweep", "spec.yaml", "--out", "{out}"], "--workers", "a whole number"),
        (["teleop"], "--duration", "a number"),
        (["teleop"], "--realtime", "a number"),
        (["teleop"], "--port", "a whole number"),
    ],
)
@pytest.mark.parametrize("text", ["1_0", "\u0661\u0660", "1_0.5"])
def test_a_number_with_an_underscore_or_other_digits_is_refused(
    tmp_path, capfd, monkeypatch, command, option, kind, text
):
    """``1_0`` (float() and int() read it as 10) and Arabic-Indic digits (int() reads
    them as 10): one line naming the option and the text, exit 2, nothing run or made."""
    from wristdrake.apps import compare, reproduce, teleop

    def no_run(*args, **kwargs):
        raise AssertionError("the command ran with a number it should have refused")

    monkeypatch.setattr(reproduce, "run_maneuvers", no_run)
    monkeypatch.setattr(compare, "compare", no_run)
    monkeypatch.setattr(soak, "soak", no_run)
    monkeypatch.setattr(teleop, "teleop_scenario", no_run)  # before Meshcat starts
    monkeypatch.setattr(bench, "measure", no_run)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    argv = [a.replace("{out}", str(out)) for a in command] + [option, text]
    line = _one_error_line(capfd, cli.main(argv))
    assert option in line and f"must be {kind}, got {text!r}" in line, line
    assert not out.exists()


@pytest.mark.parametrize(
    "text, kind, value",
    [("10", float, 10.0), ("-2.5e-3", float, -2.5e-3), (".5", float, 0.5), (" 7 ", int, 7)],
)
def test_parse_number_reads_plain_numbers(text, kind, value):
    got = scen.parse_number(text, "--x", kind)
    assert got == value and type(got) is kind


@pytest.mark.parametrize(
    "text, kind",
    [
        ("1_0", float),
        ("1_0", int),
        ("1__0", float),
        ("_10", int),
        ("1e1_0", float),
        ("\u0661\u0660", int),  # int() reads Arabic-Indic digits as 10
        ("\uff11\uff10", float),  # and fullwidth ones
        ("0x10", int),
        ("1.0", int),
        ("", float),
        (None, float),
    ],
)
def test_parse_number_refuses_what_python_reads_loosely(text, kind):
    with pytest.raises(ValueError, match=r"^--x must be a (whole )?number, got "):
        scen.parse_number(text, "--x", kind)


def test_the_compare_option_still_refuses_nan_and_inf(capfd, tmp_path):
    from wristdrake.apps import compare

    for text in ("nan", "inf", "-inf", "-1"):
        option = f"--singular-tolerance-deg={text}"
        line = _one_error_line(capfd, cli.main(["compare", "--out", str(tmp_path / "o"), option]))
        assert f"below 45 deg, got {text!r}" in line, line
    assert compare.check_singular_tolerance_deg("2.5") == 2.5  # still read
    assert compare.check_singular_tolerance_deg(2) == 2.0
    assert not (tmp_path / "o").exists()


# --- more hostile places and values ---------------------------------------------------------


def test_item08_a_device_or_fifo_is_never_replaced(tmp_path, capfd, monkeypatch):
    """``--json /dev/null`` or a FIFO where log.csv goes: refused in one line, and the
    special file is still there (it is not removed to make room)."""
    import os
    import stat

    monkeypatch.setattr(bench, "measure", lambda **kw: pytest.fail("measured"))
    line = _one_error_line(capfd, cli.main(["bench", "--json", "/dev/null"]))
    assert "'/dev/null' exists and is not a regular file" in line, line
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    out = tmp_path / "out"
    out.mkdir()
    os.mkfifo(out / "log.csv")
    line = _one_error_line(capfd, cli.main(["simulate", BASIC, "--out", str(out)]))
    assert "log.csv' exists and is not a regular file" in line, line
    assert stat.S_ISFIFO(os.stat(out / "log.csv").st_mode)


@pytest.mark.parametrize(
    "args, pattern",
    [
        (["--out", ""], "--out must name a folder, got ''"),
        (["--out", "{tmp}/o", "--html", ""], "--html must name a file, got ''"),
    ],
)
def test_item08_empty_paths_are_refused(tmp_path, capfd, args, pattern):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    line = _one_error_line(capfd, cli.main(["simulate", BASIC] + args))
    assert pattern in line, line


def test_item08_a_write_that_fails_is_one_line(tmp_path, capfd, monkeypatch):
    """A full disk while writing (the rename fails with ENOSPC): one line naming the file,
    exit 2, and no file of the run left."""
    import errno
    import os

    from wristdrake import outputs

    replace = os.replace

    def full(src, dst):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(dst))

    out = tmp_path / "out"
    for name in (outputs.MANIFEST, "log.csv"):  # the folder's record first, then the log
        monkeypatch.setattr(
            outputs.os,
            "replace",
            lambda src, dst, name=name: (full if Path(dst).name == name else replace)(src, dst),
        )
        line = _one_error_line(capfd, cli.main(["simulate", BASIC, "--out", str(out)]))
        assert f"cannot write {str(out / name)!r}: No space left on device" in line, line
        assert sorted(p.name for p in out.iterdir()) == []


def test_duration_of_more_steps_than_a_log_holds_is_refused():
    """``duration: 1.0e9`` reads as a number now; 3.2e10 steps at 1/32 s are refused,
    named, instead of filling the memory."""
    with pytest.raises(
        scen.ScenarioError,
        match=r"duration 1000000000\.0 s is 3\.2e\+10 control steps .* at most "
        rf"{scen.MAX_STEPS}",
    ):
        scen.load_scenario(text="duration: 1.0e9\n")
    # The longest soak (100 h at 1/32 s, 11.52e6 steps) is within the bound.
    assert 100 * 3600 * 32 <= scen.MAX_STEPS


def test_scenario_path_that_is_a_folder(tmp_path, capfd):
    line = _one_error_line(
        capfd, cli.main(["simulate", str(tmp_path), "--out", str(tmp_path / "out")])
    )
    assert f"scenario file {str(tmp_path)!r} is a folder" in line, line


def test_item14_failed_run_leaves_no_replay_page(tmp_path, monkeypatch):
    """With --html, a run whose analysis fails leaves neither the files nor the page."""
    out = tmp_path / "out"
    page = out / "run.html"

    def broken(log):
        raise RuntimeError("analysis failed")

    monkeypatch.setattr(analysis, "analyze", broken)
    with pytest.raises(RuntimeError, match="analysis failed"):
        cli.main(["simulate", BASIC, "--out", str(out), "--html", str(page)])
    assert sorted(p.name for p in out.iterdir()) == []


BIG = "1" + "0" * 400  # an integer beyond a float's range (1e400)


@pytest.mark.parametrize(
    "text, pattern",
    [
        (f"duration: {BIG}\n", r"^duration must be a finite number, got an integer of 1329 bits$"),
        (f"controller: {{dead_band: {BIG}}}\n", r"^controller\.dead_band must be a finite number"),
        (f"command: [{{start: {BIG}}}]\n", r"^command\[0\]\.start must be a finite number"),
        (
            f"initial_positions_deg: [{BIG}, 0, 0, 0, 0, 0]\n",
            r"^initial_positions_deg\[0\] must be a finite number, got an integer of 1329 bits$",
        ),
        (
            f"position_limits_deg: {{4: [-{BIG}, 10]}}\n",
            r"^position_limits_deg\.4\[0\] must be a finite number",
        ),
        (
            f"position_limits_deg: {{{BIG}: [-10, 10]}}\n",
            r"^position_limits_deg: joint an integer of 1329 bits is not a joint number 1-6$",
        ),
        (
            "duration: " + "9" * 5000 + "\n",
            r"^scenario is not valid YAML at line 1: an integer of 5000 digits is too long$",
        ),
    ],
)
def test_integers_beyond_a_float_are_refused_naming_the_field(text, pattern):
    """1 followed by 400 zeros overflows float(): one line naming the field, never an
    OverflowError (the bit count is 400 log2(10) = 1328.8, so 1329 bits)."""
    with pytest.raises(scen.ScenarioError) as info:
        scen.load_scenario(text=text)
    assert re.search(pattern, str(info.value)), str(info.value)


@pytest.mark.parametrize("dpi", ["0", "-5", "100000"])
def test_reproduce_dpi_out_of_range(tmp_path, capfd, monkeypatch, dpi):
    """An absurd --dpi is refused before any run (a figure at 1e5 dpi would not fit in
    memory); the run is made to fail the test."""
    from wristdrake.apps import reproduce

    monkeypatch.setattr(reproduce, "run_maneuvers", lambda *a, **k: pytest.fail("ran"))
    line = _one_error_line(capfd, cli.main(["reproduce", "--out", str(tmp_path), f"--dpi={dpi}"]))
    assert f"--dpi must be positive and at most 600, got {dpi}" in line, line


def test_read_csv_reads_logs_without_status_names(tmp_path):
    """A log.csv written before the status_names column existed (ending at ``fault``)
    reads to the same arrays as the log with it."""
    log = simulation.simulate(scen.load_scenario(text="duration: 1.0\n"))
    log.write_csv(tmp_path / "new.csv")
    lines = (tmp_path / "new.csv").read_text().splitlines()
    (tmp_path / "old.csv").write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")
    new, old = simulation.read_csv(tmp_path / "new.csv"), simulation.read_csv(tmp_path / "old.csv")
    assert "status_names" not in new and sorted(new) == sorted(old)
    for name in new:
        np.testing.assert_array_equal(new[name], old[name], err_msg=name)
