"""One status enumeration for every controller, and log.csv's status by name."""

from pathlib import Path

import numpy as np
import pytest

from wristdrake import kernel as fast
from wristdrake.apps import compare
from wristdrake.control import baselines, status
from wristdrake.control import resolved_rate as rr
from wristdrake.control.status import Status
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _constants(module):
    return {name: getattr(module, name) for name in dir(module) if name.startswith("STATUS_")}


def test_no_status_bit_means_two_things():
    """Every STATUS_* integer of the paper controller (resolved_rate, the compiled
    kernel's copies) and of the baselines is one bit, is the Status member of its
    name, and no two names share a bit (before: baselines.STATUS_DAMPED was 64, which
    resolved_rate.STATUS_AT_LIMIT also is)."""
    seen = {}
    for module in (rr, fast, baselines):
        for name, value in _constants(module).items():
            if name == "STATUS_NAMES":
                assert value == status.STATUS_NAMES
                continue
            member = Status[name.removeprefix("STATUS_")]
            assert value == int(member) and value & (value - 1) == 0, name
            assert seen.setdefault(value, member) is member, (name, value)
    assert len(status.STATUS_NAMES) == len(Status) == len({int(s) for s in Status})
    assert baselines.STATUS_DAMPED != rr.STATUS_AT_LIMIT


def test_status_names_decodes_every_bit_and_refuses_unknown_ones():
    assert status.status_names(rr.STATUS_ARM_DAMPED | rr.STATUS_SETTLING) == ("arm_damped|settling")
    assert status.status_names(baselines.STATUS_DAMPED) == "damped"
    assert status.status_names(rr.STATUS_AT_LIMIT) == "at_limit"
    assert status.status_names(0) == ""
    everything = sum(int(s) for s in Status)
    assert status.status_names(everything).split("|") == [s.name.lower() for s in Status]
    for bad in (2 * max(int(s) for s in Status), -1):  # the first bit no member names
        with pytest.raises(ValueError, match=f"status {bad} has bits"):
            status.status_names(bad)


def _names_column(log, path):
    log.write_csv(path)
    lines = path.read_text().splitlines()
    column = lines[0].split(",").index("status_names")
    return [line.split(",")[column] for line in lines[1:]]


def test_log_csv_names_the_status_of_the_paper_controller_and_of_a_baseline(tmp_path):
    """log.csv's status_names column is the status column by name: fig. 9's run stops
    joint 4 at its limit ('at_limit'); the truncated pseudo-inverse at the exact wrist
    singularity truncates a singular value ('damped', the bit that meant 'at_limit' too
    before)."""
    s = scen.load_scenario(EXAMPLES / "theta4_limit_coordinated.yaml")
    log = simulation.simulate(s)
    names = _names_column(log, tmp_path / "ours.csv")
    assert names == [status.status_names(b) for b in log.status.astype(int)]
    assert any("at_limit" in n.split("|") for n in names)
    back = simulation.read_csv(tmp_path / "ours.csv")
    np.testing.assert_array_equal(back["status"], log.status.astype(int))

    scenario = examples_index.load_maneuver("basic")
    scenario.duration = 1.0
    log, _, _ = compare.run_pair("pinv", scenario)
    names = _names_column(log, tmp_path / "pinv.csv")
    assert any("damped" in n.split("|") for n in names)
    assert not any("at_limit" in n.split("|") for n in names)


def test_one_mode_and_one_fault_enumeration_with_the_logged_values():
    """Mode and Fault are the one enumeration of each concept: the paper controller's
    MODE_*/FAULT_* integers (resolved_rate, the compiled kernel) are their members'
    values, and the recorded logs (tests/data/runlog_recorded.json, written before the
    enumerations existed) hold only values they name, so old logs keep decoding."""
    import json

    from wristdrake.control.status import FAULT_NAMES, MODE_NAMES, Fault, Mode

    for name, value in vars(rr).items():
        if name.startswith("MODE_") and name != "MODE_NAMES":
            assert value == int(Mode[name.removeprefix("MODE_")]) and type(value) is int, name
        if name.startswith("FAULT_") and name != "FAULT_NAMES":
            assert value == int(Fault[name.removeprefix("FAULT_")]) and type(value) is int, name
    assert (int(Mode.RESOLVED_RATE), int(Mode.COORDINATED)) == (0, 1)
    assert [int(f) for f in Fault] == [0, 1, 2, 3, 4]
    assert rr.MODE_NAMES is MODE_NAMES and rr.FAULT_NAMES is FAULT_NAMES
    assert MODE_NAMES == {0: "resolved_rate", 1: "coordinated"}
    assert set(FAULT_NAMES) == {int(f) for f in Fault}
    recorded = json.loads((Path(__file__).parents[1] / "data" / "runlog_recorded.json").read_text())
    for key, run in recorded.items():
        assert {int(m) for m in np.ravel(run["mode"])} <= set(MODE_NAMES), key
        assert {int(f) for f in np.ravel(run["fault"])} <= set(FAULT_NAMES), key


def test_a_baseline_reports_mode_and_fault_in_the_one_enumeration():
    """A baseline's fault for a NaN twist is the paper controller's code, its mode 0."""
    from wristdrake.control.status import Fault, Mode

    base = baselines.DlsController.__new__(baselines.DlsController)  # compute needs no state
    rates, mode, _, st, fault, _ = base.compute(None, [np.nan, 0, 0, 0, 0, 0], np.zeros(6), None)
    assert (mode, fault, st) == (Mode.RESOLVED_RATE, Fault.TWIST_NOT_FINITE, 0)
    assert not np.any(rates)
