"""Every Python example of README.md and docs/api.md, and the example scripts, run from an
empty folder.

Each ```python block of README.md and of docs/api.md (the longer API examples) runs in a
fresh interpreter whose working directory holds nothing; a ``print(...)  # EXPECTED`` line
must print EXPECTED (numbers compared to the precision they are written with, other text
exactly). tests/test_wheel.py runs the
same blocks against an installed wheel.
"""

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
API = README.parent / "docs" / "api.md"
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def python_blocks(text=None):
    """The ```python blocks of ``text`` (default: README.md, then docs/api.md), in order
    (a list of source strings)."""
    text = README.read_text() + "\n" + API.read_text() if text is None else text
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


def expected_prints(block):
    """The ``# EXPECTED`` comment of each ``print(...)`` line of ``block``, in order."""
    return [m.group(1).strip() for m in re.finditer(r"^\s*print\(.*\)\s+#\s*(.+)$", block, re.M)]


def check_prints(expected, stdout):
    """Assert that ``stdout`` (one line per print) shows the ``expected`` values."""
    lines = stdout.strip().splitlines()
    assert len(lines) == len(expected), (expected, stdout)
    for want, got in zip(expected, lines, strict=True):
        want_numbers = _NUMBER.findall(want)
        if not want_numbers:
            assert got.strip() == want, (want, got)
            continue
        got_numbers = _NUMBER.findall(got)
        assert len(got_numbers) == len(want_numbers), (want, got)
        for w, g in zip(want_numbers, got_numbers, strict=True):
            # Written to the last digit shown: "52.8" means within one unit of that digit
            # (0.1), since the printed value is rounded too: a last-bit difference on
            # another machine can move a value on a rounding edge by one unit, no more.
            places = len(w.split(".")[1]) if "." in w else 0
            assert math.isclose(float(g), float(w), abs_tol=10.0**-places + 1e-12), (
                want,
                got,
            )


def run_in(folder, python, args):
    """Run ``python args`` in ``folder`` (nothing else on its path); return the result."""
    return subprocess.run([str(python), *args], cwd=folder, capture_output=True, text=True)


def test_readme_has_the_two_api_examples():
    blocks = python_blocks()
    assert len(blocks) >= 2
    assert "scenarios.load_example" in blocks[0]
    assert expected_prints(blocks[0]) == ["True"]
    # The own-diagram example: joints 4 and 6 at 90 deg after the counter-rotation.
    assert expected_prints(blocks[1]) == ["[0, 0, 0, -90, 52.8, 90]"]
    # The dynamic station driven through its ports: the same counter-rotation, joint 5
    # 0.4 deg further (AB2's first step of joint 5 is 1.5 h M: 0.5 x 0.03125 x 0.5 rad
    # = 0.45 deg more than Euler's), the servo trailing the integrated angles by 0.1 deg.
    assert len(blocks) >= 3
    assert "station.make_station" in blocks[2] and '"desired_positions"' in blocks[2]
    assert expected_prints(blocks[2]) == ["[0, 0, 0, -90, 53.2, 90]"]


def test_check_prints_compares_numbers_to_their_written_precision():
    check_prints(["[0, 0, 0, -90, 52.8, 90]"], "[  0.    0.    0.  -90.   52.8  90. ]\n")
    with pytest.raises(AssertionError):
        check_prints(["[0, 0, 0, -90, 52.8, 90]"], "[  0.    0.    0.  -90.   53.0  90. ]\n")
    check_prints(["[0, 0, 0, -90, 52.8, 90]"], "[  0.    0.    0.  -90.   52.9  90. ]\n")
    with pytest.raises(AssertionError):
        check_prints(["True"], "False\n")


@pytest.mark.parametrize("index", range(len(python_blocks())))
def test_readme_python_block_runs_from_an_empty_folder(index, tmp_path):
    run_block_from_an_empty_folder(python_blocks()[index], tmp_path)


def run_block_from_an_empty_folder(block, tmp_path, python=sys.executable):
    """Run ``block`` in an empty folder with ``python``; check its ``# EXPECTED`` prints."""
    script = tmp_path / "block.py"
    script.write_text(block)
    folder = tmp_path / "empty"
    folder.mkdir()
    result = run_in(folder, python, [str(script)])
    assert result.returncode == 0, result.stderr
    check_prints(expected_prints(block), result.stdout)


def test_analyze_my_run_runs_a_shipped_scenario_from_an_empty_folder(tmp_path):
    # The basic coordinated maneuver: the hand waits for the 90 deg counter-rotation of
    # joints 4 and 6 at 0.5 rad/s (paper fig. 7: pi/2 / 0.5 = 3.14 s), then completes.
    result = run_in(
        tmp_path, sys.executable, ["-m", "wristdrake.examples.analyze_my_run", "basic_coordinated"]
    )
    assert result.returncode == 0, result.stderr
    last = result.stdout.strip().splitlines()[-1]
    assert "lag 3.141 s" in last and last.endswith("completed"), last


def test_analyze_my_run_names_a_missing_scenario(tmp_path):
    result = run_in(
        tmp_path, sys.executable, ["-m", "wristdrake.examples.analyze_my_run", "no_such_maneuver"]
    )
    assert result.returncode == 2
    assert "'no_such_maneuver' does not exist" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("plant", ["kinematic", "dynamic"])
def test_analyze_my_run_of_a_log_prints_the_metrics_json_beside_it(plant, tmp_path):
    # The docstring's promise: from a log.csv, the same JSON as the metrics.json that
    # `wristdrake simulate` wrote beside it (the CSV holds floats exactly), the dynamic
    # run's tracking error and torque ratios included.
    import json

    (tmp_path / "run.yaml").write_text(f"plant: {{type: {plant}}}\nduration: 3\n")
    made = run_in(
        tmp_path, sys.executable, ["-m", "wristdrake", "simulate", "run.yaml", "--out", "m"]
    )
    assert made.returncode == 0, made.stderr
    result = run_in(
        tmp_path,
        sys.executable,
        ["-m", "wristdrake.examples.analyze_my_run", "run.yaml", "--log", "m/log.csv"],
    )
    assert result.returncode == 0, result.stderr
    printed, _ = json.JSONDecoder().raw_decode(result.stdout)
    written = json.loads((tmp_path / "m" / "metrics.json").read_text())
    assert printed == written
    assert ("max_torque_ratio" in written) == (plant == "dynamic")


def test_analyze_custom_loop_runs_from_an_empty_folder(tmp_path):
    result = run_in(tmp_path, sys.executable, ["-m", "wristdrake.examples.analyze_custom_loop"])
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert [line.split(":")[0].strip() for line in lines] == ["resolved_rate", "coordinated"]
    # The coordinated movement holds the hand: no path deviation, no rate reversal.
    assert "path deviation 0.000 mm" in lines[1] and "rate reversals [0, 0, 0, 0, 0, 0]" in lines[1]
