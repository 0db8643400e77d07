"""docs/reference.md is the page tools/apidoc.py generates from the docstrings.

To refresh it after changing a public name or its docstring: ``python tools/apidoc.py``.
"""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_SPEC = importlib.util.spec_from_file_location("apidoc", ROOT / "tools" / "apidoc.py")
apidoc = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(apidoc)


def test_the_committed_reference_is_the_generated_one():
    committed = (ROOT / "docs" / "reference.md").read_text(encoding="utf-8")
    assert committed == apidoc.generate(), "docs/reference.md is stale: run python tools/apidoc.py"


def test_every_public_name_and_every_system_block_is_on_the_page():
    """Each folder's re-exported names have an entry, and each one whose docstring has a
    ``pydrake_system`` block shows its ports (its block's name line and every port)."""
    import importlib

    page = apidoc.generate()
    systems = 0
    for folder in apidoc.FOLDERS:
        module = importlib.import_module(f"wristdrake.{folder}")
        names = apidoc.public_names(folder)
        assert names, folder
        section = page.split(f"## wristdrake.{folder}\n", 1)[1].split("\n## ", 1)[0]
        for name in names:
            assert f"`{name}" in section or f"`class {name}" in section, (folder, name)
            block = apidoc.pydrake_system_block(apidoc._docstring(getattr(module, name)))
            if block:
                systems += 1
                for line in block.splitlines():
                    assert f"  {line}\n" in section, (name, line)
    # The controller, the method switch, the four baselines, the integrator, the station's
    # systems: at least the ten documented with a block today.
    assert systems >= 10


def test_the_block_reader_takes_the_indented_lines_only():
    doc = "Summary.\n\n.. pydrake_system::\n\n    name: S\n    input_ports:\n    - u\n\nArgs: x\n"
    assert apidoc.pydrake_system_block(doc) == "name: S\ninput_ports:\n- u"
    assert apidoc.pydrake_system_block("No block.") == ""
    assert apidoc.first_paragraph("One\nline.\n\nTwo.") == "One line."
