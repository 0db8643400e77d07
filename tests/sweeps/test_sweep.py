"""Sweeps on Dask: spec validation, determinism across worker counts, resume, a killed
worker, a real multi-process cluster on localhost, grid and random row counts."""

import copy
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pq = pytest.importorskip("pyarrow.parquet")

import wristdrake.sweeps.engine as mut  # noqa: E402
from wristdrake.apps import cli, compare  # noqa: E402
from wristdrake.arms import model as arm  # noqa: E402
from wristdrake.scenarios import scenario as scen  # noqa: E402
from wristdrake.simulation import controllers  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# A short run (0.5 s, 16 steps) at the exact wrist singularity: cheap, and still the
# paper's case (the command's direction decides whether joint 5 can start at once).
BASE = """\
  duration: 0.5
  initial_positions_deg: [0, 30, 60, 0, 0, 45]
  command:
    - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}
  controller: {rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]}
"""

RANDOM_SPEC = f"""\
base:
{BASE}controllers: [coordinated, drake_diffik]
samples: 4
seed: 3
axes:
  initial_positions_deg.5: {{uniform: [-90, 90]}}
  command.0.direction_deg: {{values: [0, 45, 90]}}
"""

GRID_SPEC = f"""\
base:
{BASE}controllers: [coordinated, pinv]
axes:
  initial_positions_deg.5: {{values: [0, 90]}}
  controller.dead_band: {{linspace: [1.0e-5, 1.0e-3, 2]}}
"""


def write(tmp_path, text, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def table_without_wall(path):
    """results.parquet sorted by (run, controller), without the wall-time column."""
    table = pq.read_table(path)
    return table.drop(["wall_s"]).sort_by([("run", "ascending"), ("controller", "ascending")])


@pytest.fixture(scope="module")
def cluster():
    """A local cluster of two worker processes (nannies restart a killed one)."""
    before = dict(os.environ)
    client, local = mut.start_client(workers=2)
    client.wait_for_workers(2, timeout=60)
    assert len(client.scheduler_info()["workers"]) == 2
    # The workers' environment stays theirs (Dask's nannies write it into this
    # process's os.environ; before, WRISTDRAKE_NOTES=0 here silenced every later note).
    assert {k: os.environ.get(k) for k in mut.worker_environ()} == {
        k: before.get(k) for k in mut.worker_environ()
    }
    assert client.run(lambda: os.environ.get("WRISTDRAKE_NOTES")) == {
        w: "0" for w in client.scheduler_info()["workers"]
    }
    yield client
    client.close()
    local.close()


# --------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    "axes, extra, needle",
    [
        ("initial_positions_deg.9: {values: [1]}", "", "initial_positions_deg.9"),
        ("controller.nonsense: {values: [1]}", "", "controller.nonsense"),
        ("command.3.twist.0: {values: [1]}", "", "command.3"),
        ("initial_positions_deg.5: {values: []}", "", "values is empty"),
        ("initial_positions_deg.5: {uniform: [10, 10]}", "samples: 5\n", "empty range"),
        ("initial_positions_deg.5: {linspace: [0, 10, -3]}", "", "count must be positive"),
        ("initial_positions_deg.5: {values: [1]}", "samples: -1\n", "samples must be positive"),
        ("initial_positions_deg.5: {values: [1]}", "samples: 0\n", "samples must be positive"),
        (
            "initial_positions_deg.5: {values: [1]}",
            "controllers: [coordinated, jacobian]\n",
            "unknown controller 'jacobian'",
        ),
        ("initial_positions_deg.5: {uniform: [0, 10]}", "", "needs random sampling"),
        # The spec's name is text of the files written, checked as a scenario's name is.
        (
            "initial_positions_deg.5: {values: [1]}",
            'name: "\\ud800"\n',
            "name must be text that UTF-8 can encode",
        ),
        (
            "initial_positions_deg.5: {values: [1]}",
            'name: "a\\nb"\n',
            "name must hold no control character",
        ),
        ("model: {values: [1.5]}", "", "model"),
        ("controller.dead_band: {values: [1.0e-5, 2.0]}", "", "value 2.0: controller: dead_band"),
        # An integer beyond a float's range is refused (not an OverflowError).
        (
            "controller.dead_band: {values: [1" + "0" * 400 + "]}",
            "",
            "values[0] must be a finite number",
        ),
        ("command.0.twist: {values: [1]}", "", "not a single value"),
        # An index is ASCII digits: int() would read Arabic-Indic 3 and 1_0 as 3 and 10.
        ("initial_positions_deg.\u0663: {values: [1]}", "", "is not an entry"),
        ("command.0_0.twist.0: {values: [1]}", "", "is not an entry"),
        # Each run's controller name sets controller.method: an axis on it would be
        # overwritten while its column recorded the value as if it had run.
        (
            "controller.method: {values: [resolved_rate, coordinated]}",
            "",
            "axes.controller.method: the controllers list chooses the method",
        ),
        # YAML 1.2: yes is a word, not YAML 1.1's true.
        (
            "controller.limit_aware: {values: [yes]}",
            "",
            "values[0] must be true or false, got 'yes'",
        ),
    ],
)
def test_a_bad_spec_is_one_line_naming_the_field_exit_2(tmp_path, capsys, axes, extra, needle):
    spec = write(tmp_path, f"base: {EXAMPLES / 'basic_coordinated.yaml'}\n{extra}axes:\n  {axes}\n")
    rc = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("wristdrake: error: ") and err.count("\n") == 1, err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing written for a bad spec


