"""Model files as robot makers publish them: packages, ``package://`` URLs, xacro, meshes.

:func:`load_model` turns a model reference (a file path or a ``package://`` URL; URDF,
xacro or SDFormat) into a :class:`ModelFile`, and :func:`add_model` parses it into a
plant:

- the package map (:func:`make_packages`): the ``wristdrake`` package, every package
  found under the given folders (the scenario's ``packages:`` and ``--package-path``,
  searched for ``package.xml`` as Drake's ``PackageMap.PopulateFromFolder`` does), the
  package that encloses the model file (the nearest ``package.xml`` above it) and the
  packages of ``ROS_PACKAGE_PATH``;
- a ``.xacro`` / ``.urdf.xacro`` file is expanded with the ``xacro`` package (no ROS
  install: ``$(find pkg)`` and ``package://`` includes are resolved through the same
  map) with the xacro arguments ``model_args``;
- in a URDF, every mesh URI is resolved; geometry Drake cannot register is left out and
  named once, in one line (:attr:`ModelFile.notes`): collision meshes other than OBJ,
  VTK and glTF (a kinematic run needs no collision geometry), meshes whose file does not
  exist or whose package is unknown, collision meshes Drake cannot make a convex hull
  of; visual meshes Meshcat cannot show (STL, PLY) are converted to OBJ with trimesh
  (the extra ``meshes``) into a cache folder (:func:`cache_dir`), or left out with a
  note naming the extra; a DAE visual is scaled by its ``<unit meter>``.

An SDFormat file's meshes are treated the same way (a file without meshes, and the
models it includes, are parsed by Drake itself, with the same package map).
"""

import contextlib
import dataclasses
import hashlib
import importlib.resources
import io
import math
import os
import re
import sys
import threading
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import unquote, urlparse
from xml.dom import minidom

from wristdrake import kernel

PACKAGE_XML = "package.xml"
# Folders that ROS's tools (and Drake's PopulateFromRosPackagePath) do not search.
ROS_IGNORE_MARKERS = ("AMENT_IGNORE", "CATKIN_IGNORE", "COLCON_IGNORE")
# Mesh formats Drake registers as collision geometry (its convex hull).
COLLISION_FORMATS = (".obj", ".vtk", ".gltf")
# Mesh formats Drake's Meshcat shows; others are converted to OBJ (trimesh).
VISUAL_FORMATS = (".obj", ".gltf", ".dae")
MESHES_EXTRA = "pip install 'wristdrake[meshes]'"
# Bumped when the converted files change (the cache is keyed by it).
CONVERTER_VERSION = "1"
NOTE_PREFIX = "wristdrake: note: "


class ModelError(ValueError):
    """A model that cannot be loaded; the one-line message names the file or value."""


# ---------------------------------------------------------------------------- packages


def models_dir():
    """The folder that holds ``package.xml`` and the arm model."""
    return Path(str(importlib.resources.files("wristdrake.models")))


def package_name(xml_path):
    """The ``<name>`` of the package manifest ``xml_path``.

    Raises:
        ModelError: the file is not XML, or has no non-empty ``<name>``.
    """
    try:
        doc = minidom.parse(str(xml_path))
    except Exception as e:  # ExpatError, OSError
        raise ModelError(f"package manifest {str(xml_path)!r} cannot be read: {e}") from None
    names = [
        n
        for n in doc.documentElement.childNodes
        if n.nodeType == n.ELEMENT_NODE and n.tagName == "name"
    ]
    text = ""
    if names:
        text = "".join(t.data for t in names[0].childNodes if t.nodeType == t.TEXT_NODE).strip()
    if not text:
        raise ModelError(f"package manifest {str(xml_path)!r} has no <name>")
    return text


def find_packages(folder, *, stop_at_package=False, markers=()):
    """[(name, folder)] of the packages under ``folder`` (itself included), in a fixed order.

    Searched as Drake's ``PackageMap.PopulateFromFolder`` does: every sub-folder (hidden
    ones skipped), inside packages too; ``stop_at_package`` and ``markers`` as its
    ``PopulateFromRosPackagePath`` (no search inside a package, nor in a folder holding
    one of ``markers``).
    """
    return [
        (package_name(Path(root) / PACKAGE_XML), Path(root))
        for root in _package_folders(folder, stop_at_package=stop_at_package, markers=markers)
    ]


def _package_folders(folder, *, stop_at_package, markers):
    """The folders holding a ``package.xml`` under ``folder`` (links followed, each real
    folder searched once, so a link to a parent folder ends the search there)."""
    seen = set()
    for root, dirs, files in os.walk(folder, followlinks=True):
        real = os.path.realpath(root)
        if real in seen:
            dirs[:] = []
            continue
        seen.add(real)
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        if any(m in files or m in dirs for m in markers):
            dirs[:] = []
            continue
        if PACKAGE_XML in files:
            yield root
            if stop_at_package:
                dirs[:] = []


