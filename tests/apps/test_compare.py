"""The comparison command on a small subset: schema, the paper's result 4, the Drake stall."""

import json
import math

import pytest

import wristdrake.apps.compare as mut
from wristdrake.apps import cli
from wristdrake.scenarios import catalog as examples_index

ROW_KEYS = {
    "controller",
    "maneuver",
    "completed",
    "lag_s",
    "path_deviation_mm",
    "orientation_error_deg",
    "oscillations",
    "update_us",
    "singular_tolerance_deg",
}


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    rc = cli.main(
        [
            "compare",
            "--out",
            str(out),
            "--quiet",
            "--controllers",
            "coordinated,drake_diffik,pinv",
            "--maneuvers",
            "basic,pass_through",
        ]
    )
    assert rc == 0
    rows = json.loads((out / "compare.json").read_text())["rows"]
    return out, {(r["controller"], r["maneuver"]): r for r in rows}


def test_writes_every_pair_with_the_documented_keys(small_run):
    out, rows = small_run
    assert set(rows) == {
        (c, m) for c in ("coordinated", "drake_diffik", "pinv") for m in ("basic", "pass_through")
    }
    for row in rows.values():
        assert set(row) == ROW_KEYS
        assert row["update_us"] > 0
    assert (out / "compare_paths.png").stat().st_size > 1000
    md = (out / "compare.md").read_text()
    assert "## basic" in md and "## pass_through" in md


def test_coordinated_completes_the_basic_maneuver_about_pi_over_one_late(small_run):
    _, rows = small_run
    r = rows[("coordinated", "basic")]
    # Paper result 4 (figs. 5 and 7): the tip follows the ideal path exactly, delayed by the
    # 90 deg counter-rotation at 0.5 rad/s, pi / 2 / 0.5 = 3.14 s; no oscillation.
    assert r["completed"]
    assert r["lag_s"] == pytest.approx(math.pi, abs=0.05)
    assert r["path_deviation_mm"] < 0.1
    assert r["oscillations"] == 0


def test_drake_diffik_stalls_at_the_exact_singularity(small_run):
    _, rows = small_run
    # At theta = 0 no joint rotates the hand about X6: the QP's only feasible scale is 0,
    # so the hand never moves (no lag can be fitted) and the maneuver is not completed.
    r = rows[("drake_diffik", "basic")]
    assert not r["completed"]
    assert r["lag_s"] is None
    assert r["path_deviation_mm"] == pytest.approx(0.0, abs=1e-6)


def test_passing_through_the_singularity_along_joint_5_is_exact_for_every_controller(small_run):
    _, rows = small_run
    # pass_through: the command is joint 5 alone (eq. 3 at theta6 = 0), feasible at every
    # step; the pseudo-inverse, the QP and eqs. 3-5 all reproduce it with no lag.
    for c in ("coordinated", "drake_diffik", "pinv"):
        r = rows[(c, "pass_through")]
        assert r["completed"], c
        assert r["lag_s"] == pytest.approx(0.0, abs=0.02), c
        assert r["path_deviation_mm"] < 0.05, c


def test_drake_diffik_progress_is_zero_on_the_basic_maneuver():
    scenario = examples_index.load_maneuver("basic")
    scenario.duration = 1.0
    log, metrics, times = mut.run_pair("drake_diffik", scenario)
    assert metrics.progress == pytest.approx(0.0, abs=1e-9)
    assert len(times) == len(log.t)  # one timed update per control step


def test_markdown_marks_the_best_completed_value_only():
    rows = [
        {
            "controller": "a",
            "maneuver": "m",
            "completed": True,
            "lag_s": 1.0,
            "path_deviation_mm": 2.0,
            "orientation_error_deg": 0.5,
            "oscillations": 3,
            "update_us": 50.0,
        },
        {
            "controller": "b",
            "maneuver": "m",
            "completed": False,
            "lag_s": None,
            "path_deviation_mm": 0.0,
            "orientation_error_deg": 0.0,
            "oscillations": 0,
            "update_us": 20.0,
        },
    ]
    md = mut.markdown(rows, {("a", "m"): {"progress": 1.0}, ("b", "m"): {"progress": 0.0}})
    lines = [s for s in md.splitlines() if s.startswith("| a |") or s.startswith("| b |")]
    # The stalled controller's zero deviation is not "best"; its update time is.
    assert "**2.00**" in lines[0] and "**20**" in lines[1]
    assert "**0.00**" not in lines[1]


def test_bad_names_exit_2(tmp_path, capsys):
    assert cli.main(["compare", "--out", str(tmp_path), "--controllers", "magic"]) == 2
    assert "unknown controller 'magic'" in capsys.readouterr().err
    assert cli.main(["compare", "--out", str(tmp_path), "--maneuvers", "nowhere"]) == 2
    assert "unknown maneuver 'nowhere'" in capsys.readouterr().err


