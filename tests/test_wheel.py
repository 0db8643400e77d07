"""The wheel, installed into a fresh virtual environment, runs every command from an empty folder.

Builds the wheel of this source tree (``pip wheel --no-deps``, from a copy of the tree so
that nothing stale is packed), installs it with ``--no-deps`` into a new venv whose
dependencies (drake, numpy, matplotlib, PyYAML) come from this interpreter's
site-packages through a ``.pth`` file (so nothing is downloaded again), and then, from an
empty folder, runs each command and every Python example of README.md and docs/api.md.
The whole module takes about a minute.
"""

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from test_readme_examples import check_prints, expected_prints, python_blocks

ROOT = Path(__file__).resolve().parents[1]
_SKIP_COPY = shutil.ignore_patterns(
    ".venv*",
    ".git",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".pytest_cache",
    ".hypothesis",
    "out",
)


def _run(args, *, cwd, env):
    # No timeout: how long a command takes is the machine's load, not the package's
    # behaviour (a 300 s limit fired on a loaded 2-core machine in `bench`).
    result = subprocess.run(
        [str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True
    )
    assert result.returncode == 0, f"{args}: exit {result.returncode}\n{result.stderr[-3000:]}"
    return result


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv python, wristdrake script, empty folder, env, wheel path) of a fresh install."""
    import pydrake

    base = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    src = base / "src"
    shutil.copytree(ROOT, src, ignore=_SKIP_COPY)
    dist = base / "dist"
    _run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(src), "-w", dist],
        cwd=base,
        env=env,
    )
    (wheel,) = dist.glob("wristdrake-*.whl")

    venv = base / "venv"
    _run([sys.executable, "-m", "venv", venv], cwd=base, env=env)
    python = venv / "bin" / "python"
    site = Path(
        _run(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            cwd=base,
            env=env,
        ).stdout.strip()
    )
    _run([python, "-m", "pip", "install", "--no-deps", "-q", wheel], cwd=base, env=env)
    # The dependencies: the folder that holds pydrake (and, in a venv, numpy and the rest),
    # added after the install so that pip never sees this interpreter's own wristdrake.
    (site / "_wristdrake_test_deps.pth").write_text(str(Path(pydrake.__file__).parents[1]) + "\n")
    empty = base / "empty"
    empty.mkdir()
    return python, venv / "bin" / "wristdrake", empty, env, wheel


def test_wheel_carries_the_models_the_scenarios_and_the_licence(installed):
    *_, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {
        "wristdrake/models/arm.sdf",
        "wristdrake/models/package.xml",
        "wristdrake/examples/basic_coordinated.yaml",
        "wristdrake/examples/compare/lost_axis.yaml",
        "wristdrake/examples/analyze_my_run.py",
    } <= names
    licences = {n.rsplit("/", 1)[-1] for n in names if ".dist-info/" in n and "licen" in n.lower()}
    assert {"LICENSE", "NOTICE"} <= licences
    metadata = (
        zipfile.ZipFile(wheel)
        .read(next(n for n in names if n.endswith(".dist-info/METADATA")))
        .decode()
    )
    assert "BSD-3-Clause" in metadata


def test_the_wheel_and_its_command_carry_the_package_version(installed):
    python, wristdrake, empty, env, wheel = installed
    # pyproject.toml's version is wristdrake/__init__.py's __version__ (dynamic).
    source = (ROOT / "wristdrake" / "__init__.py").read_text()
    version = source.split('__version__ = "', 1)[1].split('"', 1)[0]
    assert wheel.name.startswith(f"wristdrake-{version}-")
    out = _run(
        [python, "-c", "import importlib.metadata as m; print(m.version('wristdrake'))"],
        cwd=empty,
        env=env,
    )
    assert out.stdout.strip() == version
    assert _run([wristdrake, "--version"], cwd=empty, env=env).stdout == f"wristdrake {version}\n"


def test_installed_package_is_the_wheel_not_the_source_tree(installed):
    python, _, empty, env, _ = installed
    out = _run(
        [
            python,
            "-c",
            "import wristdrake, wristdrake.scenarios.catalog as e; "
            "print(wristdrake.__file__); print(e.examples_dir())",
        ],
        cwd=empty,
        env=env,
    )
    package, examples = out.stdout.split()
    venv = python.parents[1]
    assert Path(package).is_relative_to(venv) and Path(examples).is_relative_to(venv)


def test_simulate_a_shipped_scenario(installed):
    _, wristdrake, empty, env, _ = installed
    out = _run([wristdrake, "simulate", "basic_coordinated", "--out", "o1"], cwd=empty, env=env)
    # Paper fig. 7: 8 s at 1/32 s is 257 rows; the hand waits pi/2 / 0.5 = 3.14 s.
    assert "257 steps" in out.stdout and "lag 3.141 s" in out.stdout
    assert "completed True" in out.stdout
    assert json.loads((empty / "o1" / "metrics.json").read_text())["completed"] is True


def test_reproduce(installed):
    _, wristdrake, empty, env, _ = installed
    out = _run(
        [wristdrake, "reproduce", "--out", "o2", "--quiet", "--dpi", "30"], cwd=empty, env=env
    )
    assert "6 of 6 paper results hold" in out.stdout
    summary = json.loads((empty / "o2" / "summary.json").read_text())
    assert [r["holds"] for r in summary["results"]] == [True] * 6
    assert (empty / "o2" / "fig9_theta4_limit_coordinated.png").is_file()


def test_compare_every_maneuver(installed):
    _, wristdrake, empty, env, _ = installed
    out = _run(
        [wristdrake, "compare", "--out", "o3", "--quiet", "--controllers", "coordinated,pinv"],
        cwd=empty,
        env=env,
    )
    rows = json.loads((empty / "o3" / "compare.json").read_text())["rows"]
    # Every shipped maneuver ran (8 of them, 2 controllers).
    assert len(rows) == 16 and "16 runs" in out.stdout
    ours = {r["maneuver"]: r for r in rows if r["controller"] == "coordinated"}
    assert ours["basic"]["completed"] is True and ours["lost_axis"]["completed"] is True
    assert (empty / "o3" / "compare.md").is_file()


def test_bench(installed):
    _, wristdrake, empty, env, _ = installed
    # The report's structure only (every figure is a time: no number is checked), from
    # the short run (bench.QUICK): every section of the full report, on small runs.
    out = _run([wristdrake, "bench", "--quick", "--json", "b.json"], cwd=empty, env=env)
    for section in (
        "controller update cost in the diagram",
        "real-time factor at 32 Hz",
        "real-time factor at 1 kHz",
        "with the pure-Python step",
        "bare calls outside the diagram:         solve_step",
        "where a step's time goes",
        "the kernels alone",
        "compiled kernels' first calls:          compiling not timed (--quick)",
        "dynamic arm step",
        "abb_irb2400 singular_tilt:",
        "kuka_kr6r900sixx singular_tilt:",
        "analysis of a varied run:               6 s in",
        "sweep (6 runs of examples/sweeps/singular_neighbourhood.yaml",
        "parallel efficiency",
    ):
        assert section in out.stdout, section
    m = json.loads((empty / "b.json").read_text())
    # The basic maneuver cut to 1 s at 1/32 s; one repeat; every controller and arm.
    assert m["quick"] is True and m["repeats"] == 1 and m["duration_s"] == 1.0
    assert set(m["controllers"]) == {
        "coordinated", "resolved_rate", "drake_diffik", "dls", "pinv", "servo"
    }  # fmt: skip
    assert set(m["arms"]) == {"paper", "abb_irb2400", "kuka_kr6r900sixx"}
    assert m["first_call_s"]["compile"] is None and m["first_call_s"]["cached"] > 0
    assert m["analysis_scaling"]["durations_s"] == [6.0, 60.0]
    # 6 s and 60 s at 1/32 s: 193 and 1921 samples.
    assert m["analysis_scaling"]["samples"] == [193, 1921]
    assert m["sweep_runs"] == 6 and m["sweep_rounds"] == 1


def test_soak(installed):
    _, wristdrake, empty, env, _ = installed
    out = _run([wristdrake, "soak", "--hours", "0.001"], cwd=empty, env=env)
    assert out.stdout.strip().splitlines()[-1] == "all invariants held"


def test_teleop_help(installed):
    _, wristdrake, empty, env, _ = installed
    out = _run([wristdrake, "teleop", "--help"], cwd=empty, env=env)
    assert "--scenario" in out.stdout


def test_bad_name_is_one_line_and_status_2(installed):
    _, wristdrake, empty, env, _ = installed
    result = subprocess.run(
        [str(wristdrake), "simulate", "basic", "--out", "o4"],
        cwd=empty,
        env=env,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 2
    assert result.stderr.startswith("wristdrake: error: scenario file 'basic' does not exist")
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (empty / "o4").exists()


@pytest.mark.parametrize("index", range(len(python_blocks())))
def test_readme_python_block(installed, index, tmp_path):
    python, _, empty, env, _ = installed
    block = python_blocks()[index]
    script = tmp_path / "block.py"
    script.write_text(block)
    out = _run([python, script], cwd=empty, env=env)
    check_prints(expected_prints(block), out.stdout)


def test_example_scripts(installed):
    python, _, empty, env, _ = installed
    out = _run(
        [python, "-m", "wristdrake.examples.analyze_my_run", "theta4_limit_coordinated"],
        cwd=empty,
        env=env,
    )
    assert out.stdout.strip().endswith("completed")  # paper fig. 9: completes
    out = _run([python, "-m", "wristdrake.examples.analyze_custom_loop"], cwd=empty, env=env)
    assert len(out.stdout.strip().splitlines()) == 2
