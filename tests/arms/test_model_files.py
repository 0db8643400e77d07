"""Models as robot makers publish them: packages, package:// URLs, xacro, meshes.

The fixture ``tests/data/support`` is a small support package of our own, laid out as
ROS-Industrial lays out theirs: ``wd6_support`` (package.xml, ``urdf/wd6.xacro``, STL and
DAE meshes made by ``make_meshes.py``) whose top-level xacro includes the arm's macro from
another package, ``wd_macros``, through ``$(find wd_macros)``; the macro includes
``package://wd_macros/urdf/materials.xacro`` and names its meshes by ``package://`` URLs.
Its joint origins (``wd_macros/urdf/wd6_macro.xacro``) put tool0 at q = 0 at
x = 0.05 + 0.1 + 0.18 + 0.06 + tool_length, z = 0.3 + 0.25 + 0.03 (m) in the base.
"""

import dataclasses
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from wristdrake.apps import cli
from wristdrake.arms import model as arm
from wristdrake.arms import model_files as mut
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import runner as simulation
from wristdrake.station import station
from wristdrake.sweeps import engine as sweep

SUPPORT = Path(__file__).parents[1] / "data" / "support"
XACRO = SUPPORT / "wd6_support" / "urdf" / "wd6.xacro"
SCENARIO = """\
model: {model}
{packages}arm: {{hand_frame: tool0}}
duration: 0.1
initial_positions_deg: [0, 10, 10, 0, 30, 0]
command:
  - start: 0
    twist: [0.3, 0, 0, 0, 0, 0]
"""
TOOL0_AT_ZERO = (0.05 + 0.1 + 0.18 + 0.06, 0.0, 0.3 + 0.25 + 0.03)  # m, with tool_length 0


@pytest.fixture(autouse=True)
def _clean(tmp_path, monkeypatch):
    """Converted meshes into a fresh cache, no ROS_PACKAGE_PATH, every note said anew."""
    monkeypatch.setenv("WRISTDRAKE_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.setattr(mut, "_SAID", set())


def _scenario_file(folder, *, model=None, packages="packages: [{support}]\n", extra=""):
    folder.mkdir(parents=True, exist_ok=True)
    text = SCENARIO.format(
        model=model or XACRO, packages=packages.format(support=SUPPORT) if packages else ""
    )
    path = folder / "scenario.yaml"
    path.write_text(text + extra)
    return path


def _tool0(model=XACRO, **kwargs):
    plant, handles = arm.make_arm_plant(
        url=str(model), spec=arm.ArmSpec(hand_frame="tool0"), **kwargs
    )
    return arm.PlantKinematics(plant, handles).hand_pose(np.zeros(6)).translation()


def _simulate(capsys, *argv):
    status = cli.main(["simulate", *map(str, argv)])
    out, err = capsys.readouterr()
    return status, out, [line for line in err.splitlines() if line.strip()]


# ------------------------------------------------------------------------ packages


def test_xacro_with_find_of_another_package_loads_through_the_scenarios_packages(tmp_path):
    # packages: relative to the scenario's folder, as the docs promise.
    folder = tmp_path / "runs"
    rel = Path("..") / Path(shutil.copytree(SUPPORT, tmp_path / "pkgs")).name
    model = tmp_path / "pkgs" / "wd6_support" / "urdf" / "wd6.xacro"
    path = _scenario_file(folder, model=model, packages=f"packages: [{rel}]\n")
    s = scen.load_scenario(path)
    assert s.packages == [str((tmp_path / "pkgs").resolve())]
    setup = station.resolve_arm(s)
    assert setup.joint_names == tuple(f"joint_{i}" for i in range(1, 7))
    # The fit of the expanded file: the fixture's joint origins (m).
    lengths = setup.kinematics.lengths
    np.testing.assert_allclose(
        [lengths.a1, abs(lengths.a2), lengths.b, lengths.c1, lengths.c2, lengths.c3],
        [0.05, 0.03, 0.0, 0.3, 0.25, 0.28],
        atol=1e-12,
    )


def test_ros_package_path_is_honoured(monkeypatch):
    with pytest.raises(ValueError, match=r"\$\(find wd_macros\) refers to unknown package"):
        mut.load_model(XACRO)
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"/nonexistent:{SUPPORT}")
    model = mut.load_model(XACRO)
    assert model.packages.sources["wd_macros"] == "ROS_PACKAGE_PATH"
    # Drake's kinematics of the expanded file: tool0 at the fixture's numbers.
    np.testing.assert_allclose(_tool0(), np.add(TOOL0_AT_ZERO, (0.1, 0, 0)), atol=1e-12)


