"""An --out folder holds one run: a command refuses a folder holding another command's
output (one line naming the folder and the file, exit 2, nothing touched) and removes
exactly its own earlier files, the --html page it wrote last time included (recorded in
``outputs.MANIFEST``)."""

import json

import pytest

from wristdrake import outputs
from wristdrake.apps import cli
from wristdrake.apps import compare as compare_command
from wristdrake.apps import simulate as simulate_command

SHORT = "name: short\nduration: 1\ncommand: [{start: 0, twist: [0, 0, 0.3, 0, 0, 0]}]\n"


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(SHORT)
    return str(path)


def _simulate(scenario, out, *extra):
    return cli.main(["simulate", scenario, "--out", str(out), *extra])


def _compare(scenario, out):
    argv = ["compare", "--out", str(out), "--quiet", "--scenario", scenario]
    return cli.main([*argv, "--controllers", "coordinated"])


def _contents(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _refused(capsys, status, out, command, name):
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith(
        f"wristdrake: error: --out {str(out)!r} holds the output of 'wristdrake {command}' "
        f"({name!r})"
    ), err


def test_simulate_then_compare_into_one_folder_is_refused(scenario, tmp_path, capsys):
    out = tmp_path / "out"
    assert _simulate(scenario, out) == 0
    before = _contents(out)
    capsys.readouterr()
    _refused(capsys, _compare(scenario, out), out, "simulate", "log.csv")
    assert _contents(out) == before  # nothing removed, nothing added


def test_compare_then_simulate_into_one_folder_is_refused(scenario, tmp_path, capsys):
    out = tmp_path / "out"
    assert _compare(scenario, out) == 0
    before = _contents(out)
    assert set(before) == {outputs.MANIFEST, "compare.md", "compare.json"}
    capsys.readouterr()
    _refused(capsys, _simulate(scenario, out), out, "compare", "compare.md")
    assert _contents(out) == before


def test_simulate_with_html_then_without_removes_the_page(scenario, tmp_path):
    # The tester's case: basic_coordinated with --html o/run.html, then another run
    # without: the first run's page stayed beside the second run's log.csv.
    out = tmp_path / "out"
    assert _simulate(scenario, out, "--html", str(out / "run.html")) == 0
    assert (out / "run.html").is_file()
    record = json.loads((out / outputs.MANIFEST).read_text())
    assert record["command"] == "simulate" and "run.html" in record["files"]
    first_log = (out / "log.csv").read_bytes()
    assert _simulate(scenario, out, "--no-metrics") == 0
    assert sorted(p.name for p in out.iterdir()) == [outputs.MANIFEST, "log.csv"]
    assert (out / "log.csv").read_bytes() == first_log  # the same scenario, rerun
    # A page in a subfolder of --out is recorded by its relative path, and removed too.
    assert _simulate(scenario, out, "--html", str(out / "pages" / "run.html")) == 0
    assert "pages/run.html" in json.loads((out / outputs.MANIFEST).read_text())["files"]
    assert _simulate(scenario, out) == 0
    assert not (out / "pages" / "run.html").exists()
    # A page outside --out is not this folder's: kept by the next run.
    page = tmp_path / "elsewhere" / "run.html"
    assert _simulate(scenario, out, "--html", str(page)) == 0
    assert _simulate(scenario, out) == 0
    assert page.is_file()


def test_the_same_command_again_replaces_its_run_and_keeps_other_files(scenario, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")  # not a run's file: left alone
    assert _compare(scenario, out) == 0
    assert _compare(scenario, out) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        outputs.MANIFEST,
        "compare.json",
        "compare.md",
        "notes.txt",
    ]


def test_a_folder_without_the_record_is_judged_by_the_commands_file_names(
    scenario, tmp_path, capsys
):
    # A folder written before the record was kept: another command's fixed file there
    # is refused; the command's own are replaced.
    out = tmp_path / "out"
    out.mkdir()
    (out / "compare.json").write_text("{}\n")
    _refused(capsys, _simulate(scenario, out), out, "compare", "compare.json")
    (out / "compare.json").unlink()
    (out / "log.csv").write_text("old\n")
    assert _simulate(scenario, out) == 0
    assert (out / "log.csv").read_text() != "old\n"


def test_a_record_whose_files_are_gone_does_not_refuse(scenario, tmp_path):
    out = tmp_path / "out"
    assert _compare(scenario, out) == 0
    for name in compare_command.OUTPUT_FILES:
        (out / name).unlink(missing_ok=True)
    assert _simulate(scenario, out) == 0
    assert json.loads((out / outputs.MANIFEST).read_text())["command"] == "simulate"


def test_an_unreadable_record_is_refused_in_one_line(scenario, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / outputs.MANIFEST).write_text("not json")
    assert _simulate(scenario, out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot read its record of an earlier run" in err, err
    assert str(out / outputs.MANIFEST) in err


def test_the_record_names_only_files_inside_the_folder(tmp_path):
    # A record that names '../x' or an absolute path: those are not removed.
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep\n")
    record = {"command": "simulate", "files": ["../victim.txt", str(victim)]}
    (out / outputs.MANIFEST).write_text(json.dumps(record))
    folder = outputs.OutputFolder(out, simulate_command.SIMULATE_FILES, command="simulate")
    folder.release()
    assert victim.read_text() == "keep\n"


def test_the_commands_own_files_are_the_registered_ones():
    assert simulate_command.SIMULATE_FILES == outputs.COMMAND_FILES["simulate"]
    assert compare_command.OUTPUT_FILES == outputs.COMMAND_FILES["compare"]


def test_a_page_into_another_runs_folder_is_refused(scenario, tmp_path, capsys):
    # --html outside --out, into a folder holding a compare run (or another simulate
    # run's files, or a page that run recorded): refused before anything is removed.
    first, second = tmp_path / "first", tmp_path / "second"
    assert _compare(scenario, first) == 0
    assert _simulate(scenario, second, "--html", str(second / "page.html")) == 0
    before = _contents(first), _contents(second)
    for folder, command, name in ((first, "compare", "compare.md"), (second, "simulate", None)):
        page = folder / "run.html"
        capsys.readouterr()
        assert _simulate(scenario, tmp_path / "third", "--html", str(page)) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        prefix = (
            f"wristdrake: error: --html {str(page)!r} is in {str(folder)!r}, which holds "
            f"the output of 'wristdrake {command}' ("
        )
        assert err.startswith(prefix), err
        if name is not None:
            assert err.startswith(prefix + repr(name)), err
    # The recorded page itself is refused too: it is the other run's.
    capsys.readouterr()
    page = second / "page.html"
    assert _simulate(scenario, tmp_path / "third", "--html", str(page)) == 2
    assert "holds the output of 'wristdrake simulate' ('log.csv')" in capsys.readouterr().err
    assert (_contents(first), _contents(second)) == before
    assert not (tmp_path / "third" / "log.csv").exists()
    # A folder of pages only is no run's: the page is replaced there.
    pages = tmp_path / "pages"
    for _ in range(2):
        assert _simulate(scenario, tmp_path / "third", "--html", str(pages / "run.html")) == 0
    assert sorted(p.name for p in pages.iterdir()) == ["run.html"]