def enclosing_package(path):
    """(name, folder) of the nearest ``package.xml`` above file ``path``, or None."""
    for folder in Path(path).resolve().parents:
        if (folder / PACKAGE_XML).is_file():
            return package_name(folder / PACKAGE_XML), folder
    return None


@dataclasses.dataclass(frozen=True)
class Packages:
    """A package map: package name -> folder, and where each was found.

    Attributes:
        folders: {name: absolute folder}.
        sources: {name: where it was found ("packages", "ROS_PACKAGE_PATH", ...)}.
    """

    folders: dict
    sources: dict

    def key(self):
        """A hashable summary (name, folder) of the map."""
        return tuple(sorted((n, str(p)) for n, p in self.folders.items()))

    def path(self, name, *, what):
        """The folder of package ``name``; a ModelError naming ``what`` refers to it."""
        if name not in self.folders:
            known = ", ".join(sorted(self.folders)) or "none"
            raise ModelError(
                f"{what} refers to unknown package {name!r} (known: {known}); name the folder "
                f"that holds it in the scenario's packages:, ROS_PACKAGE_PATH or --package-path"
            )
        return self.folders[name]

    def resolve(self, uri, *, relative_to, what=None):
        """The file a URI names: ``package://`` (and SDFormat's ``model://``) through the
        map, ``file://``, an absolute path, or a path relative to folder ``relative_to``."""
        what = what or repr(uri)
        if uri.startswith(("package://", "model://")):
            rest = uri.split("://", 1)[1]
            name, _, inner = rest.partition("/")
            return self.path(name, what=what) / unquote(inner)
        if uri.startswith("file://"):
            return Path(unquote(urlparse(uri).path))
        if "://" in uri:
            raise ModelError(f"{what}: unsupported URI scheme (use package://, file:// or a path)")
        p = Path(os.path.expanduser(uri))
        return p if p.is_absolute() else Path(relative_to) / p

    def add_to(self, package_map):
        """Add every package to a Drake ``PackageMap`` (those it lacks)."""
        for name, folder in sorted(self.folders.items()):
            if not package_map.Contains(name):
                package_map.Add(name, str(folder))


def check_folder(folder, what):
    """``folder`` as an absolute Path; a ModelError unless it is an existing folder."""
    p = Path(os.path.expanduser(str(folder)))
    if not p.exists():
        raise ModelError(f"{what} {str(folder)!r} does not exist")
    if not p.is_dir():
        raise ModelError(f"{what} {str(folder)!r} is not a folder")
    return p.resolve()


def make_packages(folders=(), *, model_path=None, environ=None):
    """The package map of a model (see the module docstring for what it holds).

    Args:
        folders: folders to search (the scenario's ``packages:`` and ``--package-path``),
            absolute or relative to the working directory.
        model_path: the model file, whose enclosing package is always known.
        environ: the environment (default ``os.environ``), for ``ROS_PACKAGE_PATH``.

    Raises:
        ModelError: a folder that does not exist, a ``package.xml`` without a name, or
            two different folders holding packages of one name among ``folders`` and
            the model's own package (``ROS_PACKAGE_PATH`` fills in the other names, its
            first entry first, as ROS does).
    """
    environ = os.environ if environ is None else environ
    folders_of, sources = {}, {}

    def add(name, folder, source, *, strict):
        folder = Path(folder).resolve()
        if name in folders_of and folders_of[name] != folder:
            if strict:
                raise ModelError(
                    f"two packages are named {name!r}: {str(folders_of[name])!r} "
                    f"({sources[name]}) and {str(folder)!r} ({source}); keep one"
                )
            return
        folders_of.setdefault(name, folder)
        sources.setdefault(name, source)

    if model_path is not None:
        own = enclosing_package(model_path)
        if own is not None:
            add(*own, "the model's own package", strict=True)
    for folder in folders:
        root = check_folder(folder, "packages: folder")
        for name, path in find_packages(root):
            add(name, path, f"under {str(folder)!r}", strict=True)
    for entry in environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry and Path(entry).is_dir():
            for name, path in _lenient_packages(entry):
                add(name, path, "ROS_PACKAGE_PATH", strict=False)
    if "wristdrake" not in folders_of:
        add("wristdrake", models_dir(), "wristdrake", strict=True)
    return Packages(folders=folders_of, sources=sources)


def _lenient_packages(entry):
    """The packages of one ``ROS_PACKAGE_PATH`` entry (a broken manifest there is skipped,
    as ROS's own tools skip it)."""
    found = []
    for root in _package_folders(entry, stop_at_package=True, markers=ROS_IGNORE_MARKERS):
        with contextlib.suppress(ModelError):
            found.append((package_name(Path(root) / PACKAGE_XML), Path(root)))
    return found


