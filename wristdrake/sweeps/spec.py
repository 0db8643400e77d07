"""A sweep spec: the base scenario, the controllers and the axes, checked; each sample's scenario.

A sweep spec names a base scenario, the controllers to run (names as in
``wristdrake compare``) and axes: scenario field paths with the values they take,
as a full grid or as random samples drawn with a seed::

    base: ../basic_coordinated.yaml   # a scenario file (relative to the spec) or a mapping
    controllers: [coordinated, drake_diffik]
    samples: 1000                     # random samples; omit for the full grid
    seed: 1
    axes:
      initial_positions_deg.5: {uniform: [-180, 180]}
      command.0.twist.0: {values: [0.1, 0.3, 0.5]}
      controller.dead_band: {linspace: [1.0e-5, 1.0e-3, 4]}

Every sample runs every controller; a run is one (sample, controller) pair. The
samples are drawn up front in the client (one ``numpy.random.Generator`` seeded
with ``seed``, axis after axis in the spec's order), so sample ``i`` is the same
whatever the number of workers or the order in which runs finish.

Besides the scenario's own fields (see :mod:`wristdrake.scenarios.scenario`), a command
segment has two derived axes: ``command.N.direction_deg`` turns the X-Y part of
the segment's angular velocity (hand axes) to the angle phi from X6 toward Y6,
its magnitude kept, and ``command.N.scale`` multiplies the segment's twist.
"""

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import typing
from pathlib import Path

import numpy as np

from wristdrake.arms import model_files
from wristdrake.control import config as params
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation.controllers import CONTROLLERS

SPEC_KEYS = ("name", "base", "controllers", "samples", "seed", "axes")
AXIS_KINDS = ("values", "uniform", "linspace")
DERIVED_COMMAND_AXES = ("direction_deg", "scale")
# Axis paths of blocks being added to the scenario, accepted before the scenario has them:
# a run that sets one fails with the scenario's own one-line error (kept in its row).
PENDING_AXES = {"plant.type": str}
# Fields each run's controller name sets (controllers.set_method): an axis on one would be
# overwritten, so its column would record a value the run did not use.
CONTROLLER_SET_AXES = ("controller.method",)
MAX_SAMPLES = 10_000_000  # samples (grid points or random draws) in one sweep


class SpecError(ValueError):
    """A sweep spec that cannot run; the message names the field and the value."""


@dataclasses.dataclass(frozen=True)
class Axis:
    """One axis of a sweep.

    Attributes:
        path: the scenario field path (``initial_positions_deg.5``), also the column name.
        kind: ``values``, ``uniform`` or ``linspace``.
        values: the values (``values``, ``linspace``) or the range [low, high] (``uniform``).
        dtype: ``float64``, ``bool`` or ``string`` (the column's type).
    """

    path: str
    kind: str
    values: tuple
    dtype: str

    def grid_values(self):
        """The values this axis takes in a grid."""
        return self.values