@pytest.mark.parametrize(
    "text, needle",
    [
        (
            "axes:\n  duration: {values: [1, 2]}\n  duration: {values: [3]}\n",
            "sweep spec: key 'duration' appears twice, at lines 3 and 4",
        ),
        ("seed: 1\nsamples: 2\nseed: 2\naxes:\n  duration: {uniform: [1, 2]}\n", "'seed'"),
    ],
)
def test_a_duplicate_key_in_a_spec_is_one_line_naming_it_and_both_lines(
    tmp_path, capsys, text, needle
):
    spec = write(tmp_path, f"base: {EXAMPLES / 'basic_coordinated.yaml'}\n{text}")
    rc = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("wristdrake: error: ") and err.count("\n") == 1, err
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "axes, needle",
    [
        (
            "  initial_positions_deg.5: {values: [0]}\n"
            "  initial_positions_deg.05: {values: [90]}\n",
            "axes.initial_positions_deg.5 and axes.initial_positions_deg.05 are one field "
            "(initial_positions_deg.5)",
        ),
        (
            "  command.0.twist.0: {values: [0.1]}\n  command.00.twist.000: {values: [0.2]}\n",
            "(command.0.twist.0)",
        ),
    ],
)
def test_two_spellings_of_one_axis_are_refused(tmp_path, capsys, axes, needle):
    # Before: two columns, and the parquet said the runs started at 0 and 90 deg while
    # both ran from the last one's value.
    spec = write(tmp_path, f"base: {EXAMPLES / 'basic_coordinated.yaml'}\naxes:\n{axes}")
    rc = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert needle in err and "give it one axis" in err
    assert not (tmp_path / "out").exists()


def test_a_duplicate_key_in_a_base_file_is_named_too(tmp_path, capsys):
    base = write(tmp_path, "duration: 1\nduration: 2\n", "base.yaml")
    spec = write(tmp_path, f"base: {base}\naxes:\n  controller.dead_band: {{values: [0.1]}}\n")
    rc = cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert "key 'duration' appears twice, at lines 1 and 2" in err


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--workers", "0"], "--workers must be at least 1"),
        (["--workers", "100000"], "more than 4 x"),
        (["--limit", "0"], "--limit must be at least 1"),
        (["--workers", "1", "--scheduler", "tcp://127.0.0.1:1"], "with --scheduler"),
    ],
)
def test_bad_options_are_one_line_before_any_cluster(tmp_path, capsys, args, needle):
    spec = write(tmp_path, GRID_SPEC)
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")] + args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err
    assert not (tmp_path / "out").exists()


def test_a_base_scenario_that_does_not_load_is_one_line(tmp_path, capsys):
    bad = write(tmp_path, "duration: -1\n", "bad.yaml")
    spec = write(tmp_path, f"base: {bad.name}\naxes: {{}}\n")
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "base" in err and "duration" in err


