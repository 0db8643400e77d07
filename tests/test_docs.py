"""The documentation stays true: links reach their targets, examples run, the format loads.

Every relative link of README.md and of the markdown pages under docs/ (including the
pages the commands write there) must point at an existing file, and a ``#anchor`` into a
markdown file at one of its headings (GitHub's heading ids). Every ```python block of
docs/*.md runs from an empty folder, as README's do in tests/test_readme_examples.py.
README's scenario block is a scenario that loads.
"""

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from test_readme_examples import (
    _NUMBER,
    check_prints,
    expected_prints,
    python_blocks,
    run_block_from_an_empty_folder,
    run_in,
)

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
# Pages another change adds: a link to one of them is checked once the page exists.
PENDING_PAGES = {DOCS / "sweeps.md"}

_FENCE = re.compile(r"^```.*?^```", flags=re.S | re.M)
_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
# A ```bash block of one `wristdrake simulate` line, then "prints `FIRST LINE`".
_QUOTED_RUN = r"^```bash\n(wristdrake simulate [^\n]+)\n```\s*\nprints `([^`]+)`"


def pages():
    """README.md and every markdown page under docs/, sorted."""
    return [README, *sorted(DOCS.rglob("*.md"))]


def heading_ids(text):
    """The ids GitHub gives the headings of a markdown ``text`` (outside code blocks)."""
    ids, seen = set(), {}
    for line in _FENCE.sub("", text).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        ids.add(slug if n == 0 else f"{slug}-{n}")
    return ids


def relative_links(text):
    """The link targets of a markdown ``text`` that are not URLs (outside code blocks)."""
    return [
        t for t in _LINK.findall(_FENCE.sub("", text)) if not re.match(r"^[a-z][a-z0-9+.-]*:", t)
    ]


def broken_links(page, pending=frozenset()):
    """``[(target, reason)]`` for each relative link of ``page`` that reaches nothing."""
    text = page.read_text()
    broken = []
    for target in relative_links(text):
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if file in pending and not file.exists():
            continue
        if not file.exists():
            broken.append((target, "no such file"))
        elif anchor and file.suffix == ".md" and anchor not in heading_ids(file.read_text()):
            broken.append((target, f"no heading #{anchor} in {file.name}"))
    return broken


def test_heading_ids_are_githubs():
    # GitHub's ids: lower case, punctuation dropped (not - or _), spaces to hyphens,
    # a repeated heading numbered; a '#' line in a code block is not a heading.
    text = (
        "# How it compares\n## Driving the arm by hand (teleop)\n"
        "## Joint-angle limits: `limit_aware`\n## Soak\n## Soak\n"
        "```bash\n# set up and run\n```\n"
    )
    assert heading_ids(text) == {
        "how-it-compares",
        "driving-the-arm-by-hand-teleop",
        "joint-angle-limits-limit_aware",
        "soak",
        "soak-1",
    }


def test_broken_links_finds_a_missing_file_and_a_missing_heading(tmp_path):
    (tmp_path / "other.md").write_text("# Present\n")
    page = tmp_path / "page.md"
    page.write_text(
        "[a](other.md#present) [b](other.md#absent) [c](missing.md) "
        "![d](missing.png) [e](#here) [f](#nowhere) [g](https://x.org/y)\n"
        "[h](pending.md)\n```\n[i](in_code.md)\n```\n# Here\n"
    )
    assert broken_links(page, pending={tmp_path / "pending.md"}) == [
        ("other.md#absent", "no heading #absent in other.md"),
        ("missing.md", "no such file"),
        ("missing.png", "no such file"),
        ("#nowhere", "no heading #nowhere in page.md"),
    ]