# ------------------------------------------------------------------------------ xacro

_XACRO_LOCK = threading.Lock()  # xacro keeps its state in module globals


def is_xacro(path):
    return str(path).lower().endswith(".xacro")


def xacro_value(value):
    """A scenario's ``model_args`` value as the text xacro reads (true/false lower case)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


@contextlib.contextmanager
def _xacro_hooks(packages, used_args):
    """xacro's ``$(find pkg)``, ``find()`` in ``$(eval)``, and ``package://`` include
    file names resolved through ``packages`` (pip's xacro asks ament, i.e. a ROS 2
    install, for ``$(find)``, and takes an include's ``package://`` for a relative path);
    the names of the arguments the file reads are collected in ``used_args``."""
    import xacro
    from xacro import substitution_args as sa

    if not all(hasattr(sa, n) for n in ("_eval_find", "_eval_dict", "_eval_arg")) or not (
        hasattr(xacro, "abs_filename_spec")
    ):
        raise ModelError(
            "this xacro package lacks the functions wristdrake resolves $(find) through "
            "(pip install 'xacro>=2.1,<3')"
        )
    saved = (sa._eval_find, sa._eval_dict.get("find"), xacro.abs_filename_spec, sa._eval_arg)
    original_abs, original_arg = saved[2], saved[3]

    def find(pkg):
        return str(packages.path(pkg, what=f"$(find {pkg})"))

    def abs_filename_spec(spec):
        if spec.startswith("package://"):
            return str(packages.resolve(spec, relative_to=".", what=f"include {spec!r}"))
        return original_abs(spec)

    def eval_arg(name, args):
        used_args.add(name)
        return original_arg(name, args)

    with _XACRO_LOCK:
        sa._eval_find, sa._eval_dict["find"] = find, find
        xacro.abs_filename_spec, sa._eval_arg = abs_filename_spec, eval_arg
        try:
            yield xacro
        finally:
            sa._eval_find, xacro.abs_filename_spec, sa._eval_arg = saved[0], saved[2], saved[3]
            sa._eval_dict["find"] = saved[1]


_ARG_DECLARATION = re.compile(r"<xacro:arg\b[^>]*?\bname\s*=\s*[\"']([^\"']+)[\"']")


def expand_xacro(path, packages, model_args=None):
    """(URDF text, [files included]) of the xacro file ``path`` with arguments ``model_args``.

    Raises:
        ModelError: the xacro package is missing, a file is not well-formed XML (file and
            line named), xacro refuses the file, an argument the file does not declare,
            or a ``$(find)`` / ``package://`` of an unknown package.
    """
    try:
        import xacro  # noqa: F401
    except ImportError:
        raise ModelError(
            f"model {str(path)!r} is a xacro file; the xacro package expands it (pip install xacro)"
        ) from None
    import xml.parsers.expat

    mappings = {str(k): xacro_value(v) for k, v in (model_args or {}).items()}
    used = set()
    name = Path(path).name
    stderr = io.StringIO()
    with _xacro_hooks(packages, used) as x:
        try:
            with contextlib.redirect_stderr(stderr):
                doc = x.process_file(str(path), mappings=dict(mappings))
            text = doc.toprettyxml(indent="  ")
            includes = [Path(p).resolve() for p in dict.fromkeys(x.all_includes)]
        except ModelError:
            raise
        except xml.parsers.expat.ExpatError as e:
            where = _xacro_file(x, path)
            raise ModelError(f"xacro: {where!r} is not well-formed XML: {e}") from None
        except Exception as e:  # XacroException, ArgException, SubstitutionException ...
            where = _xacro_file(x, path)
            raise ModelError(f"{_xacro_message(e)} (in {where!r})") from None
    declared = set(used)
    for f in [Path(path), *includes]:
        with contextlib.suppress(OSError, UnicodeDecodeError):
            declared.update(_ARG_DECLARATION.findall(f.read_text()))
    unknown = sorted(set(mappings) - declared)
    if unknown:
        known = ", ".join(sorted(declared)) or "none"
        raise ModelError(
            f"model_args: {unknown[0]!r} is not an argument of {name} (its arguments: {known})"
        )
    return text, includes


def _xacro_message(e):
    """One line for an exception out of xacro, which wraps what it calls (our own
    ModelError from $(find), an undefined argument, a missing include) in a
    XacroException whose text repeats the wrapped one's."""
    inner = e
    while getattr(inner, "exc", None) is not None and isinstance(inner.exc, BaseException):
        inner = inner.exc
    if isinstance(inner, ModelError):
        return str(inner)
    if type(inner).__name__ == "ArgException":
        return f"xacro: argument {_first_line(inner)!r} is not set (give it in model_args)"
    if isinstance(inner, FileNotFoundError) and inner.filename:
        return f"xacro: included file {str(inner.filename)!r} does not exist"
    if inner is not e:
        own = _first_line(Exception(*e.args)) if e.args and e.args[0] else ""
        detail = _first_line(inner)
        if own and detail not in own:
            return f"xacro: {own.rstrip(': ')}: {detail}"
        return f"xacro: {own or detail}"
    return f"xacro: {_first_line(e)}"


def _xacro_file(x, path):
    stack = [f for f in (getattr(x, "filestack", None) or []) if f]
    return str(stack[-1]) if stack else str(path)


def _first_line(e):
    s = str(e).strip()
    return s.splitlines()[0] if s else type(e).__name__


# ----------------------------------------------------------------------------- meshes


def cache_dir():
    """The folder of converted meshes: ``$WRISTDRAKE_CACHE``, else
    ``$XDG_CACHE_HOME/wristdrake`` (``~/.cache/wristdrake``)."""
    return Path(kernel.user_cache_dir())


def have_trimesh():
    try:
        import trimesh  # noqa: F401
    except ImportError:
        return False
    return True


def converted_obj(source):
    """An OBJ file with the triangles of mesh file ``source`` (trimesh), from the cache
    when converted before (keyed by the content of ``source``).

    Raises:
        ImportError: trimesh is not installed.
        ValueError: trimesh cannot read the file.
    """
    import logging

    import trimesh

    data = Path(source).read_bytes()
    digest = hashlib.sha256(data + CONVERTER_VERSION.encode()).hexdigest()
    folder = cache_dir() / "meshes"
    target = folder / f"{digest[:32]}.obj"
    if target.is_file():
        return target
    logger = logging.getLogger("trimesh")
    level = logger.level
    logger.setLevel(logging.CRITICAL)  # its fall-backs (no scipy) are logged as errors
    try:
        mesh = trimesh.load(
            io.BytesIO(data), file_type=Path(source).suffix.lower()[1:], force="mesh"
        )
        if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
            raise ValueError("no triangles")
        text = trimesh.exchange.obj.export_obj(
            mesh, include_normals=True, include_color=False, include_texture=False
        )
    except Exception as e:  # also an ImportError of trimesh's own fall-backs (trimesh is here)
        raise ValueError(f"trimesh cannot read it ({_first_line(e)})") from None
    finally:
        logger.setLevel(level)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{target.name}.{os.getpid()}.{threading.get_ident()}"
    tmp.write_text(text)
    os.replace(tmp, target)
    return target


@dataclasses.dataclass
class _LeftOut:
    """What :func:`prepare_urdf` left out, by kind, for the one-line note."""

    collision: list = dataclasses.field(default_factory=list)  # (link, extension)
    missing: list = dataclasses.field(default_factory=list)  # (link, role, uri)
    unknown_package: list = dataclasses.field(default_factory=list)  # (link, role, message)
    no_trimesh: list = dataclasses.field(default_factory=list)  # (link, extension)
    unreadable: list = dataclasses.field(default_factory=list)  # (link, uri, reason)
    no_hull: list = dataclasses.field(default_factory=list)  # (link, uri, reason)
    bad_unit: list = dataclasses.field(default_factory=list)  # (link, uri, unit text)

    def note(self, model_name):
        parts = []
        if self.collision:
            exts = sorted({e for _, e in self.collision})
            parts.append(
                f"{_count(self.collision, 'collision mesh', 'collision meshes')} Drake cannot "
                f"register ({', '.join(exts)}; it takes {', '.join(COLLISION_FORMATS)}: a "
                f"kinematic run needs no collision geometry): {_links(self.collision)}"
            )
        if self.missing:
            parts.append(
                f"{_count(self.missing, 'mesh', 'meshes')} whose file does not exist: "
                + ", ".join(f"{link} {role} {uri}" for link, role, uri in self.missing[:3])
                + (", ..." if len(self.missing) > 3 else "")
            )
        if self.unknown_package:
            parts.append(
                f"{_count(self.unknown_package, 'mesh', 'meshes')} of unknown packages "
                f"({self.unknown_package[0][2]})"
            )
        if self.no_trimesh:
            exts = sorted({e for _, e in self.no_trimesh})
            parts.append(
                f"{_count(self.no_trimesh, 'visual mesh', 'visual meshes')} Meshcat cannot "
                f"show ({', '.join(exts)}; {MESHES_EXTRA} converts them): "
                f"{_links(self.no_trimesh)}"
            )
        if self.unreadable:
            link, uri, reason = self.unreadable[0]
            parts.append(
                f"{_count(self.unreadable, 'visual mesh', 'visual meshes')} that cannot be "
                f"converted ({link} {uri}: {reason})"
            )
        if self.no_hull:
            link, uri, reason = self.no_hull[0]
            parts.append(
                f"{_count(self.no_hull, 'collision mesh', 'collision meshes')} Drake cannot "
                f"make a convex hull of ({link} {uri}: {reason})"
            )
        shown = ""
        if self.bad_unit:
            link, uri, unit = self.bad_unit[0]
            shown = (
                f"shown as written (no scale): {_count(self.bad_unit, 'DAE visual', 'DAE visuals')}"
                f" whose <unit meter=...> is not a positive number ({link} {uri}: {unit!r})"
            )
        if not parts:
            return f"model {model_name}: {shown}" if shown else None
        return f"model {model_name}: left out " + "; ".join(parts) + (f"; {shown}" if shown else "")


def _count(items, one, many):
    return f"1 {one}" if len(items) == 1 else f"{len(items)} {many}"


def _links(items):
    names = list(dict.fromkeys(link for link, _ in items))
    return ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")


def _text_of(element, tag):
    """The child element ``tag`` of ``element`` and its text, or (None, "")."""
    for child in element.childNodes:
        if child.nodeType == child.ELEMENT_NODE and child.tagName == tag:
            return child, "".join(
                t.data for t in child.childNodes if t.nodeType == t.TEXT_NODE
            ).strip()
    return None, ""


def _set_text(element, text):
    while element.firstChild is not None:
        element.removeChild(element.firstChild)
    element.appendChild(element.ownerDocument.createTextNode(text))


class _UrdfMeshes:
    """A URDF ``<mesh filename=... scale=...>``."""

    @staticmethod
    def uri(mesh):
        return mesh.getAttribute("filename").strip()

    @staticmethod
    def set_uri(mesh, uri):
        mesh.setAttribute("filename", uri)

    @staticmethod
    def scale(mesh):
        return mesh.getAttribute("scale") or "1 1 1"

    @staticmethod
    def set_scale(mesh, text):
        mesh.setAttribute("scale", text)


class _SdfMeshes:
    """An SDFormat ``<mesh><uri>...</uri><scale>...</scale></mesh>``."""

    @staticmethod
    def uri(mesh):
        return _text_of(mesh, "uri")[1]

    @staticmethod
    def set_uri(mesh, uri):
        _set_text(_text_of(mesh, "uri")[0], uri)

    @staticmethod
    def scale(mesh):
        return _text_of(mesh, "scale")[1] or "1 1 1"

    @staticmethod
    def set_scale(mesh, text):
        element = _text_of(mesh, "scale")[0]
        if element is None:
            element = mesh.ownerDocument.createElement("scale")
            mesh.appendChild(element)
        _set_text(element, text)


def prepare_urdf(text, *, name, folder, packages, sdf=False):
    """(model text for Drake, [mesh files read], note or None, [mesh files named that do
    not exist]) of URDF ``text`` (with ``sdf``: SDFormat).

    Every mesh (and texture) URI is resolved (``package://`` through ``packages``,
    relative paths from ``folder``) and written as an absolute ``file://`` URI; what
    Drake cannot register is left out (see the module docstring) and named in the note.
    In SDFormat, the relative URIs of ``<include>`` are made absolute too.

    Raises:
        ModelError: the text is not well-formed XML.
    """
    try:
        doc = minidom.parseString(text)
    except Exception as e:
        raise ModelError(f"model {name} is not well-formed XML: {e}") from None
    meshes = _SdfMeshes if sdf else _UrdfMeshes
    left = _LeftOut()
    files, absent = [], []
    trimesh_ok = None
    for role in ("visual", "collision"):
        for element in list(doc.getElementsByTagName(role)):
            link = _link_name(element)
            for mesh in element.getElementsByTagName("mesh"):
                uri = meshes.uri(mesh)
                if not uri:
                    continue
                try:
                    path = packages.resolve(uri, relative_to=folder)
                except ModelError as e:
                    left.unknown_package.append((link, role, str(e).split(" (known")[0]))
                    _remove(element)
                    break
                if not path.is_file():
                    left.missing.append((link, role, uri))
                    absent.append(path)
                    _remove(element)
                    break
                files.append(path.resolve())
                ext = path.suffix.lower()
                if role == "collision" and path.suffix not in COLLISION_FORMATS:
                    left.collision.append((link, ext))
                    _remove(element)
                    break
                if role == "collision":
                    problem = _convex_hull_problem(path)
                    if problem:
                        left.no_hull.append((link, uri, problem))
                        _remove(element)
                        break
                if role == "visual" and path.suffix not in VISUAL_FORMATS:
                    if trimesh_ok is None:
                        trimesh_ok = have_trimesh()
                    if not trimesh_ok:
                        left.no_trimesh.append((link, ext))
                        _remove(element)
                        break
                    try:
                        path = converted_obj(path)
                    except ValueError as e:
                        left.unreadable.append((link, uri, str(e)))
                        _remove(element)
                        break
                if role == "visual" and path.suffix == ".dae":
                    unit = _apply_dae_unit(mesh, path, meshes)
                    if unit is not None:
                        left.bad_unit.append((link, uri, unit))
                meshes.set_uri(mesh, _file_uri(path))
    if sdf:
        for include in doc.getElementsByTagName("include"):
            element, uri = _text_of(include, "uri")
            if uri and "://" not in uri and not os.path.isabs(uri):
                _set_text(element, _file_uri(Path(folder) / uri))
    for texture in list(doc.getElementsByTagName("texture")):
        uri = texture.getAttribute("filename")
        if not uri:
            continue
        try:
            path = packages.resolve(uri, relative_to=folder)
        except ModelError:
            path = None
        if path is None or not path.is_file():
            _remove(texture)
            continue
        files.append(path.resolve())
        texture.setAttribute("filename", _file_uri(path))
    text = doc.documentElement.toxml()
    return text, list(dict.fromkeys(files)), left.note(name), absent


# The joint types whose <limit lower upper> Drake's URDF parser reads (a continuous
# joint's are ignored).
_POSITION_LIMITED = ("revolute", "prismatic")


def check_urdf_limits(text, reference):
    """Refuse a ``<joint><limit>`` of URDF ``text`` that Drake's parser would end the
    process on (a failed assertion in its Joint, which Python cannot catch): lower above
    upper (of a revolute or prismatic joint), and a velocity or effort limit that is
    negative or not finite. Text that is not well-formed XML is left to
    :func:`prepare_urdf`, which names it.

    Raises:
        ModelError: naming the model, the joint and the values as the file writes them.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        if limit is None:
            continue
        where = f"model {reference!r}: joint {joint.get('name')!r}"
        positions = joint.get("type") in _POSITION_LIMITED
        values = {}
        for key in (
            ("lower", "upper", "velocity", "effort") if positions else ("velocity", "effort")
        ):
            written = limit.get(key)
            if written is None:
                continue
            try:
                values[key] = float(written)
            except ValueError:
                values[key] = math.nan
            rate = key in ("velocity", "effort")
            if not (math.isfinite(values[key]) and (values[key] >= 0 or not rate)):
                raise ModelError(
                    f"{where} has <limit {key}={written!r}>; its {key} limit must be a "
                    f"finite number{' >= 0' if rate else ''}"
                )
        lower, upper = values.get("lower", 0.0), values.get("upper", 0.0)  # URDF's defaults
        if positions and lower > upper:
            raise ModelError(
                f"{where} has <limit lower={limit.get('lower', '0')!r} "
                f"upper={limit.get('upper', '0')!r}>; lower must not be above upper"
            )


def _file_uri(path):
    """``file://`` and the absolute path as it is: Drake takes what follows ``file://``
    as the path and does not percent-decode it (``Path.as_uri`` encodes a space as
    ``%20``, which Drake then looks for literally)."""
    return "file://" + str(Path(path).resolve())


_DAE_UNIT = re.compile(rb"<unit\b[^>]*\bmeter\s*=\s*[\"']([^\"']+)[\"']")


def _apply_dae_unit(mesh, path, meshes):
    """Scale a DAE visual by the file's ``<unit meter=...>``, as ROS's viewers do (Drake's
    Meshcat draws the vertices as written, whatever the unit). Returns the unit's text
    when it is not a positive finite number (the mesh is then drawn as written), else
    None."""
    with open(path, "rb") as f:
        m = _DAE_UNIT.search(f.read(65536))
    text = m.group(1).decode("utf-8", "replace") if m else "1"
    try:
        unit = float(text)
    except ValueError:
        return text
    if not (math.isfinite(unit) and unit > 0):
        return text
    if unit == 1.0:
        return None
    try:
        scale = [float(x) for x in meshes.scale(mesh).split()]
    except ValueError:
        return
    meshes.set_scale(mesh, " ".join(repr(x * unit) for x in scale))


def _convex_hull_problem(path):
    """Why Drake cannot make the convex hull of mesh file ``path`` (its collision
    geometry), or None."""
    from pydrake.geometry import Mesh

    try:
        Mesh(str(path)).GetConvexHull()
    except Exception as e:  # RuntimeError from Drake
        return _first_line(e).split(";")[0]
    return None


def _link_name(element):
    node = element.parentNode
    while node is not None and getattr(node, "tagName", None) != "link":
        node = node.parentNode
    return node.getAttribute("name") if node is not None else "?"


def _remove(element):
    if element.parentNode is not None:
        element.parentNode.removeChild(element)


_SDF_URI = re.compile(r"<uri>\s*([^<\s]+)\s*</uri>")


def _sdf_files(text, folder, packages):
    """The files an SDFormat text names in ``<uri>`` elements that exist (for the digest)."""
    out = []
    for uri in _SDF_URI.findall(text):
        with contextlib.suppress(ModelError):
            p = packages.resolve(uri, relative_to=folder)
            if p.is_file():
                out.append(p.resolve())
    return out


# ------------------------------------------------------------------------------ models


@dataclasses.dataclass(frozen=True)
class ModelFile:
    """A model reference resolved for Drake's parser (:func:`load_model`).

    Attributes:
        reference: the model as given (path or URL).
        path: the model file.
        kind: ``"xacro"``, ``"urdf"``, ``"sdf"`` or the file's extension.
        urdf: the URDF as published, xacro expanded (None for other kinds); written
            beside a run's outputs as ``model.urdf``.
        text: what Drake parses (the URDF, or an SDFormat file with meshes, with resolved
            URIs and the geometry left out); None: Drake parses ``path`` itself.
        text_format: ``"urdf"`` or ``"sdf"``, the format of ``text``.
        notes: one-line notes on what was left out.
        files: every file read: the model, its includes, its meshes.
        digest: SHA-256 of the content of ``files`` and of the expanded model.
        packages: the :class:`Packages` the model was resolved with.
        absent: mesh files the model names that do not exist (left out).
    """

    reference: str
    path: Path
    kind: str
    urdf: str
    text: str
    text_format: str
    notes: tuple
    files: tuple
    digest: str
    packages: Packages
    absent: tuple = ()


MODELS_KEPT = 32  # loaded models a process keeps (the oldest is dropped first)
_MODELS = {}  # (path, packages, args, cache, trimesh) -> (ModelFile, file stats)
_MODELS_LOCK = threading.Lock()


def _stats(files):
    out = []
    for f in files:
        try:
            s = os.stat(f)
            out.append((s.st_mtime_ns, s.st_size))
        except OSError:
            out.append(None)
    return tuple(out)


def model_path(reference, packages_folders=(), *, environ=None):
    """The file of ``reference`` (a path, or a URL resolved with the given folders)."""
    if "://" in reference:
        packages = make_packages(packages_folders, environ=environ)
        return packages.resolve(reference, relative_to=".", what=f"model {reference!r}")
    return Path(os.path.expanduser(reference))


def load_model(reference, *, packages=(), model_args=None, environ=None):
    """The :class:`ModelFile` of ``reference`` (a file path or a ``package://`` URL).

    Args:
        reference: URDF, xacro (``.xacro``, ``.urdf.xacro``) or SDFormat.
        packages: folders to search for packages (see :func:`make_packages`).
        model_args: xacro arguments {name: value} (only for a xacro file).
        environ: the environment (default ``os.environ``).

    The result is kept for the process and made again when one of its files changes.

    Raises:
        ModelError: naming the file, the package or the argument that is wrong.
    """
    reference = str(reference)
    if not reference.strip():
        raise ModelError("model must name a file or a package:// URL, got ''")
    path = model_path(reference, packages, environ=environ)
    if path.is_dir():
        raise ModelError(f"model {reference!r} is a folder, not a model file")
    if path.exists() and not path.is_file():
        raise ModelError(f"model {reference!r} is not a regular file")
    if not path.is_file():
        raise ModelError(f"model file {reference!r} does not exist")
    path = path.resolve()
    xacro_file = is_xacro(path)
    if model_args and not xacro_file:
        raise ModelError(
            f"model_args applies to a xacro model; model {reference!r} is "
            f"{path.suffix.lstrip('.') or 'not xacro'}"
        )
    pkgs = make_packages(packages, model_path=path, environ=environ)
    args_key = tuple(sorted((str(k), xacro_value(v)) for k, v in (model_args or {}).items()))
    key = (str(path), pkgs.key(), args_key, str(cache_dir()), have_trimesh())
    with _MODELS_LOCK:
        held = _MODELS.get(key)
    if held is not None and _stats(held[0].files + held[0].absent) == held[1]:
        model = held[0]
        if model.reference != reference:
            model = dataclasses.replace(model, reference=reference)
        return model
    model = _load(reference, path, pkgs, dict(model_args or {}))
    with _MODELS_LOCK:
        while len(_MODELS) >= MODELS_KEPT:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = (model, _stats(model.files + model.absent))
    return model


def _load(reference, path, packages, model_args):
    name = path.name
    kind = "xacro" if is_xacro(path) else path.suffix.lower().lstrip(".")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ModelError(f"model {reference!r} cannot be read: {e.strerror or e}") from None
    includes, urdf, text, notes, meshes, absent = [], None, None, (), [], []
    if kind == "xacro":
        urdf, includes = expand_xacro(path, packages, model_args)
    elif kind == "urdf":
        try:
            urdf = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ModelError(f"model {reference!r} is not UTF-8 text") from None
    if urdf is not None:
        check_urdf_limits(urdf, reference)
        text, meshes, note, absent = prepare_urdf(
            urdf, name=name, folder=path.parent, packages=packages
        )
        notes = (note,) if note else ()
    elif kind == "sdf":
        sdf = raw.decode("utf-8", "replace")
        meshes = _sdf_files(sdf, path.parent, packages)
        if "<mesh" in sdf:  # else Drake parses the file as it is
            text, meshes, note, absent = prepare_urdf(
                sdf, name=name, folder=path.parent, packages=packages, sdf=True
            )
            notes = (note,) if note else ()
    files = tuple(dict.fromkeys([path, *includes, *meshes]))
    h = hashlib.sha256()
    for f in files:
        h.update(str(len(f.name)).encode() + f.name.encode())
        with contextlib.suppress(OSError):
            h.update(hashlib.sha256(f.read_bytes()).digest())
    h.update((urdf or "").encode())
    return ModelFile(
        reference=reference,
        path=path,
        kind=kind,
        urdf=urdf,
        text=text,
        text_format="sdf" if kind == "sdf" else "urdf",
        notes=notes,
        files=files,
        absent=tuple(absent),
        digest=h.hexdigest(),
        packages=packages,
    )


@dataclasses.dataclass(frozen=True)
class LinkMesh:
    """A mesh of a link as the model publishes it (see :func:`link_meshes`).

    Attributes:
        link: the link's name.
        role: ``"visual"`` or ``"collision"``.
        path: the mesh file as published (not a converted copy).
        scale: the URDF ``scale`` (three factors).
    """

    link: str
    role: str
    path: Path
    scale: tuple


def link_meshes(model):
    """Every mesh of a URDF or xacro :class:`ModelFile` whose file exists, as published:
    collision meshes Drake leaves out included (for what else reads them, e.g. mass
    properties from geometry). [] for an SDFormat model."""
    if model.urdf is None:
        return []
    out = []
    doc = minidom.parseString(model.urdf)
    for role in ("visual", "collision"):
        for element in doc.getElementsByTagName(role):
            for mesh in element.getElementsByTagName("mesh"):
                uri = mesh.getAttribute("filename")
                try:
                    path = model.packages.resolve(uri, relative_to=model.path.parent)
                except ModelError:
                    continue
                if not uri or not path.is_file():
                    continue
                scale = tuple(float(x) for x in (mesh.getAttribute("scale") or "1 1 1").split())
                out.append(LinkMesh(_link_name(element), role, path.resolve(), scale))
    return out


_SAID = set()


def say_notes(model, stream=None):
    """Print each note of ``model`` once per process (on stderr); nothing where the
    environment sets ``WRISTDRAKE_NOTES=0`` (a sweep's workers: the sweep says them)."""
    if os.environ.get("WRISTDRAKE_NOTES") == "0":
        return
    for note in model.notes:
        if note not in _SAID:
            _SAID.add(note)
            print(NOTE_PREFIX + note, file=stream or sys.stderr, flush=True)


# Drake's words for geometry it cannot register: its message then names the geometry.
_GEOMETRY_WORDS = ("MakeConvexHull", "mesh", "Mesh", ".stl", ".dae", ".obj")


def add_model(parser, reference, *, packages=(), model_args=None):
    """Parse the model ``reference`` with the Drake ``parser``; the model instances.

    The package map of :func:`load_model` is added to the parser's; the notes of what
    was left out are printed once (:func:`say_notes`).

    Raises:
        ValueError: the model cannot be loaded (:class:`ModelError`) or Drake refuses
            it ("could not be parsed" for the file, "its geometry ..." for a mesh).
    """
    model = load_model(reference, packages=packages, model_args=model_args)
    model.packages.add_to(parser.package_map())
    try:
        if model.text is not None:
            instances = parser.AddModelsFromString(model.text, model.text_format)
        else:
            instances = parser.AddModels(file_name=str(model.path))
    except Exception as e:  # Drake raises RuntimeError with a long message
        first = _first_line(e).replace(f"<literal-string>.{model.text_format}", model.path.name)
        if any(w in first for w in _GEOMETRY_WORDS):
            raise ValueError(
                f"model {reference!r}: Drake cannot use its geometry: {first}"
            ) from None
        raise ValueError(f"model {reference!r} could not be parsed: {first}") from None
    say_notes(model)
    return instances