def test_how_folders_are_searched(tmp_path, monkeypatch):
    # Hidden folders are skipped (as Drake's PopulateFromFolder skips them).
    hidden = tmp_path / "a" / ".hidden"
    shutil.copytree(SUPPORT / "wd_macros", hidden / "wd_macros")
    assert mut.find_packages(tmp_path / "a") == []
    # ROS_PACKAGE_PATH: its first entry wins a name found twice, a CATKIN_IGNORE'd folder is
    # not searched, and the folders given explicitly win over it.
    first, second, ignored = tmp_path / "r1", tmp_path / "r2", tmp_path / "r3"
    for root in (first, second, ignored):
        shutil.copytree(SUPPORT / "wd_macros", root / "wd_macros")
    shutil.copytree(SUPPORT / "wd6_support", ignored / "wd6_support")
    (ignored / "CATKIN_IGNORE").write_text("")
    env = {"ROS_PACKAGE_PATH": f"{first}:{second}:{ignored}"}
    packages = mut.make_packages(environ=env)
    assert packages.folders["wd_macros"] == (first / "wd_macros").resolve()
    assert "wd6_support" not in packages.folders
    packages = mut.make_packages([SUPPORT], environ=env)
    assert packages.folders["wd_macros"] == (SUPPORT / "wd_macros").resolve()


def test_the_models_own_package_is_always_known(tmp_path):
    # A URDF inside its package names its meshes package://wd6_support/...: no packages
    # needed (the nearest package.xml above the file).
    copy = Path(shutil.copytree(SUPPORT / "wd6_support", tmp_path / "wd6_support"))
    urdf = copy / "urdf" / "wd6.urdf"
    urdf.write_text(mut.load_model(XACRO, packages=[SUPPORT]).urdf)
    model = mut.load_model(urdf)
    assert model.packages.folders["wd6_support"] == copy.resolve()
    assert all(str(f).startswith(str(copy.resolve())) for f in model.files)


def test_package_url_as_the_model():
    model = mut.load_model("package://wd6_support/urdf/wd6.xacro", packages=[SUPPORT])
    assert model.path == XACRO.resolve() and model.kind == "xacro"
    np.testing.assert_allclose(
        _tool0("package://wd6_support/urdf/wd6.xacro", packages=[SUPPORT]),
        np.add(TOOL0_AT_ZERO, (0.1, 0, 0)),
        atol=1e-12,
    )


def test_package_path_option_and_model_urdf_reproduce_the_run(tmp_path, capsys):
    path = _scenario_file(tmp_path / "a", packages="")
    status, out, err = _simulate(capsys, path, "--out", tmp_path / "out", "--package-path", SUPPORT)
    assert status == 0, err
    assert "model.urdf" in out
    urdf = (tmp_path / "out" / "model.urdf").read_text()
    assert "xacro:" not in urdf and "package://wd6_support/meshes/visual/link_1.stl" in urdf
    # The written URDF, run again (its meshes through --package-path), makes the same log.
    again = _scenario_file(tmp_path / "b", model=tmp_path / "out" / "model.urdf", packages="")
    status, _, err = _simulate(capsys, again, "--out", tmp_path / "out2", "--package-path", SUPPORT)
    assert status == 0, err
    a = simulation.read_csv(tmp_path / "out" / "log.csv")
    b = simulation.read_csv(tmp_path / "out2" / "log.csv")
    assert a.keys() == b.keys()
    for column in a:
        np.testing.assert_allclose(a[column], b[column], rtol=0, atol=1e-12, err_msg=column)
    # A run of an SDFormat model leaves no model.urdf (and removes an earlier one).
    sdf = _scenario_file(tmp_path / "c", model="package://wristdrake/arm.sdf", packages="")
    sdf.write_text(sdf.read_text().replace("arm: {hand_frame: tool0}\n", ""))
    assert _simulate(capsys, sdf, "--out", tmp_path / "out")[0] == 0
    assert not (tmp_path / "out" / "model.urdf").exists()


# --------------------------------------------------------------------------- xacro


def test_model_args_pass_xacro_arguments():
    # tool_length moves tool0 along X6 (the fixture's fixed joint): Drake's kinematics.
    for length in (0.0, 0.25):
        np.testing.assert_allclose(
            _tool0(packages=[SUPPORT], model_args={"tool_length": length}),
            np.add(TOOL0_AT_ZERO, (length, 0, 0)),
            atol=1e-12,
        )
    model = mut.load_model(XACRO, packages=[SUPPORT], model_args={"prefix": "left_"})
    assert '<joint name="left_joint_1"' in model.urdf


def test_model_args_from_a_scenario(tmp_path):
    path = _scenario_file(tmp_path, extra="model_args: {tool_length: 0.2, prefix: r_}\n")
    s = scen.load_scenario(path)
    assert s.model_args == {"tool_length": "0.2", "prefix": "r_"}
    # YAML's booleans as xacro reads them (lower case), numbers as written.
    flags = scen.load_scenario(text="model_args: {a: true, b: false, c: 1e-3, d: 3}\n")
    assert flags.model_args == {"a": "true", "b": "false", "c": "0.001", "d": "3"}
    s = dataclasses.replace(s, arm=scen.ArmScenario(hand_frame="r_tool0"))
    assert station.resolve_arm(s).joint_names[0] == "r_joint_1"


