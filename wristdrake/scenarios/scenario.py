"""Scenario files: one maneuver of the arm, loaded from YAML into dataclasses.

Every field is optional; the defaults are the paper's basic maneuver with the
coordinated wrist movement. A file's shape is declared once, by the dataclasses' types
and their fields' :func:`_shape` (the ``controller:`` block's from the config's schema,
:mod:`wristdrake.control.config`), and checked by one function (:func:`_read`) that builds them. A
file may hold one scenario or a set of named ones (:func:`load_scenario`). A malformed or
out-of-range file raises :class:`ScenarioError` (a ``ValueError``) whose message names
the field.
"""

import copy
import dataclasses
import math
import os
import re
import types
import typing
import unicodedata
from pathlib import Path

import numpy as np
import yaml

from wristdrake.control import config as params
from wristdrake.control.config import DEG
from wristdrake.control.resolved_rate import MAX_ABS_LIMIT

# The largest command component a scenario may hold (rad/s, m/s): far beyond any arm's
# rates (the controller scales it), and small enough that the analysis's ideal motion
# (products of the command with times and with itself) stays finite.
MAX_SCENARIO_TWIST = 1e100
# The most control steps a run may have: its log (about 0.5 kB a step) is kept in memory.
MAX_STEPS = 20_000_000


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the field and the value."""


# A number as a user writes it: ASCII digits, one optional sign, dot and exponent, or
# nan / inf / infinity (read as floats, left to the value's own range check).
_FLOAT_TEXT = re.compile(
    r"[-+]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|inf|infinity|nan)", re.I
)
_INT_TEXT = re.compile(r"[-+]?[0-9]+")


def parse_number(text, what, kind=float):
    """The number a user wrote as ``text`` (a command-line option, a path part), as
    ``kind`` (float or int): the one reader of numbers given as text.

    Python's own ``float`` and ``int`` also read ``1_0`` as 10 and non-ASCII digits
    (``int("\u0661\u0660")`` is 10); here those are refused. Surrounding blanks are
    allowed; ``nan`` and ``inf`` are floats, to be refused by the value's range check.

    >>> parse_number("1e-3", "--x"), parse_number(" -2 ", "--n", int)
    (0.001, -2)
    >>> parse_number("1_0", "--x")
    Traceback (most recent call last):
    ...
    ValueError: --x must be a number, got '1_0'

    Raises:
        ValueError: one line naming ``what`` and ``text``.
    """
    pattern, want = (_INT_TEXT, "a whole number") if kind is int else (_FLOAT_TEXT, "a number")
    if not (isinstance(text, str) and pattern.fullmatch(text.strip())):
        raise ValueError(f"{what} must be {want}, got {text!r}")
    try:
        return kind(text.strip())
    except ValueError:  # an int beyond Python's limit on the digits of an int
        raise ValueError(f"{what} must be {want} of at most 4300 digits") from None


def index_of(text):
    """The list index or joint number a path part or key names (``"3"``: 3), or None
    when ``text`` is not ASCII digits alone (``"1_0"``, ``"\u0663"``, ``" 3"``, ``"-1"``)."""
    if isinstance(text, str) and text.isascii() and text.isdigit() and len(text) <= 4300:
        return int(text)
    return None


class _ScenarioYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader reading numbers and booleans as YAML 1.2 (core schema) does.

    Booleans are ``true`` and ``false`` (also ``True``, ``TRUE``, ``False``,
    ``FALSE``); YAML 1.1's ``yes``, ``no``, ``on``, ``off`` are strings. YAML 1.1
    (PyYAML's default) reads ``1e-3``, ``1.0e9`` and ``1E3`` as strings (a float
    there needs a dot and a signed exponent), ``010`` as 8 and ``1:30`` as 90.
    Here ``1e-3``, ``1E3``, ``1.0e9``, ``.5``, ``-2.``, ``+3.5`` are floats,
    ``-2``, ``010`` (ten), ``0x1f`` and ``0o17`` ints; ``.inf`` and ``.nan`` stay
    floats (refused by the range checks); ``nan``, ``inf``, ``1:30``, ``1_000``
    and ``abc`` are strings (refused where a number is due).
    """