@dataclasses.dataclass(frozen=True)
class Spec:
    """A validated sweep spec (see the module docstring).

    Attributes:
        base: the base scenario as a mapping (plain data), as it runs: a relative
            ``model`` taken from the base file's folder (a mapping's: the spec's).
        controllers: controller names, in the spec's order.
        axes: the axes, in the spec's order.
        samples: random samples, or None for the full grid.
        seed: the random generator's seed.
        name: free text.
        hash: SHA-256 of the spec's content as written (base mapping included, model
            paths as spelled), hex.
        models: {model: SHA-256 of what its runs read} for the base's model and every
            value of a ``model`` axis (:attr:`wristdrake.arms.model_files.ModelFile.digest`:
            the model's content, its includes and meshes as loaded; a model that cannot
            be loaded: its error), so that ``--resume`` refuses a folder whose runs
            read other files behind the same paths.
    """

    base: dict
    controllers: tuple
    axes: tuple
    samples: int | None
    seed: int
    name: str
    hash: str
    models: dict = dataclasses.field(default_factory=dict)

    @property
    def num_samples(self):
        """Samples in the sweep (grid points or random draws)."""
        if self.samples is not None:
            return self.samples
        return math.prod(len(a.values) for a in self.axes)

    def sample_values(self):
        """[{path: value}] for every sample, in order (drawn with the seed)."""
        if self.samples is None:
            grid = itertools.product(*(a.grid_values() for a in self.axes))
            return [dict(zip((a.path for a in self.axes), point)) for point in grid]
        rng = np.random.default_rng(self.seed)
        columns = {}
        for a in self.axes:
            if a.kind == "uniform":
                columns[a.path] = [
                    float(x) for x in rng.uniform(a.values[0], a.values[1], size=self.samples)
                ]
            else:
                idx = rng.integers(0, len(a.values), size=self.samples)
                columns[a.path] = [a.values[int(i)] for i in idx]
        return [{p: columns[p][i] for p in columns} for i in range(self.samples)]


# ----------------------------------------------------------------------------- spec


def load_spec(path=None, *, text=None, base_dir=None, package_paths=()):
    """Load and check a sweep spec from a YAML file (or from ``text``).

    Args:
        path: the spec file (read as YAML 1.2, as scenario files are); a ``base`` file
            name and a relative ``model`` axis value are taken from its folder.
        text: the spec as YAML text instead of a file.
        base_dir: folder for a relative ``base`` when ``text`` is given (default: cwd).
        package_paths: folders added to the base's ``packages`` (``--package-path``).

    Raises:
        SpecError: naming the field that is missing, unknown, malformed or out of range.
    """
    if text is None:
        p = Path(path)
        if p.exists() and not p.is_file():
            what = "a folder" if p.is_dir() else "not a regular file (a device, a pipe or a socket)"
            raise SpecError(f"sweep spec file {str(path)!r} is {what}; give a YAML file")
        if not p.is_file():
            raise SpecError(f"sweep spec file {str(path)!r} does not exist")
        text = p.read_text()
        base_dir = p.resolve().parent
    base_dir = Path(base_dir).resolve() if base_dir is not None else Path.cwd()
    try:
        raw = scen.parse_yaml(text, "sweep spec")  # YAML 1.2, as scenario files are read
    except scen.ScenarioError as e:
        raise SpecError(str(e)) from None
    if not isinstance(raw, dict):
        raise SpecError("sweep spec must be a mapping with base, controllers and axes")
    for key in raw:
        if key not in SPEC_KEYS:
            raise SpecError(f"unknown sweep spec field {key!r}; known: {', '.join(SPEC_KEYS)}")
    base_written, base_raw, base = _load_base(raw.get("base"), base_dir)
    if package_paths:
        from wristdrake.arms import model_files

        try:
            extra = [str(model_files.check_folder(p, "--package-path")) for p in package_paths]
        except ValueError as e:
            raise SpecError(str(e)) from None
        base_raw["packages"] = list(base_raw.get("packages") or []) + extra
    controllers = _check_controllers(raw.get("controllers"))
    samples = raw.get("samples")
    if samples is not None and not (isinstance(samples, int) and not isinstance(samples, bool)):
        raise SpecError(f"samples must be a whole number of random samples, got {samples!r}")
    if samples is not None and samples <= 0:
        raise SpecError(f"samples must be positive, got {samples!r}")
    if samples is not None and samples > MAX_SAMPLES:
        raise SpecError(f"samples must be at most {MAX_SAMPLES}, got {samples!r}")
    seed = raw.get("seed", 0)
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        raise SpecError(f"seed must be a non-negative whole number, got {seed!r}")
    name = raw.get("name", "")
    if not isinstance(name, str):
        raise SpecError(f"name must be a string, got {name!r}")
    try:
        scen.check_text("name", name)  # as a scenario's name: it goes into the files
    except scen.ScenarioError as e:
        raise SpecError(str(e)) from None
    axes_raw = raw.get("axes")
    if axes_raw is None:
        axes_raw = {}
    if not isinstance(axes_raw, dict):
        raise SpecError("axes must map scenario field paths to {values|uniform|linspace: ...}")
    axes = tuple(
        _check_axis(str(p), v, base, random=samples is not None, folder=base_dir)
        for p, v in axes_raw.items()
    )
    spelled = {}
    for a in axes:  # initial_positions_deg.5 and initial_positions_deg.05: one field
        canonical = ".".join(
            part if scen.index_of(part) is None else str(scen.index_of(part))
            for part in a.path.split(".")
        )
        if canonical in spelled:
            raise SpecError(
                f"axes.{spelled[canonical]} and axes.{a.path} are one field "
                f"({canonical}): give it one axis"
            )
        spelled[canonical] = a.path
    if samples is None and math.prod(len(a.values) for a in axes) > MAX_SAMPLES:
        raise SpecError(
            f"the grid has {math.prod(len(a.values) for a in axes)} points, more "
            f"than {MAX_SAMPLES}; use samples: N for random sampling"
        )
    for a in axes:
        _check_axis_values(a, base_raw)
    # The content as written (relative model paths as the files spell them), so a
    # sweep folder moved with its files keeps its hash.
    written = [
        list(axes_raw[a.path]["values"]) if a.path == "model" else list(a.values) for a in axes
    ]
    content = {
        "base": base_written,
        "controllers": list(controllers),
        "samples": samples,
        "seed": seed,
        "axes": [[a.path, a.kind, w] for a, w in zip(axes, written)],
    }
    digest = hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()
    return Spec(
        base=base_raw,
        controllers=controllers,
        axes=axes,
        samples=samples,
        seed=seed,
        name=name,
        hash=digest,
        models=model_digests(base_raw, axes),
    )