# -------------------------------------------------------------------------- meshes


def _vertices(text, word):
    rows = [line.split()[1:4] for line in text.splitlines() if line.split()[:1] == [word]]
    return {tuple(round(float(x), 9) for x in r) for r in rows}


def test_collision_stl_left_out_with_one_note_and_visuals_converted(tmp_path, capsys):
    path = _scenario_file(tmp_path)
    status, _, err = _simulate(capsys, path, "--out", tmp_path / "out")
    assert status == 0
    notes = [line for line in err if line.startswith("wristdrake: note:")]
    assert len(notes) == 1 and len(err) == 1, err
    assert "left out 7 collision meshes" in notes[0] and ".stl" in notes[0]
    # Said once per process: a second run prints nothing more.
    assert _simulate(capsys, path, "--out", tmp_path / "out")[2] == []
    # The illustration geometry Drake registered: the DAE as published, the six STL
    # visuals converted to OBJ files (formats Meshcat shows) with the STL's vertices.
    from pydrake.geometry import Role

    st = station.make_station(scen.load_scenario(path))
    inspector = st.scene_graph.model_inspector()
    files = [
        Path(inspector.GetShape(g).source().path())
        for g in inspector.GetAllGeometryIds(Role.kIllustration)
    ]
    assert sorted(f.suffix for f in files) == [".dae"] + [".obj"] * 6
    assert inspector.GetAllGeometryIds(Role.kProximity) == []
    for f in files:
        if f.suffix == ".obj":
            assert f.parent == tmp_path / "cache" / "meshes"
    stl = (SUPPORT / "wd6_support" / "meshes" / "visual" / "link_4.stl").read_text()
    converted = {frozenset(_vertices(f.read_text(), "v")) for f in files if f.suffix == ".obj"}
    assert frozenset(_vertices(stl, "vertex")) in converted


def test_link_meshes_are_the_published_files():
    meshes = mut.link_meshes(mut.load_model(XACRO, packages=[SUPPORT]))
    collision = {m.link: m.path for m in meshes if m.role == "collision"}
    assert collision["link_3"] == (SUPPORT / "wd6_support/meshes/collision/link_3.stl").resolve()
    assert len(collision) == 7 and len(meshes) == 14
    assert {m.scale for m in meshes} == {(1.0, 1.0, 1.0)}


def test_without_the_meshes_extra_stl_visuals_are_left_out_naming_it(monkeypatch):
    monkeypatch.setattr(mut, "have_trimesh", lambda: False)
    model = mut.load_model(XACRO, packages=[SUPPORT])
    (note,) = model.notes
    assert "6 visual meshes Meshcat cannot show (.stl; pip install 'wristdrake[meshes]'" in note
    assert "7 collision meshes" in note
    assert model.text.count("<visual>") == 1  # base_link's DAE


def _urdf_with_mesh(folder, visual, collision="box"):
    geometry = {
        "box": '<box size="0.1 0.1 0.1"/>',
    }
    collision_xml = geometry.get(collision, f'<mesh filename="{collision}"/>')
    text = (arm.models_dir() / "abb_irb2400.urdf").read_text()
    text = text.replace(
        "<visual>",
        f'<visual><geometry><mesh filename="{visual}"/></geometry></visual>'
        f"<collision><geometry>{collision_xml}</geometry></collision><visual>",
        1,
    )
    path = folder / "arm.urdf"
    path.write_text(text)
    return path


def test_missing_mesh_files_are_left_out_with_a_note(tmp_path, capsys):
    path = _urdf_with_mesh(tmp_path, "meshes/nope.stl", collision="file:///nonexistent/c.obj")
    plant, handles = arm.make_arm_plant(url=str(path), spec=arm.ArmSpec(hand_frame="tool0"))
    assert len(handles.joints) == 6
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "2 meshes whose file does not exist" in err[0], err
    assert "meshes/nope.stl" in err[0]
    # The file put in place: loaded again (not the model kept from before), nothing left out.
    (tmp_path / "meshes").mkdir()
    shutil.copy(
        SUPPORT / "wd6_support" / "meshes" / "visual" / "link_1.stl",
        tmp_path / "meshes" / "nope.stl",
    )
    (note,) = mut.load_model(path).notes
    assert "left out 1 mesh whose file does not exist" in note and "nope.stl" not in note
    assert note.endswith("collision file:///nonexistent/c.obj")


def test_meshes_of_an_unknown_package_are_left_out_naming_it(tmp_path):
    path = _urdf_with_mesh(tmp_path, "package://nopkg/meshes/a.stl")
    (note,) = mut.load_model(path).notes
    assert "1 mesh of unknown packages ('package://nopkg/meshes/a.stl' refers to unknown " in note
    assert "package 'nopkg'" in note


