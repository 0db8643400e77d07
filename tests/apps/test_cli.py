"""The wristdrake command line: simulate's outputs and its error reporting."""

import json
import subprocess
import sys

import numpy as np
import pytest

from wristdrake.apps import cli
from wristdrake.apps import simulate as simulate_command
from wristdrake.simulation import runner as simulation


def test_simulate_writes_log_and_metrics(examples, tmp_path, capsys):
    rc = cli.main(
        ["simulate", str(examples / "basic_coordinated.yaml"), "--out", str(tmp_path / "run")]
    )
    assert rc == 0
    header = (tmp_path / "run" / "log.csv").read_text().splitlines()[0]
    assert header == (
        "t,q1,q2,q3,q4,q5,q6,v1,v2,v3,v4,v5,v6,tip_x,tip_y,tip_z,mode,scale,status,fault,"
        "status_names"
    )
    log = simulation.read_csv(tmp_path / "run" / "log.csv")
    # One row per control step including t = 0: 8 s at 1/32 s is 257 rows.
    assert len(log["t"]) == 257
    np.testing.assert_allclose(log["t"], np.arange(257) / 32)
    # Row 0: the zero pose and the first rates (eq. 14: coordinated, 4 and 6 at -/+ M).
    np.testing.assert_allclose(
        [log["tip_x"][0], log["tip_y"][0], log["tip_z"][0]], [0, 0.152, 1.712]
    )
    assert log["mode"][0] == 1 and log["v4"][0] == -0.5 and log["v6"][0] == 0.5
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    for key in (
        "path_deviation_m",
        "lag_s",
        "max_error_m",
        "orientation_error_deg",
        "rate_reversals",
        "completed",
    ):
        assert key in metrics
    assert metrics["path_deviation_m"] < 1e-6 and metrics["completed"] is True