def model_digests(base_raw, axes):
    """{model: digest} of the models the runs read (see :attr:`Spec.models`)."""
    models = [a.values for a in axes if a.path == "model"]
    names = list(models[0]) if models else [base_raw.get("model", scen.Scenario().model)]
    out = {}
    for m in names:
        try:
            out[m] = model_files.load_model(
                m,
                packages=base_raw.get("packages") or (),
                model_args=base_raw.get("model_args") or None,
            ).digest
        except ValueError as e:  # its runs fail with this error (kept in their rows)
            out[m] = f"error: {_first_line(e)}"
    return out


def say_model_notes(spec):
    """Print, once, what the sweep's models leave out (:func:`wristdrake.arms.say_notes`)."""
    for m, digest in spec.models.items():
        if not digest.startswith("error:"):
            model_files.say_notes(
                model_files.load_model(
                    m,
                    packages=spec.base.get("packages") or (),
                    model_args=spec.base.get("model_args") or None,
                )
            )


def _load_base(value, base_dir):
    """(mapping as written, mapping to run, Scenario) of the spec's ``base``.

    A base file is read as a scenario file is (:func:`wristdrake.scenarios.scenario.parse_yaml`)
    and its relative ``model:`` taken from its folder; a mapping's from the spec's
    folder ``base_dir``. The mapping to run is the one checked.
    """
    if value is None:
        raise SpecError("base is missing: name a scenario file or give a scenario mapping")
    if isinstance(value, str):
        path = Path(value)
        if not path.is_absolute():
            path = base_dir / path
        if path.exists() and not path.is_file():
            what = "a folder" if path.is_dir() else "not a regular file"
            raise SpecError(f"base: scenario file {str(path)!r} is {what}; give a YAML file")
        if not path.is_file():
            raise SpecError(f"base: scenario file {str(path)!r} does not exist")
        where, folder = f"base {value!r}", path.parent
        try:
            written = scen.parse_yaml(path.read_text())
        except (OSError, UnicodeDecodeError, ValueError) as e:
            raise SpecError(f"{where}: {getattr(e, 'strerror', None) or _first_line(e)}") from None
    elif isinstance(value, dict):
        where, folder, written = "base", base_dir, copy.deepcopy(value)
    else:
        raise SpecError(f"base must be a scenario file name or a mapping, got {value!r}")
    raw = copy.deepcopy(written)
    if isinstance(raw, dict):
        scen.paths_from(folder, raw)
    try:
        scenario = scen.load_scenario(data=raw)
    except ValueError as e:
        raise SpecError(f"{where}: {_first_line(e)}") from None
    return written, raw, scenario