def test_a_collision_obj_drake_cannot_make_a_hull_of_is_left_out(tmp_path, capsys):
    (tmp_path / "bad.obj").write_text("garbage\n")
    good = tmp_path / "good.obj"
    good.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    path = _urdf_with_mesh(tmp_path, str(good), collision="bad.obj")
    plant, handles = arm.make_arm_plant(url=str(path), spec=arm.ArmSpec(hand_frame="tool0"))
    (line,) = capsys.readouterr().err.splitlines()
    assert "1 collision mesh Drake cannot make a convex hull of (base_link bad.obj:" in line
    # The good OBJ, as a collision mesh, is kept.
    path = _urdf_with_mesh(tmp_path, str(good), collision=str(good))
    assert mut.load_model(path).notes == ()


def test_a_dae_visual_in_millimetres_is_scaled_by_its_unit(tmp_path):
    # Meshcat draws a DAE's vertices as written; ROS's viewers apply <unit meter>. The
    # fixture's base_link box (0.3 m tall) written in mm with meter="0.001":
    dae = (SUPPORT / "wd6_support" / "meshes" / "visual" / "base_link.dae").read_text()
    numbers = re.search(r"(<float_array[^>]*>)([^<]*)<", dae)
    in_mm = " ".join(f"{1000 * float(x):g}" for x in numbers.group(2).split())
    mm = dae.replace(numbers.group(2), in_mm).replace('meter="1"', 'meter="0.001"')
    (tmp_path / "mm.dae").write_text(mm)
    path = _urdf_with_mesh(tmp_path, "mm.dae")
    text = mut.load_model(path).text
    assert re.search(r'<mesh filename="file://[^"]*/mm\.dae" scale="0\.001 0\.001 0\.001"/>', text)


@pytest.mark.parametrize("unit", ["abc", "0", "-0.001", "nan", "inf"])
def test_a_dae_visual_with_a_unit_that_is_no_length_is_drawn_as_written_and_said(tmp_path, unit):
    """<unit meter="abc"> (or zero, negative, NaN, infinite): no scale can be taken from
    it; the mesh is drawn as written and the note says so, naming the link and the text
    (before: silently unscaled, the user not told why a visual is a thousand times off)."""
    dae = (SUPPORT / "wd6_support" / "meshes" / "visual" / "base_link.dae").read_text()
    (tmp_path / "u.dae").write_text(dae.replace('meter="1"', f'meter="{unit}"'))
    path = _urdf_with_mesh(tmp_path, "u.dae")
    model = mut.load_model(path)
    assert re.search(r'<mesh filename="file://[^"]*/u\.dae"/>', model.text)  # no scale
    (note,) = model.notes
    assert note.startswith("model arm.urdf: shown as written (no scale): 1 DAE visual whose")
    assert f"is not a positive number (base_link u.dae: {unit!r})" in note, note