@pytest.mark.parametrize("page", pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_reaches_its_target(page):
    assert broken_links(page, pending=PENDING_PAGES) == []


def test_pending_pages_are_only_skipped_while_missing():
    missing = sorted(str(p.relative_to(ROOT)) for p in PENDING_PAGES if not p.exists())
    if missing:
        pytest.skip(f"not written yet, links to it unchecked: {', '.join(missing)}")


def test_readme_stays_short():
    # The README is what a newcomer needs; the rest lives in docs/.
    assert len(README.read_text().splitlines()) <= 250


def docs_python_blocks():
    """``[(page name, index, source)]`` of every ```python block of docs/*.md (docs/api.md's
    run with README's, in tests/test_readme_examples.py)."""
    return [
        (p.name, i, b)
        for p in sorted(DOCS.glob("*.md"))
        if p.name != "api.md"
        for i, b in enumerate(python_blocks(p.read_text()))
    ]


def test_docs_have_python_examples():
    # docs/arms.md carries one (the ABB's OPW lengths); the test below runs them all.
    assert any(name == "arms.md" for name, _, _ in docs_python_blocks())


@pytest.mark.parametrize(
    "name,index,block",
    docs_python_blocks(),
    ids=lambda x: x if isinstance(x, str) and x.endswith(".md") else None,
)
def test_docs_python_block_runs_from_an_empty_folder(name, index, block, tmp_path):
    assert expected_prints(block), f"{name} block {index} prints nothing to check"
    run_block_from_an_empty_folder(block, tmp_path)


def _first_yaml_block(text, heading):
    section = text.split(heading, 1)[1]
    return re.search(r"^```yaml\n(.*?)^```", section, flags=re.S | re.M).group(1)


def readme_scenario_block():
    """The ```yaml block of docs/cli.md's Scenario files section (every field; the
    README's Scenarios section shows a short one, checked below)."""
    return _first_yaml_block((DOCS / "cli.md").read_text(), "## Scenario files")


def test_readme_short_scenario_loads_as_the_default(tmp_path):
    """The README's short block is the default scenario (every field it writes but the
    free-text name is the default's), so the sentence before it stays true."""
    from wristdrake.scenarios import scenario

    path = tmp_path / "short.yaml"
    path.write_text(_first_yaml_block(README.read_text(), "## Scenarios"))
    s = scenario.load_scenario(path)
    d = scenario.Scenario()
    assert (s.duration, s.command, s.controller) == (d.duration, d.command, d.controller)
    assert s.name == "basic maneuver, coordinated"  # free text (the default is none)


def test_readme_scenario_block_loads_and_its_gains_are_the_defaults(tmp_path):
    from wristdrake.scenarios import scenario
    from wristdrake.station import station

    path = tmp_path / "every_field.yaml"
    path.write_text(readme_scenario_block())
    s = scenario.load_scenario(path)
    # Every block of the format is there and was read, not defaulted.
    assert s.position_limits_deg == {4: [-135.0, 135.0]}
    assert s.arm.hand_frame == "link6" and s.plant.feedback == "desired"
    # The arm block names the paper's arm as the defaults find it: the same tip at q = 0
    # (the model's probe_tip frame, 188 mm along Z6 from the wrist centre at
    # (0, 0.152, 1.524) m).
    for sc in (s, scenario.Scenario()):
        st = station.make_station(sc)
        tip = st.diagram.GetOutputPort("tip_position").Eval(st.diagram.CreateDefaultContext())
        np.testing.assert_allclose(tip, [0.0, 0.152, 1.712], atol=1e-9)
    # The gains shown are the defaults at q = 0 (kp = I w^2, kd = 2 zeta w I on the mass
    # matrix diagonal, station.SERVO_FREQUENCY), to the integers written.
    shown_kp, shown_kd = np.array(s.plant.kp), np.array(s.plant.kd)
    s.plant.kp = s.plant.kd = None
    s.plant.type = "dynamic"
    dynamic = station.make_station(s)
    np.testing.assert_allclose(dynamic.kp, shown_kp, atol=0.5)
    np.testing.assert_allclose(dynamic.kd, shown_kd, atol=0.5)


def quoted_runs():
    """``[(page, command, quoted)]``: each ```bash block holding one ``wristdrake simulate``
    line followed by ``prints `...` `` in the text, and the quoted first line."""
    found = []
    for page in pages():
        for cmd, quoted in re.findall(_QUOTED_RUN, page.read_text(), flags=re.M):
            found.append((page.name, cmd, " ".join(quoted.split())))
    return found


def test_the_quoted_runs_are_found():
    # README's and docs/arms.md's worked example of an industrial arm.
    assert {name for name, _, _ in quoted_runs()} >= {"README.md", "arms.md"}


@pytest.mark.parametrize(
    "name,command,quoted",
    quoted_runs(),
    ids=lambda x: x if isinstance(x, str) and x.endswith(".md") else None,
)
def test_a_quoted_run_prints_what_the_page_says(name, command, quoted, tmp_path):
    # The line the page quotes is the command's own first line (the numbers are the
    # run's analysis: steps, path deviation, lag, completed).
    args = command.split()[1:]
    result = run_in(tmp_path, sys.executable, ["-m", "wristdrake", *args])
    assert result.returncode == 0, result.stderr
    # The numbers within one unit of their last digit written (check_prints), the rest
    # of the text exactly.
    first = result.stdout.splitlines()[0]
    words = len(quoted.split())
    prefix = " ".join(first.split()[:words])
    assert _NUMBER.sub("#", prefix).startswith(_NUMBER.sub("#", quoted)), (quoted, first)
    check_prints([quoted], prefix)


def test_readme_quick_start_prints_what_the_readme_says(tmp_path):
    # The quick start's first command (run here without the set-up): the README quotes the
    # start of the one line it prints.
    quoted = re.search(r"The first prints `([^`]+)`", README.read_text()).group(1)
    quoted = " ".join(quoted.split()).removesuffix(" ...").removesuffix(";")
    result = run_in(
        tmp_path,
        sys.executable,
        ["-m", "wristdrake", "simulate", "basic_coordinated", "--out", "out/basic"],
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(quoted), (quoted, result.stdout)
    assert (tmp_path / "out" / "basic" / "metrics.json").is_file()


@pytest.mark.parametrize(
    "arm,folder,maneuvers",
    [
        ("paper", "paper", "basic,theta4_limit"),
        ("abb_irb2400", "abb_irb2400", "singular_tilt"),
    ],
)
def test_the_compare_tables_in_docs_are_the_commands_output(arm, folder, maneuvers, tmp_path):
    # docs/compare/FOLDER was written by `wristdrake compare [--arm ARM] --out
    # docs/compare/FOLDER`; a fresh run of some of its maneuvers gives the same rows
    # (every figure but the wall-clock update time), so the pages show what the command
    # measures today.
    import json

    result = run_in(
        tmp_path,
        sys.executable,
        [
            "-m",
            "wristdrake.apps.cli",
            "compare",
            "--arm",
            arm,
            "--out",
            "fresh",
            "--maneuvers",
            maneuvers,
            "--quiet",
        ],
    )
    assert result.returncode == 0, result.stderr

    def rows(path):
        return {
            (r["controller"], r["maneuver"]): {k: v for k, v in r.items() if k != "update_us"}
            for r in json.loads(path.read_text())["rows"]
        }

    fresh = rows(tmp_path / "fresh" / "compare.json")
    shipped = rows(DOCS / "compare" / folder / "compare.json")
    assert fresh
    for key, row in fresh.items():
        if key[0] in ("coordinated", "resolved_rate"):
            # Our kinematics do not depend on drake's numerics; the figures are rounded
            # (compare.row_of), so on another CPU one may move by one unit of its last
            # digit, no more (a last bit on a rounding edge).
            for field, unit in (
                ("lag_s", 1e-4),
                ("path_deviation_mm", 1e-3),
                ("orientation_error_deg", 1e-3),
            ):
                if shipped[key][field] is None:
                    assert row[field] is None, (key, field)
                    continue
                want = shipped[key][field]
                assert row[field] == pytest.approx(want, abs=unit * (1 + 1e-9)), (key, field)
            for field in ("completed", "oscillations"):
                assert shipped[key][field] == row[field], (key, field)
        else:
            # The baselines use Drake's Jacobian and QP: where they leave the path, a
            # last-bit difference between drake versions (1.51.1 and 1.58.0) grows to a
            # few percent of the deviation (docs/compare.md); whether they complete and
            # how often they reverse does not change.
            for field in ("completed", "oscillations"):
                assert shipped[key][field] == row[field], (key, field)


def test_the_paper_report_in_docs_is_the_commands_output():
    # docs/paper was written by `wristdrake reproduce --out docs/paper`; the metrics of a
    # fresh run of the basic maneuver with both methods (paper figs. 4, 5 and 7) are the
    # ones its summary.json holds, to 1e-12 (JSON keeps every digit of a float).
    import json

    from wristdrake.apps import reproduce

    shipped = json.loads((DOCS / "paper" / "summary.json").read_text())["runs"]
    names = {"basic_resolved_rate", "basic_coordinated"}
    for name, (_, metrics) in reproduce.run_maneuvers(names=names).items():
        fresh = json.loads(json.dumps(metrics.to_dict()))
        assert fresh.keys() == shipped[name].keys()
        for key, value in fresh.items():
            if isinstance(value, float):
                assert value == pytest.approx(shipped[name][key], rel=1e-12, abs=1e-15), key
            else:
                assert value == shipped[name][key], key