_INT_TAG = "tag:yaml.org,2002:int"
_FLOAT_TAG = "tag:yaml.org,2002:float"
_BOOL_TAG = "tag:yaml.org,2002:bool"
_ScenarioYamlLoader.yaml_implicit_resolvers = {
    first: [
        (tag, regexp) for tag, regexp in resolvers if tag not in (_INT_TAG, _FLOAT_TAG, _BOOL_TAG)
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_ScenarioYamlLoader.add_implicit_resolver(
    _BOOL_TAG, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
_ScenarioYamlLoader.add_implicit_resolver(
    _INT_TAG, re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"), list("-+0123456789")
)
_ScenarioYamlLoader.add_implicit_resolver(
    _FLOAT_TAG,
    re.compile(
        r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
                  |[-+]?[0-9]+[eE][-+]?[0-9]+
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _construct_int(loader, node):
    text = loader.construct_scalar(node)
    try:
        if text.startswith(("0o", "0x")):
            return int(text, 0)
        return int(text, 10)  # "010" is ten, not YAML 1.1's octal eight
    except ValueError:  # beyond Python's limit on the digits of an int
        raise yaml.constructor.ConstructorError(
            None, None, f"an integer of {len(text)} digits is too long", node.start_mark
        ) from None


_ScenarioYamlLoader.add_constructor(_INT_TAG, _construct_int)


class _DuplicateKey(yaml.constructor.ConstructorError):
    """A key twice in one mapping (YAML 1.2 requires unique keys; PyYAML keeps the last).
    ``4`` and ``"4"`` are two YAML keys: the scenario's check refuses them as one joint."""

    def __init__(self, key, first, second):
        super().__init__(None, None, f"key {key!r} appears twice", second)
        self.key, self.lines = key, (first.line + 1, second.line + 1)


def _construct_unique_mapping(loader, node, deep=False):
    if isinstance(node, yaml.MappingNode):
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue  # "<<: *base" merges, and may be overridden: not a duplicate
            key = loader.construct_object(key_node, deep=True)
            try:
                first = seen.setdefault(key, key_node.start_mark)
            except TypeError:  # an unhashable key: PyYAML's own error follows
                continue
            if first is not key_node.start_mark:
                raise _DuplicateKey(key, first, key_node.start_mark)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_ScenarioYamlLoader.construct_mapping = _construct_unique_mapping


def parse_yaml(text, what="scenario"):
    """The data of YAML text ``text`` read as YAML 1.2 (``{}`` for an empty or
    comment-only file): the one reader of scenario files and sweep specs.

    Raises:
        ScenarioError: the text is not valid YAML (``what`` and the line named).
    """
    try:
        raw = yaml.load(text, Loader=_ScenarioYamlLoader)
    except _DuplicateKey as e:
        first, second = e.lines
        raise ScenarioError(
            f"{what}: key {e.key!r} appears twice, at lines {first} and {second} "
            f"(YAML keys must be unique)"
        ) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ScenarioError(
            f"{what} is not valid YAML{where}: {getattr(e, 'problem', None) or e}"
        ) from None
    return {} if raw is None else raw


def _shape(default=dataclasses.MISSING, *, factory=dataclasses.MISSING, **shape):
    """A scenario field with what its file value must be, beyond its type (read by
    :func:`_read`): ``size`` (of a list), ``positive`` (every entry, or the number),
    ``choices``, ``range`` and ``unit`` (of a number), ``what`` (the phrase of the
    type's error, ``"a frame name"``), ``item`` (of one entry of a list of names),
    ``unique`` (a list of names: what a repeated one is), ``check`` (a function of
    (name, value) returning the value: a field of its own rules)."""
    return dataclasses.field(default=default, default_factory=factory, metadata=shape)


@dataclasses.dataclass
class CommandSegment:
    """A constant hand twist from ``start`` until the next segment starts."""

    start: float = 0.0  # s
    twist: list[float] = _shape(
        factory=lambda: [0.0] * 6, size=6
    )  # [wx, wy, wz] rad/s, [vx, vy, vz] m/s, hand axes


def _file_field(field, key, scale):
    """The ``controller:`` block's field of config field ``field``: its type as the
    file reads it and its default in the file's unit (a list: six entries)."""
    if field.name == "rate_limits":  # None: the model's
        return key, list[float] | None, _shape(None, size=6)
    default = field.default if scale == 1.0 else field.default / scale
    return key, type(default), _shape(default)


# The controller block, made from the config's schema (params.file_parameters()).
ControllerScenario = dataclasses.make_dataclass(
    "ControllerScenario",
    [_file_field(*p) for p in params.file_parameters()],
    namespace={"__module__": __name__},
)
ControllerScenario.__module__ = __name__
ControllerScenario.__doc__ = """The controller block of a scenario:
:class:`wristdrake.control.config.ControllerConfig` as the file spells it.

The same parameters under the file's keys and in its units (``coordination_band_deg`` in
degrees), with the config's defaults, made from the config's schema
(:func:`wristdrake.control.config.file_parameters`); the position limits and the integrator come
from the model and the scenario (:func:`controller_config` builds the config, and so
checks the values).
"""


@dataclasses.dataclass
class ArmScenario:
    """Which parts of the model are the arm (see :class:`wristdrake.arms.model.ArmSpec`)."""

    joints: list[str] | None = _shape(
        None, size=6, what="a list of 6 joint names", unique="joint"
    )  # six joint names, base to hand; None: found
    base_frame: str | None = _shape(None, what="a frame name")  # None: the first joint's parent
    hand_frame: str | None = _shape(None, what="a frame name")  # None: child body of joint 6
    tip_offset: list[float] | None = _shape(None, size=3)  # m, hand axes; None: probe_tip/origin

    def spec(self):
        """The :class:`wristdrake.arms.model.ArmSpec` of this block."""
        from wristdrake.arms.model import ArmSpec

        return ArmSpec(
            joints=tuple(self.joints) if self.joints is not None else None,
            base_frame=self.base_frame,
            hand_frame=self.hand_frame,
            tip_offset=tuple(self.tip_offset) if self.tip_offset is not None else None,
        )


PLANT_TYPES = ("kinematic", "dynamic")
INERTIA_SOURCES = ("model", "from_geometry")
# plant.density's range (kg/m^3): from foam to beyond the densest metal (osmium, 22,600).
DENSITY_RANGE = (1.0, 1e5)
# The dynamic plant's shortest step (s): a 0.5 s run then takes 5e4 plant steps a second.
MIN_PLANT_TIME_STEP = 1e-5
FEEDBACKS = ("desired", "measured")


@dataclasses.dataclass
class PlantScenario:
    """The arm's side of the diagram (see :func:`wristdrake.station.station.make_station`).

    ``kinematic``: the paper's kinematic simulation (the integrator's angles are the
    arm). ``dynamic``: a discrete MultibodyPlant with the model's inertias and
    gravity, each joint a PD servo (Drake's PD-controlled actuators, the model's
    effort limits) with gravity feed-forward, following the integrated rates.
    """

    type: str = _shape("kinematic", choices=PLANT_TYPES)
    # s, the dynamic plant's step (at most the control period)
    time_step: float = _shape(0.001, positive=True, unit="s")
    kp: list[float] | None = _shape(None, size=6, positive=True)  # N m/rad; None: from inertia
    kd: list[float] | None = _shape(None, size=6, positive=True)  # N m s/rad; None: as kp
    # desired | measured: the angles the controller reads
    feedback: str = _shape("desired", choices=FEEDBACKS)
    effort_limits: list[float] | None = _shape(None, size=6, positive=True)  # N m; the model's
    # model | from_geometry: massless links from their meshes
    inertia: str = _shape("model", choices=INERTIA_SOURCES)
    density: float | None = _shape(None, range=DENSITY_RANGE, unit="kg/m^3")  # from_geometry


@dataclasses.dataclass
class Scenario:
    """One maneuver: initial pose, operator command, controller and integrator."""

    name: str = ""  # free text, shown in reports
    duration: float = 8.0  # s
    initial_positions_deg: list[float] = _shape(
        factory=lambda: [0.0] * 6, size=6
    )  # deg, joints 1-6
    command: list[CommandSegment] = _shape(
        factory=lambda: [CommandSegment(0.0, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0])],
        what="a list of {start, twist} segments",
    )
    controller: ControllerScenario = dataclasses.field(default_factory=ControllerScenario)
    integrator: str = "ab2"  # ab2 | euler
    position_limits_deg: dict[int, list[float]] = _shape(
        factory=dict, check=lambda name, value: _read_limits(value, name)
    )  # joint number (1-6) -> [lower, upper] deg; overrides the model
    model: str = "package://wristdrake/arm.sdf"  # URL or file path: URDF, xacro or SDFormat
    packages: list[str] = _shape(
        factory=list, what="a list of folders (searched for package.xml)", item="a folder name"
    )  # folders searched for package.xml (relative to the scenario's folder)
    model_args: dict[str, str] = _shape(
        factory=dict, check=lambda name, value: _read_model_args(value, name)
    )  # xacro arguments of a xacro model: name -> value
    arm: ArmScenario = dataclasses.field(default_factory=ArmScenario)  # joints and frames
    plant: PlantScenario = dataclasses.field(default_factory=PlantScenario)  # arm simulation

    @property
    def initial_positions(self):
        """q_0 in radians."""
        return [x * DEG for x in self.initial_positions_deg]

    def command_segments(self):
        """[(start s, twist)] for :class:`wristdrake.simulation.command.TwistSchedule`."""
        return [(seg.start, list(seg.twist)) for seg in self.command]


def check_is_scenario(x, where):
    """``x`` when it is a :class:`Scenario`; else one line naming ``where`` and what was
    passed (a file name is to be loaded first, with :func:`load_scenario`).

    Raises:
        ScenarioError: ``x`` is not a Scenario.
    """
    if isinstance(x, Scenario):
        return x
    text = repr(x)
    shown = text if len(text) <= 80 else text[:77] + "..."
    if x is not None:
        what = type(x).__name__
        if isinstance(x, (str, os.PathLike)):
            what += "; load the file with load_scenario"
        shown += f" ({what})"
    raise ScenarioError(f"{where}: scenario must be a Scenario, got {shown}")


# A scenario set: one file of named scenarios, each ``common:`` with its own fields over it.
SET_KEYS = ("common", "scenarios")
_MEMBER_NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")


def split_member(path):
    """``(file, name)`` of ``path``: ``FILE#NAME`` is the scenario ``NAME`` of the set
    file ``FILE`` (when no file is called ``FILE#NAME``); any other path is ``(path,
    None)``."""
    text = str(path)
    if "#" in text and not Path(text).exists():
        file, _, name = text.rpartition("#")
        return Path(file), name
    return path, None


def set_names(raw):
    """The names of the scenario set ``raw`` (a file's data), or None when ``raw`` is one
    scenario (a mapping without ``scenarios:``)."""
    if not (isinstance(raw, dict) and "scenarios" in raw):
        return None
    for key in raw:
        if key not in SET_KEYS:
            raise ScenarioError(
                f"a scenario set has only the fields {', '.join(SET_KEYS)}; got {key!r}"
            )
    for key in SET_KEYS:
        if not isinstance(raw.get(key, {}), dict):
            raise ScenarioError(f"scenario set: {key} must be a mapping, got {_show(raw[key])}")
    if not raw["scenarios"]:
        raise ScenarioError("scenario set: scenarios is empty; give at least one")
    for name, fields in raw["scenarios"].items():
        if not (isinstance(name, str) and _MEMBER_NAME.match(name)):
            raise ScenarioError(
                f"scenario set: the name {_show(name)} must be letters, digits and _.+-"
            )
        if not isinstance(fields, dict):
            raise ScenarioError(f"scenario set: {name} must be a mapping of fields")
    # common: read by the scenario's own reader (types, names, shapes), so that a field of
    # a wrong type there is refused, named common.FIELD, even when every member overrides
    # it. Its ranges across fields are the members' (check_scenario, after the merge).
    _read_block("common", copy.deepcopy(raw.get("common", {})), Scenario)
    return list(raw["scenarios"])


def _merged(base, over):
    """``over`` over ``base``: mappings merged key by key, anything else replaced."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _member(raw, name, where):
    """The scenario ``name`` of the data ``raw`` of ``where`` (one scenario: ``name`` is
    None; a set: ``name`` one of its names)."""
    names = set_names(raw)
    if names is None:
        if name is not None:
            raise ScenarioError(
                f"{where} is one scenario, not a set of named ones; leave out #{name}"
            )
        return raw
    if name not in names:
        given = "no name" if name is None else f"no scenario {name!r}"
        raise ScenarioError(
            f"{where} holds the named scenarios {', '.join(names)} and {given}; "
            f"give one as FILE#NAME"
        )
    return _merged(raw.get("common", {}), raw["scenarios"][name])


def load_scenario(path=None, *, text=None, data=None, name=None):
    """Load and check a scenario from a YAML file (or from ``text``, or from ``data``).

    A file may also hold several named scenarios (a set: ``common:`` fields and
    ``scenarios:`` by name, each merged over ``common:``): ``name`` picks one, or the
    path names it as ``FILE#NAME`` (``examples/dead_band.yaml#dead_band_1e-3``).

    The file is read once (:func:`parse_yaml`: every decimal spelling of a
    number is a number, only ``true``/``false`` are booleans; an empty or
    comment-only file is ``{}``, every field optional) and made the dataclasses
    by one check driven by their types and their fields' shapes (:func:`_read`).
    ``data`` is a mapping already read (by :func:`parse_yaml`; not
    changed). A relative ``model:`` path and the relative folders of ``packages:``
    are taken from the scenario file's folder (from the working directory for
    ``text`` and ``data``); ``package://`` URLs and absolute paths are kept
    (:func:`paths_from`).

    Raises:
        ScenarioError: naming the field that is missing, unknown, malformed or
            out of range.
    """
    if path is not None:
        path, member = split_member(path)
        name = name if member is None else member
    if data is not None:
        raw = copy.deepcopy(data)
    elif text is None:
        p = Path(path)
        if p.is_dir():
            raise ScenarioError(f"scenario file {str(path)!r} is a folder")
        if p.exists() and not p.is_file():
            raise ScenarioError(
                f"scenario file {str(path)!r} is not a regular file (a device, a pipe or "
                f"a socket); give a YAML file"
            )
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(path)!r} does not exist")
        try:
            text = p.read_text()
        except (OSError, UnicodeDecodeError) as e:
            raise ScenarioError(
                f"scenario file {str(path)!r} cannot be read: {getattr(e, 'strerror', None) or e}"
            ) from None
    if data is None:
        raw = parse_yaml(text)
    where = "scenario" if path is None else f"scenario file {str(path)!r}"
    whole, raw = raw, _member(raw, name, where)
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario must be a mapping of fields, got {type(raw).__name__}")
    if path is not None:
        paths_from(Path(path).parent, raw)
    try:
        scenario = _read("scenario", raw, Scenario, {})
        check_scenario(scenario)
    except ScenarioError as e:
        if raw is whole:  # one scenario, not a member of a set
            raise
        raise ScenarioError(_from_common(whole, name, str(e))) from None
    return scenario


_MESSAGE_FIELD = re.compile(r"^([A-Za-z_]\w*)(?:(?:\.|: )([A-Za-z_]\w*))?")


def _from_common(whole, name, message):
    """``message`` (an error of the set member ``name`` of the set ``whole``), saying so
    when the field it names comes from ``common:`` (the member does not set it)."""
    m = _MESSAGE_FIELD.match(message)
    common, own = whole.get("common") or {}, whole["scenarios"][name]
    if m is None or m.group(1) not in common:
        return message
    key, sub = m.groups()
    if key in own:
        inner, mine = common[key], own[key]
        if not (sub and isinstance(inner, dict) and isinstance(mine, dict)):
            return message
        if sub not in inner or sub in mine:
            return message
    return f"{message} (from common:, which scenario {name} does not override)"


def paths_from(folder, raw):
    """Take the relative file paths of the scenario mapping ``raw`` (``model:``, the
    folders of ``packages:``) from ``folder``, in place; returns ``raw``."""
    if isinstance(raw.get("model"), str):
        raw["model"] = model_from(folder, raw["model"])
    if isinstance(raw.get("packages"), list):
        raw["packages"] = [
            model_from(folder, p) if isinstance(p, str) else p for p in raw["packages"]
        ]
    return raw


def model_from(folder, model):
    """``model`` (a URL or a file path) with a relative path taken from ``folder``
    (``~`` expanded; URLs kept)."""
    if "://" in model or not model or os.path.isabs(os.path.expanduser(model)):
        return os.path.expanduser(model) if "://" not in model else model
    return os.path.normpath(os.path.join(os.path.abspath(folder), model))


def _and(names):
    return ", ".join(names[:-1]) + " and " + names[-1] if len(names) > 1 else names[0]


def _read(name, value, tp, shape):
    """The file value ``value`` of field ``name`` as type ``tp`` (a scenario dataclass,
    a list, a number, a string, a flag), checked by its type and its ``shape`` (the
    field's :func:`_shape` metadata): the one check of a file's shape, so a file is read
    once and a malformed value is named in one line.

    Raises:
        ScenarioError: naming the field and the value.
    """
    if "check" in shape:
        return shape["check"](name, value)
    if isinstance(tp, types.UnionType):  # X | None: the field may be left null
        if value is None:
            return None
        (tp,) = (t for t in typing.get_args(tp) if t is not type(None))
    item = typing.get_args(tp)[0] if typing.get_origin(tp) is list else None
    if value is None and (dataclasses.is_dataclass(tp) or dataclasses.is_dataclass(item)):
        raise ScenarioError(f"{name} is empty (null); leave the field out for its defaults")
    if dataclasses.is_dataclass(tp):
        return _read_block(name, value, tp)
    what = shape.get("what")
    if item is not None and dataclasses.is_dataclass(item):
        if not isinstance(value, list):
            raise ScenarioError(f"{name} must be {what}, got {_show(value)}")
        return [_read_block(f"{name}[{i}]", v, item, listed=True) for i, v in enumerate(value)]
    if item is float:
        _check_number_list(name, value, shape["size"])
        for i, x in enumerate(value):
            if shape.get("positive") and not x > 0:
                raise ScenarioError(f"{name}[{i}] must be positive, got {x!r}")
        return [float(x) for x in value]
    if item is str:
        size = shape.get("size")
        if not isinstance(value, list) or (size is not None and len(value) != size):
            raise ScenarioError(f"{name} must be {what}, got {_show(value)}")
        for i, x in enumerate(value):
            if not (isinstance(x, str) and x.strip()):
                raise ScenarioError(
                    f"{name}[{i}] must be {shape['item']}, got {_show(x)}"
                    if "item" in shape
                    else f"{name} must be {what}, got {_show(value)}"
                )
            check_text(f"{name}[{i}]", x)
        if "unique" in shape and len(set(value)) != len(value):
            raise ScenarioError(f"{name} names a {shape['unique']} twice: {value!r}")
        return list(value)
    if "choices" in shape:
        if not (isinstance(value, str) and value in shape["choices"]):
            raise ScenarioError(
                f"{name} must be one of {', '.join(shape['choices'])}; got {_show(value)}"
            )
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{name} must be {what or 'a string'}, got {_show(value)}")
        return check_text(name, value)
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{name} must be true or false, got {_show(value)}")
        return value
    if "range" in shape:
        lo, hi = shape["range"]
        if not (params.is_finite_number(value) and lo <= value <= hi):
            raise ScenarioError(
                f"{name} must be a number in [{lo:g}, {hi:g}] ({shape['unit']}), got {_show(value)}"
            )
    elif shape.get("positive"):
        if not (params.is_finite_number(value) and value > 0):
            raise ScenarioError(
                f"{name} must be a positive number ({shape['unit']}), got {_show(value)}"
            )
    _check_scalar(name, value)
    return float(value)


def _read_block(name, value, schema, *, listed=False):
    """The dataclass ``schema`` from the mapping ``value`` (its fields read by
    :func:`_read`; those left out keep their defaults)."""
    fields = {f.name: f for f in dataclasses.fields(schema)}
    known = list(fields)
    if not isinstance(value, dict):
        raise ScenarioError(
            f"{name} must be a mapping with {_and(known)}"
            if listed
            else f"{name} must be a mapping of fields ({', '.join(known)})"
        )
    for key in value:
        if key not in fields:
            known = ", ".join(sorted(known))
            raise ScenarioError(
                f"{name} has unknown field {key!r}; known: {known}"
                if listed
                else f"unknown {name} field {key!r}; known: {known}"
            )
    prefix = "" if name == "scenario" else f"{name}."
    hints = typing.get_type_hints(schema)
    return schema(
        **{
            key: _read(f"{prefix}{key}", v, hints[key], fields[key].metadata)
            for key, v in value.items()
        }
    )


def _read_limits(limits, name="position_limits_deg"):
    """``position_limits_deg:``, a mapping of joint numbers 1-6 (or their text) to
    [lower, upper] deg, with int keys."""
    if limits is None:
        raise ScenarioError(f"{name} is empty (null); leave the field out for its defaults")
    if not isinstance(limits, dict):
        raise ScenarioError(f"{name} must map joint numbers 1-6 to [lower, upper]")
    joints = {}
    for key, value in limits.items():
        # A bool is an int in Python (true == 1): refuse it before the range test.
        text = key.strip() if isinstance(key, str) else None
        number = key if text is None or index_of(text) is None else index_of(text)
        if isinstance(number, bool) or not (isinstance(number, int) and 1 <= number <= 6):
            raise ScenarioError(f"{name}: joint {_show(key)} is not a joint number 1-6")
        if number in joints:
            raise ScenarioError(f"{name}: joint {number} is given twice")
        _check_number_list(f"{name}.{number}", value, 2)
        joints[number] = [float(x) for x in value]
    return joints


def _read_model_args(args, name="model_args"):
    """``model_args:``, a mapping of names to scalars, made the text xacro reads."""
    if not isinstance(args, dict):
        raise ScenarioError(
            f"{name} must be a mapping of xacro argument names to values, got {_show(args)}"
        )
    for key, value in args.items():
        if not isinstance(key, str) or not key:
            raise ScenarioError(f"{name}: argument name {_show(key)} must be a name")
        check_text(f"{name}: argument name", key)
        if isinstance(value, (dict, list)) or value is None or _too_large(value):
            raise ScenarioError(
                f"{name}.{key} must be a string, a number or true/false, got {_show(value)}"
            )
        if isinstance(value, str):
            check_text(f"{name}.{key}", value)
    from wristdrake.arms.model_files import xacro_value

    return {k: xacro_value(v) for k, v in args.items()}


def check_text(name, value):
    """``value``, a text field of a scenario file, if it can be written where the
    scenario goes (a report, a CSV, a JSON file, a terminal): encodable as UTF-8 (no lone
    surrogate such as YAML's ``"\\ud800"``), one line and free of control characters
    (NUL, newline, ESC, ...: Unicode's categories Cc, and Zl and Zp, its line and
    paragraph separators); else a :class:`ScenarioError` naming the field.
    """
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as e:
        raise ScenarioError(
            f"{name} must be text that UTF-8 can encode, got {value!r} "
            f"({value[e.start]!r} at index {e.start})"
        ) from None
    for i, c in enumerate(value):
        if unicodedata.category(c) in ("Cc", "Zl", "Zp"):
            raise ScenarioError(
                f"{name} must hold no control character or line break, got {value!r} "
                f"({c!r} at index {i})"
            )
    return value


def _too_large(x):
    """An int beyond the range of a float (``float(x)`` would overflow)."""
    return isinstance(x, int) and x.bit_length() > 1024


def _show(x):
    """``repr(x)``, or a short description of an int too long to print."""
    if isinstance(x, int) and not isinstance(x, bool) and x.bit_length() > 128:
        return f"an integer of {x.bit_length()} bits"
    return repr(x)


def _check_scalar(name, x):
    """A number (not a bool, not text); nan and inf are left to the range checks."""
    if not params.is_number(x):
        raise ScenarioError(f"{name} must be a number, got {x!r}")
    if _too_large(x):
        raise ScenarioError(f"{name} must be a finite number, got {_show(x)}")


def _check_number_list(name, value, n):
    if not isinstance(value, list):
        raise ScenarioError(f"{name} must be a list of {n} numbers, got {_show(value)}")
    if len(value) != n:
        raise ScenarioError(f"{name} must have {n} entries, got {len(value)}")
    for i, x in enumerate(value):
        if not params.is_finite_number(x):
            raise ScenarioError(f"{name}[{i}] must be a finite number, got {_show(x)}")


def _check_gains(name, value):
    """None, or six finite positive numbers (a list, tuple or 1-D array)."""
    if value is None:
        return
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{name} must be a list of 6 numbers, got {_show(value)}")
    if len(value) != 6:
        raise ScenarioError(f"{name} must have 6 entries, got {len(value)}")
    for i, x in enumerate(value):
        if not (params.is_finite_number(x) and x > 0):
            raise ScenarioError(f"{name}[{i}] must be a finite positive number, got {_show(x)}")


def check_scenario(s):
    """Range checks of a loaded scenario; raises :class:`ScenarioError` (also for
    something that is not a :class:`Scenario`, :func:`check_is_scenario`)."""
    check_is_scenario(s, "check_scenario")
    if not (math.isfinite(s.duration) and s.duration > 0):
        raise ScenarioError(f"duration must be positive (s), got {s.duration!r}")
    # The controller's values (and the integrator's name): its config's checks, no config
    # built (the run builds it once, with the model's limits).
    check_controller(s)
    period = s.controller.period
    if s.duration < period * (1 - 1e-9):
        raise ScenarioError(
            f"duration {s.duration!r} s is shorter than one control period "
            f"(controller.period = {period!r} s)"
        )
    if s.duration / period > MAX_STEPS:
        raise ScenarioError(
            f"duration {s.duration!r} s is {s.duration / period:.3g} control "
            f"steps at controller.period = {period!r} s; at most {MAX_STEPS} "
            f"(the log is kept in memory)"
        )
    if not s.command:
        raise ScenarioError("command must have at least one segment")
    starts = [seg.start for seg in s.command]
    for i, t in enumerate(starts):
        if not (math.isfinite(t) and t >= 0):
            raise ScenarioError(f"command[{i}].start must be >= 0 s, got {t!r}")
        if i and t < starts[i - 1]:
            raise ScenarioError(f"command[{i}].start {t!r} is before command[{i - 1}].start")
    for i, seg in enumerate(s.command):
        if len(seg.twist) != 6 or not all(math.isfinite(x) for x in seg.twist):
            raise ScenarioError(f"command[{i}].twist must be 6 finite numbers, got {seg.twist!r}")
        for k, x in enumerate(seg.twist):
            if abs(x) > MAX_SCENARIO_TWIST:
                raise ScenarioError(
                    f"command[{i}].twist[{k}] = {x!r} is beyond +-{MAX_SCENARIO_TWIST:g} (rad/s, "
                    "m/s): a run's ideal motion could not be computed (the controller itself "
                    "scales any finite command)"
                )
    most_deg = math.degrees(MAX_ABS_LIMIT)
    for key, (lo, hi) in s.position_limits_deg.items():
        if not lo < hi:
            raise ScenarioError(
                f"position_limits_deg.{key}: lower {lo!r} must be below upper {hi!r}"
            )
        if not (abs(lo) <= most_deg and abs(hi) <= most_deg):
            raise ScenarioError(
                f"position_limits_deg.{key}: [{lo!r}, {hi!r}] deg must lie within "
                f"+-{most_deg:.1f} deg (+-{MAX_ABS_LIMIT:g} rad)"
            )
    for i, folder in enumerate(s.packages):
        p = Path(os.path.expanduser(folder))
        if not p.is_dir():
            what = "is not a folder" if p.exists() else "does not exist"
            raise ScenarioError(f"packages[{i}]: {folder!r} {what}")
    if s.plant.type not in PLANT_TYPES:
        raise ScenarioError(
            f"plant.type must be one of {', '.join(PLANT_TYPES)}; got {s.plant.type!r}"
        )
    if s.plant.feedback not in FEEDBACKS:
        raise ScenarioError(
            f"plant.feedback must be one of {', '.join(FEEDBACKS)}; got {s.plant.feedback!r}"
        )
    for field in ("kp", "kd"):  # as set from Python too (the loader checks the file's)
        _check_gains(f"plant.{field}", getattr(s.plant, field))
    if s.plant.type == "dynamic" and not (
        math.isfinite(s.plant.time_step)
        and MIN_PLANT_TIME_STEP <= s.plant.time_step <= s.controller.period * (1 + 1e-12)
    ):
        raise ScenarioError(
            f"plant.time_step must be in [{MIN_PLANT_TIME_STEP:g}, "
            f"controller.period = {s.controller.period!r}] s, got "
            f"{s.plant.time_step!r}"
        )
    if s.plant.inertia not in INERTIA_SOURCES:
        raise ScenarioError(
            f"plant.inertia must be one of {', '.join(INERTIA_SOURCES)}; got {s.plant.inertia!r}"
        )
    if s.plant.effort_limits is not None and not (
        len(s.plant.effort_limits) == 6
        and all(math.isfinite(x) and x > 0 for x in s.plant.effort_limits)
    ):
        raise ScenarioError(
            f"plant.effort_limits must be 6 positive numbers (N m), got {s.plant.effort_limits!r}"
        )
    if (s.plant.inertia == "from_geometry") != (s.plant.density is not None):
        raise ScenarioError(
            "plant.inertia: from_geometry needs plant.density (kg/m^3), and plant.density "
            "applies only with inertia: from_geometry"
        )
    if s.plant.density is not None and not (
        DENSITY_RANGE[0] <= s.plant.density <= DENSITY_RANGE[1]
    ):
        raise ScenarioError(
            f"plant.density must be a number in [{DENSITY_RANGE[0]:g}, "
            f"{DENSITY_RANGE[1]:g}] (kg/m^3), got {s.plant.density!r}"
        )
    if s.plant.type == "kinematic":
        defaults = PlantScenario()
        for field in ("time_step", "kp", "kd", "feedback", "effort_limits", "inertia", "density"):
            value, default = getattr(s.plant, field), getattr(defaults, field)
            # kp and kd may be arrays (set from Python): compared to None, not elementwise
            if (value is not None) if field in ("kp", "kd") else value != default:
                raise ScenarioError(
                    f"plant.{field} applies only to plant type dynamic (this plant is kinematic)"
                )


def controller_config(s, *, lower, upper, rate_limits, arm=None):
    """The :class:`~wristdrake.control.config.ControllerConfig` of scenario ``s``.

    ``lower``, ``upper`` (rad) and ``rate_limits`` (rad/s) are the model's; the
    scenario's overrides win.

    Raises:
        ScenarioError: a value the config refuses, named as the file names it.
    """
    values = _config_values(s, lower, upper, rate_limits, arm)
    try:
        return params.ControllerConfig(**values)
    except params.ParameterError as e:
        raise _controller_error(s, e) from None


def check_controller(s):
    """The checks of scenario ``s``'s controller block that :func:`controller_config` makes
    (with the paper arm's limits), without building a config: the run builds it once,
    with the model's limits.

    Raises:
        ScenarioError: a value the config refuses, named as the file names it.
    """
    values = _config_values(s, [-math.pi] * 6, [math.pi] * 6, [1.0] * 6, None)
    try:
        params.check_parameters(**values)
    except params.ParameterError as e:
        raise _controller_error(s, e) from None


def _config_values(s, lower, upper, rate_limits, arm):
    """The ControllerConfig's keyword arguments of scenario ``s`` (SI units)."""
    c = s.controller
    values = {f.name: getattr(c, key) for f, key, _ in params.file_parameters()}
    for f, _, scale in params.file_parameters():
        if scale != 1.0 and params.is_number(values[f.name]):
            values[f.name] = values[f.name] * scale
    values["rate_limits"] = tuple(c.rate_limits if c.rate_limits is not None else rate_limits)
    values.update(position_lower=tuple(lower), position_upper=tuple(upper), integrator=s.integrator)
    if arm is not None:
        values["arm"] = arm
    return values


def _controller_error(s, e):
    """The ScenarioError of ParameterError ``e`` of scenario ``s``, named as the file names it."""
    if e.field == "integrator":  # the scenario's own field
        return ScenarioError(str(e))
    files = {f.name: (key, scale) for f, key, scale in params.file_parameters()}
    key, scale = files.get(e.field, (None, 1.0))
    if scale != 1.0:  # in the file's unit: degrees
        field = next(f for f in params.PARAMETERS if f.name == e.field)
        return ScenarioError(
            f"controller.{key} must be {field.metadata['check'].words(scale)} (deg), "
            f"got {getattr(s.controller, key)!r}"
        )
    return ScenarioError(f"controller: {e}")


def apply_limit_overrides(s, lower, upper):
    """The model's limits (rad) with the scenario's ``position_limits_deg`` applied."""
    lower, upper = list(lower), list(upper)
    for key, (lo, hi) in s.position_limits_deg.items():
        lower[int(key) - 1] = lo * DEG
        upper[int(key) - 1] = hi * DEG
    return lower, upper