def test_cache_folder(monkeypatch, tmp_path):
    monkeypatch.delenv("WRISTDRAKE_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert mut.cache_dir() == tmp_path / "xdg" / "wristdrake"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert mut.cache_dir() == tmp_path / "home" / ".cache" / "wristdrake"


def _sdf_with_stl_collision(folder):
    stl = SUPPORT / "wd6_support" / "meshes" / "collision" / "link_1.stl"
    text = (arm.models_dir() / "arm.sdf").read_text()
    link = text.index("<link name=", text.index("<link name=") + 1)
    end = text.index(">", link) + 1
    collision = (
        f"<collision name='c'><geometry><mesh><uri>{stl}</uri></mesh></geometry></collision>"
    )
    (folder / "arm.sdf").write_text(text[:end] + collision + text[end:])
    return folder / "arm.sdf"


def test_an_sdformat_models_stl_collision_is_left_out_too(tmp_path, capsys):
    path = _sdf_with_stl_collision(tmp_path)
    st = station.make_station(scen.load_scenario(text=f"model: {path}\n"))
    assert len(st.arm.joints) == 6
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("wristdrake: note: model arm.sdf: left out 1 collision mesh Drake")


def test_geometry_drake_refuses_is_named_as_geometry_not_as_a_parse_error(tmp_path):
    # A model included by an SDFormat file is parsed by Drake itself: what its geometry
    # lacks is named as geometry.
    (tmp_path / "inner").mkdir()
    inner = _sdf_with_stl_collision(tmp_path / "inner")
    (tmp_path / "outer.sdf").write_text(
        f'<?xml version="1.0"?><sdf version="1.9"><world name="w"><include><uri>{inner.as_uri()}'
        "</uri></include></world></sdf>"
    )
    with pytest.raises(ValueError) as e:
        station.make_station(scen.load_scenario(text=f"model: {tmp_path / 'outer.sdf'}\n"))
    assert "could not be parsed" not in str(e.value)
    assert "Drake cannot use its geometry" in str(e.value) and ".stl" in str(e.value)


# ------------------------------------------------------------------------- hostile


def _nameless(tmp_path):
    root = Path(shutil.copytree(SUPPORT, tmp_path / "nameless"))
    xml = root / "wd_macros" / "package.xml"
    xml.write_text(re.sub(r"<name>.*</name>", "", xml.read_text()))
    return root


def _twins(tmp_path):
    root = Path(shutil.copytree(SUPPORT, tmp_path / "twins"))
    shutil.copytree(root / "wd_macros", root / "copy_of_macros")
    return root


def _broken_xacro(tmp_path):
    root = Path(shutil.copytree(SUPPORT, tmp_path / "broken"))
    macro = root / "wd_macros" / "urdf" / "wd6_macro.xacro"
    macro.write_text(macro.read_text().replace("</xacro:macro>", "</xacro:macro", 1))
    return root


# (id, the scenario's packages line, its model_args line, the message's regular expression)
HOSTILE = [
    ("missing_folder", "packages: [{tmp}/nope]\n", None, r"packages\[0\]: '.*/nope' does not exist"),  # noqa: E501
    ("nameless", "packages: [{nameless}]\n", None, r"package manifest '.*wd_macros/package\.xml' has no <name>"),  # noqa: E501
    ("twins", "packages: [{twins}]\n", None, r"two packages are named 'wd_macros': '.*' \(.*\) and '.*'"),  # noqa: E501
    ("syntax", "packages: [{broken}]\n", None, r"xacro: '.*wd6_macro\.xacro' is not well-formed XML: .*line \d+"),  # noqa: E501
    ("unknown_arg", "packages: [{support}]\n", "model_args: {{tool_lenght: 0.2}}\n", r"model_args: 'tool_lenght' is not an argument of wd6\.xacro \(its arguments: .*tool_length"),  # noqa: E501
    ("args_not_mapping", "packages: [{support}]\n", "model_args: [tool_length, 0.2]\n", r"model_args must be a mapping of xacro argument names to values"),  # noqa: E501
    ("args_on_urdf", "packages: [{support}]\n", "model_args: {{a: 1}}\n", r"model_args applies to a xacro model"),  # noqa: E501
    ("unknown_package", "", None, r"\$\(find wd_macros\) refers to unknown package 'wd_macros'"),
    ("packages_not_list", "packages: {support}\n", None, r"packages must be a list of folders"),
    ("packages_empty_entry", "packages: [{support}, '']\n", None, r"packages\[1\] must be a folder name, got ''"),  # noqa: E501
    ("packages_number_entry", "packages: [3]\n", None, r"packages\[0\] must be a folder name, got 3"),  # noqa: E501
]  # fmt: skip


@pytest.mark.parametrize("case,packages,extra,message", HOSTILE, ids=[c[0] for c in HOSTILE])
def test_hostile_model_files_one_line_exit_2(tmp_path, capsys, case, packages, extra, message):
    roots = {"tmp": tmp_path, "support": SUPPORT}
    model = arm.models_dir() / "abb_irb2400.urdf" if case == "args_on_urdf" else XACRO
    for name, make in (("nameless", _nameless), ("twins", _twins), ("broken", _broken_xacro)):
        if "{" + name + "}" in packages:
            roots[name] = make(tmp_path)
            model = roots[name] / XACRO.relative_to(SUPPORT)  # the copy's own model
    path = _scenario_file(
        tmp_path / "s",
        model=model,
        packages=packages.format(**roots),
        extra=(extra or "").format(**roots),
    )
    status, _, err = _simulate(capsys, path, "--out", tmp_path / "out")
    assert status == 2
    assert len(err) == 1 and err[0].startswith("wristdrake: error: "), err
    assert re.search(message, err[0]), err[0]


# (id, joint 5's <limit> in the IRB 2400 URDF, the message's regular expression). The
# first two ended the process inside Drake (a failed assertion in its Joint: exit 1,
# nothing Python could catch); the others Drake refused after our check would have.
BAD_LIMITS = [
    ("lower_above_upper", 'lower="2.0944" upper="-2.0944" effort="100" velocity="6.2832"',
     r"joint 'joint_5' has <limit lower='2.0944' upper='-2.0944'>; lower must not be above upper"),  # noqa: E501
    ("negative_velocity", 'lower="-2.0944" upper="2.0944" effort="100" velocity="-1"',
     r"joint 'joint_5' has <limit velocity='-1'>; its velocity limit must be a finite number >= 0"),  # noqa: E501
    ("negative_effort", 'lower="-2.0944" upper="2.0944" effort="-100" velocity="6.2832"',
     r"joint 'joint_5' has <limit effort='-100'>; its effort limit must be a finite number >= 0"),  # noqa: E501
    ("nan_velocity", 'lower="-2.0944" upper="2.0944" effort="100" velocity="nan"',
     r"<limit velocity='nan'>; its velocity limit must be a finite number"),
    ("inf_effort", 'lower="-2.0944" upper="2.0944" effort="inf" velocity="6.2832"',
     r"<limit effort='inf'>; its effort limit must be a finite number"),
    ("text_upper", 'lower="-2.0944" upper="abc" effort="100" velocity="6.2832"',
     r"<limit upper='abc'>; its upper limit must be a finite number"),
    ("upper_left_out", 'lower="0.5" effort="100" velocity="6.2832"',  # URDF's upper: 0
     r"<limit lower='0.5' upper='0'>; lower must not be above upper"),
]  # fmt: skip


def _irb2400_with(folder, limit):
    text = (arm.models_dir() / "abb_irb2400.urdf").read_text()
    joint5 = '<limit lower="-2.0944" upper="2.0944" effort="100" velocity="6.2832"/>'
    assert text.count(joint5) == 1
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "bad.urdf"
    path.write_text(text.replace(joint5, f"<limit {limit}/>"))
    return path


@pytest.mark.parametrize("case,limit,message", BAD_LIMITS, ids=[c[0] for c in BAD_LIMITS])
def test_urdf_limits_drake_cannot_take_are_refused_before_it_parses(tmp_path, case, limit, message):
    path = _irb2400_with(tmp_path, limit)
    with pytest.raises(mut.ModelError, match=message) as info:
        mut.load_model(path)
    assert str(info.value).startswith(f"model {str(path)!r}: ")
    assert "\n" not in str(info.value)
    from pydrake.multibody.plant import MultibodyPlant

    with pytest.raises(ValueError, match=message):
        arm.add_arm(MultibodyPlant(0.0), url=str(path))


def test_limits_drake_takes_are_kept():
    # Zero effort (the fixture's macro writes effort="0"), equal limits of a joint off the
    # check (a continuous joint's lower and upper are not Drake's), as published.
    text = """<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <limit lower="-1" upper="1" effort="0" velocity="0"/></joint>
      <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>
        <limit lower="1" upper="-1" effort="3" velocity="2"/></joint></robot>"""
    assert mut.check_urdf_limits(text, "r.urdf") is None


def test_the_arm_command_on_a_urdf_with_lower_above_upper_is_one_line_exit_2(tmp_path):
    """In a process of its own: before, Drake's assertion ended it (exit 1)."""
    import subprocess
    import sys

    path = _irb2400_with(tmp_path, BAD_LIMITS[0][1])
    done = subprocess.run(
        [sys.executable, "-m", "wristdrake", "arm", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wristdrake: error: "), done.stderr
    assert re.search(BAD_LIMITS[0][2], lines[0]), lines[0]


def test_a_xacro_whose_expansion_has_lower_above_upper_is_refused(tmp_path):
    root = Path(shutil.copytree(SUPPORT, tmp_path / "flipped"))
    macro = root / "wd_macros" / "urdf" / "wd6_macro.xacro"
    written = 'lower="${radians(-120)}" upper="${radians(120)}"'
    assert macro.read_text().count(written) == 1
    macro.write_text(
        macro.read_text().replace(written, 'lower="${radians(120)}" upper="${radians(-120)}"')
    )
    with pytest.raises(mut.ModelError, match=r"lower must not be above upper"):
        mut.load_model(root / XACRO.relative_to(SUPPORT), packages=[root])


def test_a_link_loop_in_a_packages_folder_ends_the_search(tmp_path):
    root = Path(shutil.copytree(SUPPORT, tmp_path / "loop"))
    (root / "wd_macros" / "urdf" / "back").symlink_to(root)  # a link to an ancestor
    model = mut.load_model(root / XACRO.relative_to(SUPPORT), packages=[root])
    assert sorted(model.packages.folders) == ["wd6_support", "wd_macros", "wristdrake"]


def test_a_model_that_is_not_a_regular_file(tmp_path):
    with pytest.raises(ValueError, match=r"model '/dev/null' is not a regular file"):
        mut.load_model("/dev/null")
    with pytest.raises(ValueError, match=r"is a folder, not a model file"):
        mut.load_model(tmp_path)


def test_package_path_option_that_does_not_exist(tmp_path, capsys):
    path = _scenario_file(tmp_path, packages="")
    spec = tmp_path / "spec.yaml"
    spec.write_text("base: scenario.yaml\ncontrollers: [coordinated]\naxes: {}\n")
    commands = (
        ["simulate", path, "--out", tmp_path / "out"],
        ["soak", "--scenario", path],
        ["teleop", "--scenario", path, "--duration", "0"],
        ["compare", "--out", tmp_path / "cmp", "--scenario", path],
        ["sweep", spec, "--out", tmp_path / "sweep"],
    )
    for command in commands:
        status = cli.main([*map(str, command), "--package-path", str(tmp_path / "nope")])
        err = capsys.readouterr().err.splitlines()
        assert status == 2 and len(err) == 1, err
        assert re.search(r"--package-path '.*/nope' does not exist", err[0]), err[0]


def test_xacro_hooks_are_put_back():
    # pip's xacro asks ROS 2's ament for $(find); the hook holds only while we expand.
    from xacro import substitution_args as sa

    before = (sa._eval_find, sa._eval_dict["find"])
    mut.load_model(XACRO, packages=[SUPPORT])
    with pytest.raises(ValueError):
        mut.load_model(XACRO)  # $(find wd_macros) unknown: the hooks are put back too
    assert (sa._eval_find, sa._eval_dict["find"]) == before


# --------------------------------------------------------------- sweep --resume


def test_sweep_resume_refuses_a_model_whose_files_changed(tmp_path):
    pkgs = Path(shutil.copytree(SUPPORT, tmp_path / "pkgs"))
    base = _scenario_file(tmp_path, model=pkgs / "wd6_support" / "urdf" / "wd6.xacro")
    base.write_text(base.read_text().replace(str(SUPPORT), str(pkgs)))
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(
        "base: scenario.yaml\ncontrollers: [coordinated]\n"
        "axes:\n  initial_positions_deg.0: {values: [0, 5]}\n"
    )
    spec = sweep.load_spec(spec_file)
    out = sweep.prepare_out(spec, tmp_path / "out", resume=False)
    (out / "parts" / "part-x.parquet").write_bytes(b"")  # a run of the first arm is held
    # The same files read again: the same digest, resume accepted.
    again = sweep.load_spec(spec_file)
    assert again.models == spec.models
    sweep.prepare_out(again, out, resume=True)
    # A mesh replaced behind the same path: another arm; resume refused in one line.
    mesh = pkgs / "wd6_support" / "meshes" / "visual" / "link_2.stl"
    mesh.write_text(mesh.read_text().replace("0.04", "0.05"))
    changed = sweep.load_spec(spec_file)
    assert changed.hash == spec.hash and changed.models != spec.models
    with pytest.raises(sweep.SpecError, match=r"holds runs of model .*wd6\.xacro.* changed"):
        sweep.prepare_out(changed, out, resume=True)
    # So does an edited include (the macro of the other package).
    mesh.write_text(mesh.read_text().replace("0.05", "0.04"))
    assert sweep.load_spec(spec_file).models == spec.models
    macro = pkgs / "wd_macros" / "urdf" / "wd6_macro.xacro"
    macro.write_text(macro.read_text().replace('xyz="0.06 0 0"', 'xyz="0.07 0 0"'))
    with pytest.raises(sweep.SpecError, match="changed"):
        sweep.prepare_out(sweep.load_spec(spec_file), out, resume=True)
    # A folder whose spec.json does not record the models (an earlier version's): refused.
    stamp = json.loads((out / "spec.json").read_text())
    del stamp["models"]
    (out / "spec.json").write_text(json.dumps(stamp))
    with pytest.raises(sweep.SpecError, match="does not record what its runs' model files"):
        sweep.prepare_out(spec, out, resume=True)


def test_sweep_model_axis_takes_xacro_files_and_package_urls(tmp_path):
    _scenario_file(tmp_path)  # the base: packages: [the fixture]
    spec_file = tmp_path / "spec.yaml"
    spec_file.write_text(
        "base: scenario.yaml\ncontrollers: [coordinated]\naxes:\n"
        f"  model: {{values: ['{XACRO}', package://wd6_support/urdf/wd6.xacro]}}\n"
    )
    spec = sweep.load_spec(spec_file)
    # Without packages: the models cannot be loaded; --package-path gives them.
    bare = _scenario_file(tmp_path / "bare", packages="")
    shutil.copy(spec_file, bare.parent / "spec.yaml")
    assert all(
        d.startswith("error") for d in sweep.load_spec(bare.parent / "spec.yaml").models.values()
    )
    with_path = sweep.load_spec(bare.parent / "spec.yaml", package_paths=[SUPPORT])
    assert with_path.models == spec.models
    # Both spellings read the same files: one digest (not an error).
    digests = set(spec.models.values())
    assert len(spec.models) == 2 and len(digests) == 1
    assert not next(iter(digests)).startswith("error")
    rows = [
        sweep.run_unit(spec.base, run, c, values, cache=sweep.SimulationCache())
        for run, c, values in sweep.units_of(spec)
    ]
    assert [r["error"] for r in rows] == ["", ""]
    # The same arm either way: the same deviation from the ideal path (m).
    assert rows[0]["path_deviation_m"] == pytest.approx(rows[1]["path_deviation_m"], abs=1e-12)


def test_arm_command_on_a_xacro_writes_a_starter_that_carries_the_packages(tmp_path, capsys):
    starter = tmp_path / "starter" / "wd6.yaml"
    status = cli.main(
        ["arm", str(XACRO), "--hand-frame", "tool0", "--package-path", str(SUPPORT)]
        + ["--scenario-out", str(starter)]
    )
    assert status == 0
    capsys.readouterr()
    s = scen.load_scenario(starter)  # its packages: relative to its folder, as written
    assert s.packages == [str(SUPPORT.resolve())] and s.model == str(XACRO.resolve())
    status, out, err = _simulate(capsys, starter, "--out", tmp_path / "run")
    assert status == 0, err
    assert "singular crossing, coordinated:" in out, out


# What xacro wraps (our $(find) refusal, an undefined argument, a missing include) is said
# once, by its cause: xacro's XacroException repeats the wrapped text and names its class.
XACRO_WRAPPED = [
    (
        "find_unknown",
        '<xacro:include filename="$(find wd_nowhere)/urdf/x.xacro"/>',
        r"^wristdrake: error: model: \$\(find wd_nowhere\) refers to unknown package "
        r"'wd_nowhere' \(known: [^)]*\); name the folder .* --package-path \(in '.*top\.xacro'\)$",
    ),
    (
        "undefined_arg",
        '<link name="$(arg never_declared)"/>',
        r"^wristdrake: error: model: xacro: argument 'never_declared' is not set "
        r"\(give it in model_args\) \(in '.*top\.xacro'\)$",
    ),
    (
        "missing_include",
        '<xacro:include filename="not_here.xacro"/>',
        r"^wristdrake: error: model: xacro: included file '.*not_here\.xacro' does not exist "
        r"\(in '.*top\.xacro'\)$",
    ),
]


@pytest.mark.parametrize("case,body,message", XACRO_WRAPPED, ids=[c[0] for c in XACRO_WRAPPED])
def test_what_xacro_wraps_is_said_once_by_its_cause(tmp_path, capsys, case, body, message):
    top = tmp_path / "top.xacro"
    top.write_text(
        '<?xml version="1.0"?>\n<robot name="top" xmlns:xacro="http://ros.org/wiki/xacro">\n'
        f"  {body}\n</robot>\n"
    )
    status = cli.main(["arm", str(top)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert status == 2
    assert len(err) == 1, err
    assert "<class" not in err[0] and "Errno" not in err[0], err[0]
    assert re.search(message, err[0]), err[0]
    first = re.search(r"\(in '", err[0]).start()
    assert err[0].count(err[0][len("wristdrake: error: model: ") : first][:40]) == 1


def test_a_support_package_under_a_folder_with_a_space_and_non_ascii_letters(tmp_path, capsys):
    """The user's folder 'my arms ü': its meshes are handed to Drake as file:// URIs that
    Drake reads literally (no percent-decoding), so they must not be percent-encoded:
    before, every visual mesh was 'resolved to .../my%20arms%20%C3%BC/... which does not
    exist' and the run stopped."""
    root = Path(shutil.copytree(SUPPORT, tmp_path / "my arms ü"))
    model = root / XACRO.relative_to(SUPPORT)
    path = _scenario_file(tmp_path / "scen ü", model=model, packages="packages: ['{support}']\n")
    path.write_text(path.read_text().replace(str(SUPPORT), str(root)))
    status, out, err = _simulate(capsys, path, "--out", tmp_path / "out ü")
    assert status == 0, err
    assert not any("error" in line for line in err), err
    text = (tmp_path / "out ü" / "model.urdf").read_text()
    assert "package://wd6_support/meshes/visual/base_link.dae" in text  # as published
    # Drake's own kinematics of the run's file equal those of the original package.
    np.testing.assert_allclose(
        _tool0(model, packages=[root]), _tool0(packages=[SUPPORT]), atol=1e-12
    )


@pytest.mark.parametrize("case", ["corrupt_binary", "empty", "trimesh_fallback_missing"])
def test_an_unreadable_stl_visual_is_left_out_with_a_note(tmp_path, monkeypatch, case):
    """A visual STL trimesh cannot read is left out and named, never a traceback. Seen on
    a corrupt binary STL (random bytes: a wrong triangle count in the header, not UTF-8
    text): trimesh falls back to reading it as ASCII and, to guess the text's encoding,
    imports charset_normalizer, which it does not require; that ImportError went through
    as if trimesh itself were missing. ``trimesh_fallback_missing`` makes that import
    fail whatever is installed."""
    pytest.importorskip("trimesh")
    (tmp_path / "meshes").mkdir()
    stl = tmp_path / "meshes" / "bad.stl"
    rng = np.random.default_rng(7)
    stl.write_bytes(b"" if case == "empty" else bytes(rng.integers(128, 256, 300).tolist()))
    if case == "trimesh_fallback_missing":
        import trimesh

        def no_charset(*args, **kwargs):
            raise ModuleNotFoundError("No module named 'charset_normalizer'")

        monkeypatch.setattr(trimesh.util, "decode_text", no_charset)
    path = _urdf_with_mesh(tmp_path, "meshes/bad.stl")
    (note,) = mut.load_model(path).notes
    assert "1 visual mesh that cannot be converted" in note, note
    assert "meshes/bad.stl: trimesh cannot read it (" in note, note
    plant, handles = arm.make_arm_plant(url=str(path), spec=arm.ArmSpec(hand_frame="tool0"))
    assert len(handles.joints) == 6