def _check_controllers(value):
    if value is None:
        value = ["coordinated"]
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise SpecError(
            f"controllers must be a list of at least one of {', '.join(CONTROLLERS)}, got {value!r}"
        )
    for c in value:
        if c not in CONTROLLERS:
            raise SpecError(
                f"controllers: unknown controller {c!r}; known: {', '.join(CONTROLLERS)}"
            )
    if len(set(value)) != len(value):
        raise SpecError(f"controllers names a controller twice: {value!r}")
    return tuple(value)


def _check_axis(path, value, base, *, random, folder):
    """The :class:`Axis` of ``axes[path]``, its path checked against the Scenario schema;
    a relative file path of the ``model`` axis is taken from ``folder`` (the spec's)."""
    where = f"axes.{path}"
    if path in CONTROLLER_SET_AXES:
        raise SpecError(
            f"{where}: the controllers list chooses the method of each run; "
            f"list the controllers instead of varying {path}"
        )
    leaf = field_type(path, base)
    if not (isinstance(value, dict) and len(value) == 1 and next(iter(value)) in AXIS_KINDS):
        raise SpecError(
            f"{where} must be one of {{values: [...]}}, {{uniform: [low, high]}}, "
            f"{{linspace: [low, high, count]}}; got {value!r}"
        )
    kind, arg = next(iter(value.items()))
    if kind == "values":
        if not isinstance(arg, list):
            raise SpecError(f"{where}.values must be a list, got {arg!r}")
        if not arg:
            raise SpecError(f"{where}.values is empty: give at least one value")
        for i, x in enumerate(arg):
            ok = (
                params.is_finite_number(x)
                if leaf is float
                else isinstance(x, bool)
                if leaf is bool
                else isinstance(x, str)
            )
            if not ok:
                want = {float: "a finite number", bool: "true or false"}.get(leaf, "a string")
                raise SpecError(f"{where}.values[{i}] must be {want}, got {x!r}")
        values = tuple(float(x) if leaf is float else x for x in arg)
        if path == "model":
            values = tuple(scen.model_from(folder, x) for x in values)
    else:
        if leaf is not float:
            raise SpecError(f"{where}: {kind} needs a numeric field; {path} is not a number")
        n = 2 if kind == "uniform" else 3
        if not (isinstance(arg, list) and len(arg) == n):
            shape = "[low, high]" if kind == "uniform" else "[low, high, count]"
            raise SpecError(f"{where}.{kind} must be {shape}, got {arg!r}")
        lo, hi = arg[0], arg[1]
        for i, x in enumerate((lo, hi)):
            if not params.is_finite_number(x):
                raise SpecError(f"{where}.{kind}[{i}] must be a finite number, got {x!r}")
        if kind == "uniform":
            if not lo < hi:
                raise SpecError(
                    f"{where}.uniform: empty range [{lo!r}, {hi!r}]: low must be below high"
                )
            if not random:
                raise SpecError(
                    f"{where}.uniform needs random sampling: set samples: N (or "
                    f"use linspace for a grid)"
                )
            values = (float(lo), float(hi))
        else:
            count = arg[2]
            if not (isinstance(count, int) and not isinstance(count, bool)):
                raise SpecError(f"{where}.linspace count must be a whole number, got {count!r}")
            if count <= 0:
                raise SpecError(f"{where}.linspace count must be positive, got {count!r}")
            if count > 1 and not lo < hi:
                raise SpecError(
                    f"{where}.linspace: empty range [{lo!r}, {hi!r}]: low must be below high"
                )
            if count > MAX_SAMPLES:
                raise SpecError(f"{where}.linspace count must be at most {MAX_SAMPLES}")
            values = tuple(float(x) for x in np.linspace(lo, hi, count))
    dtype = {float: "float64", bool: "bool"}.get(leaf, "string")
    return Axis(path=path, kind=kind, values=values, dtype=dtype)


