"""Write docs/reference.md, the API page, from the docstrings of the package's public names.

The public names are each folder's re-export list (the names its ``__init__.py`` imports),
in the layer order of the package (arms up to viz). For each: its signature and the
first paragraph of its docstring; an enumeration's members; a constant's value; and the
``.. pydrake_system::`` block (the ports) of each LeafSystem, Diagram and diagram factory.

Run ``python tools/apidoc.py`` from the repository to rewrite the page;
tests/test_apidoc.py fails when the committed page is not :func:`generate`'s text.
The generator lives beside the package, not in it: it imports every folder (so inside
the package it would sit above all of them) and no user of the library needs it.
"""

import ast
import enum
import importlib
import inspect
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "reference.md"
# The folders, bottom up (tests/test_layers.py's order; apps/ has no public names).
FOLDERS = ("arms", "control", "scenarios", "station", "analysis", "simulation", "sweeps", "viz")
_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")


def public_names(folder):
    """The names ``wristdrake/FOLDER/__init__.py`` imports, in its order (no ``_`` names)."""
    tree = ast.parse((ROOT / "wristdrake" / folder / "__init__.py").read_text(encoding="utf-8"))
    names = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            names += [a.asname or a.name for a in node.names if not a.name.startswith("_")]
    return names


def _docstring(obj):
    doc = inspect.getdoc(getattr(obj, "py_func", obj)) or ""  # a compiled function's own
    return doc


def first_paragraph(doc):
    """The docstring's first paragraph, on one line."""
    return " ".join(doc.strip().split("\n\n", 1)[0].split())


def pydrake_system_block(doc):
    """The ``.. pydrake_system::`` block of ``doc`` (its indented lines), or ''."""
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        if line.strip() == ".. pydrake_system::":
            block = []
            for nxt in lines[i + 1 :]:
                if nxt.strip() and not nxt.startswith((" ", "\t")):
                    break
                block.append(nxt)
            return inspect.cleandoc("\n".join(block))
    return ""


def _literal(value):
    """A number's or text's literal (floats to 12 digits), else None."""
    if isinstance(value, (bool, int, str)):
        return repr(value)
    if isinstance(value, float):
        return f"{value:.12g}"
    if isinstance(value, tuple):
        items = [_literal(x) for x in value]
        if None not in items:
            return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"
    return None


def _value(value):
    """A constant's value as the page shows it (long or composite values by their type)."""
    text = _literal(value)
    if text is None or len(text) > 120:
        return f"a `{type(value).__name__}`"
    return f"`{text}`"


def _signature(name, obj):
    """``name(params)``: parameter names and defaults, without annotations (their text
    differs between Python versions, and the page must be the same on every one)."""
    try:
        sig = inspect.signature(getattr(obj, "py_func", obj))
    except (TypeError, ValueError):
        return name
    bare = [p.replace(annotation=inspect.Parameter.empty) for p in sig.parameters.values()]
    sig = sig.replace(parameters=bare, return_annotation=inspect.Signature.empty)
    return name + _ADDRESS.sub("", str(sig))


def entry(name, obj):
    """The page's markdown for one public name."""
    if inspect.isclass(obj) and issubclass(obj, enum.Enum):
        members = ", ".join(f"`{m.name} = {int(m.value)}`" for m in obj)
        return f"- **`{name}`** (enumeration): {first_paragraph(_docstring(obj))} {members}\n"
    if inspect.isclass(obj) or callable(obj):
        doc = _docstring(obj)
        kind = "class " if inspect.isclass(obj) else ""
        text = f"- **`{kind}{_signature(name, obj)}`**"
        summary = first_paragraph(doc)
        text += f": {summary}\n" if summary else "\n"
        block = pydrake_system_block(doc)
        if block:
            text += "\n  ```yaml\n" + "".join(f"  {line}\n" for line in block.splitlines())
            text += "  ```\n"
        return text
    return f"- `{name}` = {_value(obj)}\n"


def generate():
    """The text of docs/reference.md."""
    out = [
        "# API reference\n",
        "\n",
        "Every public name of each folder (what its `__init__.py` re-exports), bottom layer\n",
        "first: the signature, the docstring's first paragraph and, for systems and diagram\n",
        "factories, their ports (the `pydrake_system` block). Generated from the docstrings\n",
        "by `python tools/apidoc.py`; do not edit by hand (tests/test_apidoc.py compares).\n",
        "The longer examples: [api.md](api.md).\n",
    ]
    for folder in FOLDERS:
        module = importlib.import_module(f"wristdrake.{folder}")
        out += ["\n", f"## wristdrake.{folder}\n", "\n"]
        summary = first_paragraph(module.__doc__ or "")
        if summary:
            out += [summary + "\n", "\n"]
        out += [entry(name, getattr(module, name)) for name in public_names(folder)]
    return "".join(out)


def main():
    PAGE.write_text(generate(), encoding="utf-8")
    print(f"wrote {PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