def test_the_spec_and_the_base_file_are_read_as_simulate_reads_them(tmp_path):
    """YAML 1.2 in both files: the base's ``010`` is ten (YAML 1.1: octal eight) as in
    ``simulate``, and the run is set up from the mapping that was checked; the spec's
    ``1e-3`` is a number (YAML 1.1: a string)."""
    base = write(tmp_path, textwrap.dedent(BASE).replace("0, 0, 45]", "0, 0, 010]"), "base.yaml")
    assert scen.load_scenario(base).initial_positions_deg[5] == 10.0  # what simulate runs
    spec = mut.load_spec(
        write(
            tmp_path,
            "base: base.yaml\nsamples: 2\naxes:\n"
            "  controller.dead_band: {values: [1e-3, 2E-3]}\n"
            "  controller.period: {uniform: [1e-3, 2e-3]}\n",
        )
    )
    assert spec.base["initial_positions_deg"][5] == 10
    assert spec.axes[0].values == (1e-3, 2e-3) and spec.axes[1].values == (1e-3, 2e-3)
    ran = scen.load_scenario(data=mut.scenario_mapping(spec.base, {}))
    assert ran.initial_positions_deg == scen.load_scenario(base).initial_positions_deg


def test_relative_model_paths_are_from_the_base_file_and_the_spec(tmp_path, monkeypatch):
    """A base file's relative ``model:`` is from its folder (as ``simulate`` takes it),
    a ``model`` axis value from the spec's folder; the hash is of the files as written,
    so the same files in another folder have the same hash."""
    sweeps, sub = tmp_path / "a" / "sweeps", tmp_path / "a" / "sweeps" / "sub"
    sub.mkdir(parents=True)
    shutil.copy(arm.models_dir() / "arm.sdf", sub / "my_arm.sdf")
    write(sub, "model: my_arm.sdf\n" + textwrap.dedent(BASE), "base.yaml")
    spec_file = write(
        sweeps,
        "base: sub/base.yaml\naxes:\n"
        "  model: {values: [sub/my_arm.sdf, package://wristdrake/arm.sdf]}\n",
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    spec = mut.load_spec(spec_file)
    assert spec.base["model"] == str(sub / "my_arm.sdf")
    assert spec.base["model"] == scen.load_scenario(sub / "base.yaml").model  # as simulate
    assert spec.axes[0].values == (str(sub / "my_arm.sdf"), "package://wristdrake/arm.sdf")
    for values in ({}, {"model": spec.axes[0].values[0]}):
        row = mut.run_unit(spec.base, 0, "coordinated", values)
        assert row["error"] == "" and row["completed"] is not None, row["error"]
    shutil.copytree(tmp_path / "a", tmp_path / "b")
    moved = mut.load_spec(tmp_path / "b" / "sweeps" / "spec.yaml")
    assert moved.base["model"] == str(tmp_path / "b" / "sweeps" / "sub" / "my_arm.sdf")
    assert moved.hash == spec.hash
    write(tmp_path / "b" / "sweeps" / "sub", "model: other.sdf\n", "base.yaml")
    assert mut.load_spec(tmp_path / "b" / "sweeps" / "spec.yaml").hash != spec.hash


def test_the_pending_plant_axis_is_accepted_and_a_failing_run_is_a_row_with_its_error():
    spec = mut.load_spec(text=f"base:\n{BASE}axes:\n  plant.type: {{values: [kinematic]}}\n")
    assert [a.path for a in spec.axes] == ["plant.type"]
    row = mut.run_unit(spec.base, 0, "coordinated", {"model": "no/such/arm.urdf"})
    assert row["error"].startswith("ScenarioError: model") and "\n" not in row["error"]
    assert row["completed"] is None and row["lag_s"] is None


def test_without_dask_the_command_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    spec = write(tmp_path, GRID_SPEC)
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'wristdrake[sweep]'" in err


def test_grid_and_random_sampling_give_the_documented_number_of_runs():
    grid = mut.load_spec(text=GRID_SPEC)
    # 2 values x 2 linspace points = 4 samples, x 2 controllers.
    assert grid.num_samples == 4 and len(mut.units_of(grid)) == 8
    assert [s["controller.dead_band"] for s in grid.sample_values()] == [1e-5, 1e-3] * 2
    rand = mut.load_spec(text=RANDOM_SPEC)
    units = mut.units_of(rand)
    assert len(units) == 4 * 2 and len(mut.units_of(rand, limit=3)) == 3 * 2
    # The samples are those of numpy's Generator seeded with 3, axis after axis.
    import numpy as np

    rng = np.random.default_rng(3)
    theta6 = rng.uniform(-90, 90, size=4)
    direction = np.array([0.0, 45.0, 90.0])[rng.integers(0, 3, size=4)]
    got = rand.sample_values()
    np.testing.assert_array_equal([s["initial_positions_deg.5"] for s in got], theta6)
    np.testing.assert_array_equal([s["command.0.direction_deg"] for s in got], direction)


def test_an_axis_value_lands_in_the_scenario_at_its_path():
    spec = mut.load_spec(text=GRID_SPEC)
    raw = mut.scenario_mapping(
        spec.base,
        {
            "initial_positions_deg.5": 90.0,
            "controller.dead_band": 1e-3,
            "command.0.direction_deg": 30.0,
            "command.0.twist.5": 0.01,
        },
    )
    s = scen.load_scenario(data=raw)
    assert s.initial_positions_deg == [0, 30, 60, 0, 0, 90.0]
    assert s.controller.dead_band == 1e-3
    # direction 30 deg from X6 toward Y6, the base's 0.5 rad/s kept; vz set by its path.
    assert s.command[0].twist == pytest.approx(
        [0.5 * math.cos(math.radians(30)), 0.5 * math.sin(math.radians(30)), 0, 0, 0, 0.01],
        abs=1e-15,
    )
    assert spec.base["initial_positions_deg"][5] == 45  # the base is not changed


# Samples run in turn through one cache: the start, the command, our parameters and the
# duration change without a rebuild; rate limits and dead band rebuild a baseline (it takes
# no parameters once built); plant.type and model rebuild every controller; the last
# sample starts outside joint 6's +-270 deg limit (an error row, as a fresh build's).
CACHE_SAMPLES = [
    {},
    {"initial_positions_deg.5": 10.0, "initial_positions_deg.4": 3.0},
    {"command.0.direction_deg": 60.0, "command.0.scale": 0.5},
    {"controller.dead_band": 1e-3, "controller.coordination_band_deg": 1.0},
    {"controller.rate_limits.3": 0.3},
    {"duration": 0.75, "initial_positions_deg.5": -30.0},
    {"plant.type": "dynamic"},
    {"plant.type": "dynamic", "initial_positions_deg.5": -20.0, "command.0.direction_deg": 30.0},
    {"model": str(EXAMPLES.parent / "models" / "arm.sdf"), "initial_positions_deg.4": 2.0},
    {"initial_positions_deg.5": 30.0},
    {"initial_positions_deg.5": 400.0},
]


@pytest.mark.parametrize("controller", controllers.CONTROLLERS)
def test_cached_rows_are_a_fresh_builds_rows_bit_for_bit(controller):
    base = mut.load_spec(text=f"base:\n{BASE}axes: {{}}\n").base
    cache = mut.SimulationCache()
    for run, values in enumerate(CACHE_SAMPLES):
        row = mut.run_unit(base, run, controller, values, cache=cache)
        # Source: a fresh build of the same scenario (compare.run_pair, as before the cache).
        try:
            s = scen.load_scenario(data=mut.scenario_mapping(base, values))
            fresh, error = mut.metric_values(compare.run_pair(controller, s)[1]), ""
        except ValueError as e:
            fresh = {name: None for name, _ in mut.METRIC_COLUMNS}
            error = f"{type(e).__name__}: {mut._first_line(e)}"
        assert row["error"] == error, (run, values)
        assert (error != "") == (run == len(CACHE_SAMPLES) - 1), error  # only the last fails
        assert {k: row[k] for k in fresh} == fresh, (run, values)
    assert row["error"].startswith("ScenarioError: initial_positions_deg[5] = 400.0 deg")
    # Builds: ours the base, the dynamic plant and the model file (the rest reran them);
    # a baseline also one for the dead band's and one for the rate limit's sample.
    assert cache.builds == (3 if controller in controllers.OURS else 5)
    assert cache.runs == len(CACHE_SAMPLES) - 1


def test_a_new_sweep_token_empties_the_process_cache():
    cache = mut.process_cache("sweep-a")
    cache._sims["key"] = object()
    assert mut.process_cache("sweep-a") is cache and "key" in cache._sims
    assert mut.process_cache("sweep-b") is cache and not cache._sims


# --------------------------------------------------------------------- on Dask


def test_same_spec_and_seed_give_the_same_table_with_one_and_two_workers(tmp_path, cluster):
    spec = mut.load_spec(text=RANDOM_SPEC)
    tables = []
    for n in (1, 2):
        if n == 1:
            client, local = mut.start_client(workers=1)
            client.wait_for_workers(1, timeout=60)
        else:
            client, local = cluster, None
        try:
            result = mut.run_sweep(spec, tmp_path / f"w{n}", client)
        finally:
            if local is not None:
                client.close()
                local.close()
        assert result.total == result.executed == 8 and result.errors == 0
        tables.append(table_without_wall(tmp_path / f"w{n}" / "results.parquet"))
    assert tables[0].num_rows == 8
    assert tables[0].equals(tables[1])
    # Each row is the run itself: sample 2 with Drake's differential IK, run directly.
    sample = spec.sample_values()[2]
    s = copy.deepcopy(scen.load_scenario(data=spec.base))
    s.initial_positions_deg[5] = sample["initial_positions_deg.5"]
    phi = math.radians(sample["command.0.direction_deg"])
    s.command[0].twist = [0.5 * math.cos(phi), 0.5 * math.sin(phi), 0, 0, 0, 0]
    _, metrics, _ = compare.run_pair("drake_diffik", s)
    row = [r for r in tables[0].to_pylist() if r["run"] == 2 and r["controller"] == "drake_diffik"][
        0
    ]
    assert row["path_deviation_m"] == pytest.approx(metrics.path_deviation_m, rel=1e-12)
    assert row["lag_s"] == metrics.lag_s or row["lag_s"] == pytest.approx(metrics.lag_s, rel=1e-12)
    assert row["rate_reversals"] == sum(metrics.rate_reversals)
    assert row["completed"] == metrics.completed


def test_limit_is_said_in_the_summary_and_resume_counts_what_the_table_holds(
    tmp_path, cluster, capsys, monkeypatch
):
    # Before: --limit 3 wrote "(the full grid)" in summary.md, and --resume --limit 2
    # afterwards printed "4 runs" while results.parquet held 6.
    class Borrowed:  # the module's cluster, lent to the command (which closes its client)
        dashboard_link = cluster.dashboard_link

        def __getattr__(self, name):
            return getattr(cluster, name)

        def close(self):
            pass

    monkeypatch.setattr(mut, "start_client", lambda **kw: (Borrowed(), None))
    spec = write(tmp_path, GRID_SPEC)  # 2 x 2 grid points, 2 controllers
    out = tmp_path / "out"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--limit", "3"]) == 0
    printed = capsys.readouterr().out.strip().splitlines()[-1]
    assert printed.startswith(f"6 runs (6 run now, 0 already in {out}), 0 with an error")
    summary = (out / "summary.md").read_text()
    assert "6 runs: 3 samples (the first 3 of the full grid's 4 points, --limit)" in summary
    assert "the full grid)" not in summary
    assert cli.main(["sweep", str(spec), "--out", str(out), "--resume", "--limit", "2"]) == 0
    printed = capsys.readouterr().out.strip().splitlines()[-1]
    assert pq.read_table(out / "results.parquet").num_rows == 6
    assert printed.startswith(f"6 runs (0 run now, 6 already in {out})"), printed
    assert cli.main(["sweep", str(spec), "--out", str(out), "--resume"]) == 0
    printed = capsys.readouterr().out.strip().splitlines()[-1]
    assert printed.startswith(f"8 runs (2 run now, 6 already in {out})"), printed
    assert "8 runs: 4 samples (the full grid) x 2 controllers" in (out / "summary.md").read_text()


def test_resume_skips_the_runs_already_in_the_folder(tmp_path, cluster, capsys):
    spec_path = write(tmp_path, RANDOM_SPEC)
    spec = mut.load_spec(spec_path)
    out = tmp_path / "out"
    first = mut.run_sweep(spec, out, cluster, limit=2)
    assert first.executed == 4
    parts = set((out / "parts").iterdir())
    # The same folder again: refused without --resume, and for another spec even with it.
    assert cli.main(["sweep", str(spec_path), "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    other = write(tmp_path, RANDOM_SPEC.replace("seed: 3", "seed: 4"), "other.yaml")
    assert cli.main(["sweep", str(other), "--out", str(out), "--resume"]) == 2
    assert "another sweep spec" in capsys.readouterr().err
    second = mut.run_sweep(spec, out, cluster, resume=True)
    assert (second.total, second.executed) == (8, 4)  # samples 2 and 3 only
    assert parts <= set((out / "parts").iterdir())  # the first runs' files are kept
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 8
    assert sorted(
        set(zip(table.column("run").to_pylist(), table.column("controller").to_pylist()))
    ) == sorted((r, c) for r in range(4) for c in ("coordinated", "drake_diffik"))
    third = mut.run_sweep(spec, out, cluster, resume=True)
    assert third.executed == 0 and table_without_wall(out / "results.parquet").equals(
        table_without_wall(out / "results.parquet")
    )


def test_a_killed_worker_loses_no_finished_run(tmp_path, cluster):
    spec = mut.load_spec(text=GRID_SPEC.replace("values: [0, 90]", "values: [0, 45, 90]"))
    before = set(cluster.scheduler_info()["workers"])
    killed = []

    def kill_one(n_batches):
        if n_batches == 1 and not killed:
            busy = [w for w, keys in cluster.processing().items() if keys]
            victim = busy[0] if busy else sorted(before)[0]
            pid = cluster.run(os.getpid, workers=[victim])[victim]
            os.kill(pid, signal.SIGKILL)  # the worker process dies at once, mid-task
            killed.append(victim)

    result = mut.run_sweep(spec, tmp_path / "out", cluster, on_batch=kill_one)
    assert killed
    assert result.total == 12 and result.errors == 0
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    keys = list(zip(table.column("run").to_pylist(), table.column("controller").to_pylist()))
    assert sorted(keys) == sorted((r, c) for r in range(6) for c in ("coordinated", "pinv"))
    # The killed process is gone from the cluster (its nanny started a new one).
    deadline = time.monotonic() + 30
    while killed[0] in cluster.scheduler_info()["workers"] and time.monotonic() < deadline:
        time.sleep(0.2)
    assert killed[0] not in cluster.scheduler_info()["workers"]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_sweep_through_scheduler_on_a_real_multi_process_cluster(tmp_path):
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--dashboard-address",
                "127.0.0.1:0",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            env=env,
        )
    ]
    try:
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [
                        sys.executable,
                        "-m",
                        "distributed.cli.dask_worker",
                        address,
                        "--nthreads",
                        "1",
                        "--host",
                        "127.0.0.1",
                        "--no-dashboard",
                    ],
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    env=env,
                )
            )
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        spec = write(tmp_path, GRID_SPEC)
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "wristdrake.apps.cli",
                "sweep",
                str(spec),
                "--out",
                str(tmp_path / "out"),
                "--scheduler",
                address,
            ],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        assert "Dask dashboard: http://127.0.0.1:" in done.stdout
        assert "8/8 runs" in done.stderr  # the progress bar
        table = pq.read_table(tmp_path / "out" / "results.parquet")
        assert table.num_rows == 8 and set(table.column("error").to_pylist()) == {""}
        summary = (tmp_path / "out" / "summary.md").read_text()
        assert "| coordinated | 4 | 0 |" in summary and "| pinv | 4 | 0 |" in summary
        for name in ("completed", "lag_s", "path_deviation_m"):
            assert (tmp_path / "out" / f"map_{name}.png").stat().st_size > 1000
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