@pytest.mark.parametrize("value", ["-1", "-0.001", "nan", "inf", "45", "1e9", "abc", ""])
def test_a_hostile_singular_tolerance_is_one_line_and_exit_2(value, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["compare", "--out", str(out), "--maneuvers", "basic", "--singular-tolerance-deg"]
    assert cli.main([*argv, value]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wristdrake: error: --singular-tolerance-deg ")
    assert repr(value) in err and len(err.strip().splitlines()) == 1
    assert not out.exists()  # refused before any run or output


# An ABB IRB 2400 start near its wrist singularity (joint 5 at 3 deg), the flange turned
# about the wrist centre at the rate limits: the run docs/sweeps.md measures with
# simulation.simulate ("singular_tolerance on three arms"): with eps = 2 deg it
# completes, cutting through theta5 = 0 (orientation 0.73 deg off the exact path);
# on the exact path it does not complete in the 6 s window.
ABB_NEAR_SINGULAR = """\
name: ABB near the wrist singularity
model: package://wristdrake/abb_irb2400.urdf
arm: {hand_frame: tool0}
duration: 6.0
initial_positions_deg: [0, 20, 10, 0, 3, -170]
command:
  - {start: 0.0, twist: [0, 0.5, 0, 0, 0, -0.0425]}
controller:
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
  singular_tolerance_deg: 2
"""


def test_the_scenarios_singular_tolerance_runs_ours_next_to_the_baselines_and_is_named(
    tmp_path,
):
    path = tmp_path / "abb_cut.yaml"
    path.write_text(ABB_NEAR_SINGULAR)
    out = tmp_path / "out"
    argv = ["compare", "--out", str(out), "--quiet", "--scenario", str(path)]
    assert cli.main([*argv, "--controllers", "coordinated,drake_diffik"]) == 0
    rows = {r["controller"]: r for r in json.loads((out / "compare.json").read_text())["rows"]}
    ours, diffik = rows["coordinated"], rows["drake_diffik"]
    assert ours["singular_tolerance_deg"] == 2.0 and diffik["singular_tolerance_deg"] is None
    # The promise: at most eps off the exact path in orientation; and the tube was used.
    assert 0.5 < ours["orientation_error_deg"] <= 2.0
    assert ours["completed"] and not diffik["completed"]
    md = (out / "compare.md").read_text()
    assert "| coordinated (eps 2 deg) | **yes** |" in md
    assert "| drake_diffik | no |" in md
    assert "eps = 2 deg" in md
    # --singular-tolerance-deg 0 overrides the file: the exact path, not completed in 6 s.
    scenario = mut.scen.load_scenario(path)
    rows, _, _ = mut.compare(
        controllers=("coordinated",), scenarios={"abb_cut": scenario}, singular_tolerance_deg=0
    )
    assert rows[0]["singular_tolerance_deg"] == 0.0
    assert not rows[0]["completed"] and rows[0]["orientation_error_deg"] < 0.1
    assert scenario.controller.singular_tolerance_deg == 2  # the caller's scenario kept
    md = mut.markdown(rows, {})
    assert "| coordinated | no |" in md and "eps" not in md


def test_two_members_of_one_set_file_by_path_are_two_maneuvers_named_by_member(tmp_path, capsys):
    """``--scenario FILE#NAME`` names the maneuver NAME (before: the file's stem, so two
    members of one set were refused as one maneuver given twice)."""
    dead_band = examples_index.examples_dir() / "dead_band.yaml"
    out = tmp_path / "out"
    argv = ["compare", "--out", str(out), "--quiet", "--controllers", "resolved_rate"]
    for member in ("dead_band_1e-3", "dead_band_1e-1"):
        argv += ["--scenario", f"{dead_band}#{member}"]
    assert cli.main(argv) == 0
    rows = {r["maneuver"]: r for r in json.loads((out / "compare.json").read_text())["rows"]}
    assert set(rows) == {"dead_band_1e-3", "dead_band_1e-1"}
    # Each ran its own eta: the deviation the dead band leaves, 0.07 and 8.86 mm for eta =
    # 1e-3 and 1e-1 (docs/paper.md, from paper/report.md's runs of fig. 6).
    assert rows["dead_band_1e-3"]["path_deviation_mm"] == pytest.approx(0.07, abs=0.01)
    assert rows["dead_band_1e-1"]["path_deviation_mm"] == pytest.approx(8.86, abs=0.01)
    assert "| dead_band_1e-3 |" in (out / "compare.md").read_text()
    # One member twice, by path and by its shipped name: one maneuver, refused.
    argv = ["compare", "--out", str(tmp_path / "o2"), "--quiet", "--controllers", "pinv"]
    argv += ["--scenario", f"{dead_band}#dead_band_1e-3", "--scenario", "dead_band_1e-3"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("a scenario named 'dead_band_1e-3' is given twice") and "\n" not in err
    assert not (tmp_path / "o2").exists()


class _Clock:
    """A perf_counter that moves only when told to (no wall time in the test)."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        return self.now


def test_update_us_counts_warm_updates_only(monkeypatch):
    """compare's update (us) leaves out the compiled kernel's first call (its compilation,
    5,367 us in the mean of one run before): here the kernel's first call costs 5 s and
    every other 1 us of a clock that only the kernel moves, so the mean of the timed
    updates is 1 us exactly when, and only when, the first call is outside them (with
    it, (5 s + 256 us) / 257 = 19,456 us)."""
    from wristdrake import kernel as fast
    from wristdrake.control import controller
    from wristdrake.control import resolved_rate as rr

    if not fast.AVAILABLE:
        pytest.skip("the compiled kernel is not installed (numba)")
    clock = _Clock()
    real = rr.step_into
    calls = []

    def kernel(*args):
        clock.now += 5.0 if not calls else 1e-6
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(rr, "step_into", kernel)
    monkeypatch.setattr(controller, "time", clock)
    scenario = examples_index.load_maneuver("basic")
    log, metrics, times = mut.run_pair("coordinated", scenario)
    assert len(times) == len(log.t) == 257  # every update of the run is timed ...
    assert len(calls) == 258  # ... and one more, untimed, came first
    row = mut.row_of("coordinated", "basic", metrics, times)
    assert row["update_us"] == 1.0