def _check_axis_values(axis, base_raw, most=200):
    """Each value of ``axis`` alone in the base scenario must load (ranges, names).

    Checks the values (at most ``most`` of them, spread over the list) or the
    ends of a ``uniform`` range; combinations are checked when they run.
    """
    if axis.path in PENDING_AXES:
        return
    values = axis.values
    if len(values) > most:
        values = [values[int(i)] for i in np.linspace(0, len(values) - 1, most)]
    for v in values:
        try:
            scen.load_scenario(data=scenario_mapping(base_raw, {axis.path: v}))
        except ValueError as e:
            raise SpecError(f"axes.{axis.path}: value {v!r}: {_first_line(e)}") from None


def _unwrap_optional(t):
    if typing.get_origin(t) is typing.Union:
        args = [a for a in typing.get_args(t) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return t


def field_type(path, base):
    """The Python type (float, str, bool) of the scenario field at ``path``.

    ``path`` names a field of :class:`wristdrake.scenarios.scenario.Scenario` with dots,
    list entries by their index (``command.0.twist.2``). List entries and map
    keys must exist in the ``base`` scenario.

    Raises:
        SpecError: naming the part of the path that does not exist.
    """
    where = f"axes.{path}"
    parts = path.split(".")
    if any(not p for p in parts):
        raise SpecError(f"{where}: malformed field path")
    known = {f.name for f in dataclasses.fields(scen.Scenario)}
    if path in PENDING_AXES and parts[0] not in known:
        return PENDING_AXES[path]
    typ, value = scen.Scenario, base
    for k, part in enumerate(parts):
        here = ".".join(parts[: k + 1])
        typ = _unwrap_optional(typ)
        if dataclasses.is_dataclass(typ):
            if typ is scen.CommandSegment and part in DERIVED_COMMAND_AXES and k == len(parts) - 1:
                if part == "direction_deg" and math.hypot(*value.twist[:2]) == 0.0:
                    raise SpecError(
                        f"{where}: the base command segment has no rotation about "
                        f"X6 or Y6 to turn (twist {value.twist!r})"
                    )
                return float
            names = [f.name for f in dataclasses.fields(typ)]
            if part not in names:
                extra = list(DERIVED_COMMAND_AXES) if typ is scen.CommandSegment else []
                raise SpecError(
                    f"{where}: unknown field {here!r}; known: {', '.join(names + extra)}"
                )
            typ = typing.get_type_hints(typ)[part]
            value = getattr(value, part)
            continue
        origin = typing.get_origin(typ)
        if origin is list:
            if value is None:
                raise SpecError(
                    f"{where}: {'.'.join(parts[:k])} is not set in the base "
                    f"scenario; set it there to vary one entry"
                )
            index = scen.index_of(part)
            if index is None or index >= len(value):
                raise SpecError(
                    f"{where}: {here!r} is not an entry of "
                    f"{'.'.join(parts[:k])} (indices 0-{len(value) - 1})"
                )
            typ, value = typing.get_args(typ)[0], value[index]
            continue
        if origin is dict:
            keys = {str(key): key for key in value}
            if part not in keys:
                raise SpecError(
                    f"{where}: {'.'.join(parts[:k])} has no entry {part!r} in the "
                    f"base scenario; set it there to vary it"
                )
            typ, value = typing.get_args(typ)[1], value[keys[part]]
            continue
        raise SpecError(
            f"{where}: {'.'.join(parts[:k])} is a single value, it has no field {part!r}"
        )
    typ = _unwrap_optional(typ)
    if typ is int:
        typ = float
    if typ not in (float, str, bool):
        raise SpecError(
            f"{where}: {path} is not a single value; name one entry of it (e.g. {path}.0)"
        )
    return typ


def _first_line(e):
    s = str(e).strip()
    return s.splitlines()[0] if s else type(e).__name__


# ---------------------------------------------------------------------- one sample


def _plain(value):
    """A scenario value as YAML data (dataclasses as mappings)."""
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {
            (k if scen.index_of(k) is None else scen.index_of(k)): _plain(v)
            for k, v in value.items()
        }
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


_DEFAULTS = {}  # repr(base) -> the filled-in base scenario, a few bases per process


def _defaults(base):
    """The ``base`` scenario with every field filled in, as YAML data: loaded once per
    base, not per run (a copy)."""
    key = repr(base)
    if key not in _DEFAULTS:
        if len(_DEFAULTS) >= 8:
            _DEFAULTS.clear()
        _DEFAULTS[key] = _plain(scen.load_scenario(data=base))
    return copy.deepcopy(_DEFAULTS[key])


def scenario_mapping(base, values):
    """The scenario mapping of one sample: ``base`` with every axis value set.

    Args:
        base: the base scenario's YAML mapping (not changed).
        values: {field path: value}; derived command axes are applied after the fields.

    Returns:
        A new mapping; fields the base file leaves out are filled from the defaults.
    """
    raw = copy.deepcopy(base)
    defaults = _defaults(base)
    derived = []
    for path, v in values.items():
        parts = path.split(".")
        if len(parts) == 3 and parts[0] == "command" and parts[2] in DERIVED_COMMAND_AXES:
            derived.append((scen.index_of(parts[1]), parts[2], v))
            continue
        _set(raw, defaults, parts, v)
    for index, what, v in derived:
        if "command" not in raw or raw["command"] is None:
            raw["command"] = copy.deepcopy(defaults["command"])
        segment = raw["command"][index]
        twist = list(segment.get("twist") or defaults["command"][index]["twist"])
        if what == "direction_deg":
            w = math.hypot(twist[0], twist[1])
            twist[0], twist[1] = w * math.cos(math.radians(v)), w * math.sin(math.radians(v))
        else:
            twist = [x * v for x in twist]
        segment["twist"] = twist
    return raw


def _key(container, part):
    if isinstance(container, list):
        return scen.index_of(part)
    for k in container:
        if str(k) == part:
            return k
    index = scen.index_of(part)
    return index if index is not None and container is not None else part


def _set(raw, defaults, parts, value):
    """Set ``raw`` at ``parts``, copying missing levels from ``defaults``."""
    node, dnode = raw, defaults
    for part in parts[:-1]:
        k = _key(node, part)
        dk = _key(dnode, part) if dnode is not None else k
        dchild = None
        if isinstance(dnode, dict) and dk in dnode:
            dchild = dnode[dk]
        elif isinstance(dnode, list) and isinstance(dk, int) and dk < len(dnode):
            dchild = dnode[dk]
        missing = (k not in node) if isinstance(node, dict) else (k >= len(node))
        if missing or node[k] is None:
            fill = copy.deepcopy(dchild) if isinstance(dchild, list) else {}
            if isinstance(node, dict):
                node[k] = fill
            else:
                node.extend([{}] * (k + 1 - len(node)))
                node[k] = fill
        node, dnode = node[k], dchild
    k = _key(node, parts[-1])
    if isinstance(node, list):
        node[k] = value
    else:
        node[k] = value