@pytest.mark.parametrize(
    "text, field",
    [
        ("duration: -1\n", "duration"),
        ("controller: {dead_band: 2}\n", "dead_band"),
        ("controller: {method: fast}\n", "method"),
        ("command: [{start: 0, twist: [1, 2]}]\n", r"command\[0\]\.twist"),
        ("durration: 8\n", "durration"),
        ("duration: [8\n", "YAML"),
        ("initial_positions_deg: [0, 0, 0, 0, 120, 0]\n", r"initial_positions_deg\[4\]"),
        ("position_limits_deg: {7: [-1, 1]}\n", "position_limits_deg"),
        ("position_limits_deg: {4: [10, -10]}\n", "position_limits_deg.4"),
        ("model: /nonexistent/arm.sdf\n", "model"),
    ],
)
def test_bad_scenario_exits_2_with_one_line(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "wristdrake.apps.cli",
            "simulate",
            str(path),
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    import re

    assert re.search(field, lines[0]), lines[0]


@pytest.mark.parametrize(
    "flag, limit_aware", [([], True), (["--no-limit-aware"], False), (["--limit-aware"], True)]
)
def test_soak_header_is_what_runs_the_scenarios_period_and_limit_aware(
    tmp_path, capsys, monkeypatch, flag, limit_aware
):
    # A scenario with a 0.5 s period and limit_aware on: the run and its header take
    # both from it, and --limit-aware / --no-limit-aware decide only when given.
    from wristdrake.apps import soak

    ran = []
    real_soak = soak.soak

    def recorded(**kwargs):
        ran.append(kwargs["limit_aware"])
        return real_soak(**kwargs)

    monkeypatch.setattr(soak, "soak", recorded)
    (tmp_path / "per.yaml").write_text("controller: {period: 0.5, limit_aware: true}\n")
    assert (
        cli.main(
            [
                "soak",
                "--hours",
                "0.001",
                "--scenario",
                str(tmp_path / "per.yaml"),
                "--method",
                "coordinated",
                "--integrator",
                "ab2",
                *flag,
            ]
        )
        == 0
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == (
        "soak: 0.001 h simulated per run at 1/2 s, arm "
        f"package://wristdrake/arm.sdf, engine diagram, seed 0, "
        f"limit_aware {limit_aware}"
    )
    assert ran == [limit_aware]
    # 3.6 s at 0.5 s: t = 0, 0.5, ... 3.5, 8 steps (at 1/32 s it would be 116).
    assert lines[1].startswith("coordinated   ab2  : 8 steps,"), lines[1]


def test_soak_without_a_scenario_runs_at_1_32_s_limit_aware(capsys):
    # Without a scenario the soak runs the default scenario's controller: limit_aware on.
    from wristdrake.apps import soak

    assert soak.soak_period() == 1.0 / 32.0 and soak.soak_limit_aware() is True
    assert (
        cli.main(["soak", "--hours", "0.001", "--method", "resolved_rate", "--integrator", "euler"])
        == 0
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("soak: 0.001 h simulated per run at 1/32 s, ")
    assert lines[0].endswith("limit_aware True")
    assert lines[1].startswith("resolved_rate euler: 116 steps,"), lines[1]  # 3.6 s x 32 + 1


def test_a_second_run_into_the_same_out_at_once_is_refused(examples, tmp_path, capsys):
    # Before: two `simulate` runs into one --out both exited 0 and left one run's
    # log.csv beside the other's metrics.json. A run holds its folder (an flock on the
    # folder, released when it ends); here the test holds it, as a first run would.
    from wristdrake import outputs

    out = tmp_path / "out"
    scenario = str(examples / "basic_coordinated.yaml")
    first = outputs.OutputFolder(
        out, simulate_command.SIMULATE_FILES, command="simulate", clear=False
    )
    # Another process...
    other = subprocess.run(
        [sys.executable, "-m", "wristdrake", "simulate", scenario, "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert other.returncode == 2, other.stderr
    assert other.stderr.count("\n") == 1, other.stderr
    assert other.stderr.startswith(f"wristdrake: error: --out {str(out)!r} is in use by another")
    # ... and another run in this one.
    assert cli.main(["simulate", scenario, "--out", str(out)]) == 2
    assert "is in use by another run" in capsys.readouterr().err
    assert not (out / "log.csv").exists() and not (out / "metrics.json").exists()
    first.release()
    assert cli.main(["simulate", scenario, "--out", str(out)]) == 0
    assert (out / "log.csv").is_file() and (out / "metrics.json").is_file()
    # The run let go of the folder when it ended: the next one is not refused.
    assert cli.main(["simulate", scenario, "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [outputs.MANIFEST, "log.csv", "metrics.json"]


def _one_error_line(capsys, rc):
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("wristdrake: error: ") and err.count("\n") == 1, err
    return err


def test_soak_refuses_a_negative_seed_before_its_header(capsys):
    # Before: the header, then numpy's "expected non-negative integer".
    rc = cli.main(["soak", "--seed", "-1", "--hours", "0.0001"])
    out = capsys.readouterr()
    assert rc == 2 and out.out == "", out.out  # nothing printed before the refusal
    assert out.err == "wristdrake: error: --seed must be a non-negative whole number, got -1\n"


def test_a_scenario_that_is_not_a_regular_file_is_named_as_such(tmp_path, capsys):
    # Before: "scenario file '/dev/null' does not exist".
    err = _one_error_line(capsys, cli.main(["simulate", "/dev/null", "--out", str(tmp_path)]))
    assert "scenario file '/dev/null' is not a regular file" in err
    err = _one_error_line(capsys, cli.main(["sweep", "/dev/null", "--out", str(tmp_path / "s")]))
    assert "sweep spec file '/dev/null' is not a regular file" in err
    spec = tmp_path / "spec.yaml"
    spec.write_text("base: /dev/null\naxes:\n  duration: {values: [1]}\n")
    err = _one_error_line(capsys, cli.main(["sweep", str(spec), "--out", str(tmp_path / "s")]))
    assert "base: scenario file '/dev/null' is not a regular file" in err


def test_a_bad_scheduler_address_names_the_option(examples, tmp_path, capsys):
    pytest.importorskip("distributed")
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        f"base: {examples / 'basic_coordinated.yaml'}\naxes:\n  duration: {{values: [1]}}\n"
    )
    args = ["sweep", str(spec), "--out", str(tmp_path / "out"), "--scheduler", "garbage"]
    err = _one_error_line(capsys, cli.main(args))
    assert err.startswith("wristdrake: error: --scheduler 'garbage': cannot connect"), err


def test_a_lag_that_rounds_to_zero_prints_without_a_sign(examples, tmp_path, capsys, monkeypatch):
    import dataclasses

    from wristdrake.analysis import metrics as analysis

    assert (
        simulate_command._fixed(-0.0002, 3) == "0.000"
        and simulate_command._fixed(-0.0005001, 3) == "-0.001"
    )
    assert (
        simulate_command._fixed(3.1415, 3) == "3.142"
        and simulate_command._fixed(-0.0, 3) == "0.000"
    )
    real = analysis.analyze
    # The run's own metrics with the lag a last bit below zero (as a still hand gives).
    monkeypatch.setattr(
        analysis, "analyze", lambda log: dataclasses.replace(real(log), lag_s=-1e-4)
    )
    scenario = str(examples / "basic_coordinated.yaml")
    assert cli.main(["simulate", scenario, "--out", str(tmp_path / "o")]) == 0
    line = capsys.readouterr().out
    assert ", lag 0.000 s," in line and "-0.000" not in line, line


def test_the_version_has_one_source_and_the_installed_metadata_is_it():
    """``wristdrake.__version__`` is the package's version: pyproject.toml reads it
    (``dynamic = ["version"]``), so the installed metadata says the same (an install made
    before a version change says otherwise: install again)."""
    import importlib.metadata
    import re
    from pathlib import Path

    import wristdrake

    assert wristdrake.__version__ == "0.3.0"
    assert importlib.metadata.version("wristdrake") == wristdrake.__version__
    pyproject = (Path(wristdrake.__file__).parents[1] / "pyproject.toml").read_text()
    project = pyproject.split("[project]", 1)[1].split("\n[", 1)[0]
    assert re.search(r'^dynamic = \["version"\]$', project, re.M)
    assert not re.search(r"^version\s*=", project, re.M)  # no second copy
    assert 'version = {attr = "wristdrake.__version__"}' in pyproject


def test_version_option_prints_the_installed_version():
    import importlib.metadata

    argv = [sys.executable, "-m", "wristdrake", "--version"]
    out = subprocess.run(argv, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout == f"wristdrake {importlib.metadata.version('wristdrake')}\n"
    with pytest.raises(SystemExit) as done:
        cli.main(["--version"])
    assert done.value.code == 0
