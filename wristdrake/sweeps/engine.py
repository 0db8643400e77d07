"""``wristdrake sweep SPEC.yaml --out DIR``: many runs over the workspace, on Dask.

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
whatever the number of workers or the order in which runs finish. Runs go to
the Dask workers in batches; each finished batch is written to
``DIR/parts/`` (one Parquet file, written under a temporary name and renamed),
so a stopped sweep keeps every finished run and ``--resume`` skips them. At the
end the parts are combined into ``DIR/results.parquet`` (one row per run),
``DIR/summary.md`` (a table per controller) and the maps ``DIR/map_*.png``.

Besides the scenario's own fields (see :mod:`wristdrake.scenarios.scenario`), a command
segment has two derived axes: ``command.N.direction_deg`` turns the X-Y part of
the segment's angular velocity (hand axes) to the angle phi from X6 toward Y6,
its magnitude kept, and ``command.N.scale`` multiplies the segment's twist.
"""

import collections
import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os
import time
import typing
import uuid
from pathlib import Path

import numpy as np

from wristdrake.analysis import metrics as analysis
from wristdrake.arms import model_files
from wristdrake.control import config as params
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import controllers
from wristdrake.simulation import runner as simulation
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

# Scalar metrics of analysis.analyze() kept as columns (rate_reversals is summed).
METRIC_COLUMNS = (
    ("completed", "bool"),
    ("stopped_by_joint_limit", "bool"),
    ("progress", "float64"),
    ("lag_s", "float64"),
    ("path_deviation_m", "float64"),
    ("final_deviation_m", "float64"),
    ("max_error_m", "float64"),
    ("orientation_error_deg", "float64"),
    ("oscillation_time_s", "float64"),
    ("rate_reversals", "int64"),
    ("max_rate_ratio", "float64"),
    ("max_motion_ratio", "float64"),
    ("on_path", "bool"),
    ("late_s", "float64"),
    ("lag_at_ideal_s", "float64"),
    ("lag_bound_s", "float64"),
    ("lag_at_s", "float64"),
    ("lag_excess_s", "float64"),
    ("bound_completed", "bool"),
)
MAP_METRICS = (
    ("completed", "completion", "{:.0%}"),
    ("lag_s", "lag (s)", "{:.2f}"),
    ("path_deviation_m", "path deviation (mm)", "{:.1f}"),
)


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


def metric_values(metrics):
    """The :data:`METRIC_COLUMNS` of a run's :class:`~wristdrake.analysis.metrics.Metrics`:
    {column: value}, ``rate_reversals`` summed over the joints."""
    row = {}
    for name, _dtype in METRIC_COLUMNS:
        v = getattr(metrics, name)
        if name == "rate_reversals" and v is not None:
            v = int(sum(v))
        row[name] = v
    return row


def build_key(controller, scenario):
    """What a new simulation of (``controller``, ``scenario``) is built from: every
    scenario field but :data:`wristdrake.simulation.runner.RERUN_FIELDS`, the control period,
    and for a baseline (which takes no parameters after it is built) the whole
    controller block (its rate limits); for ours whether it logs the orientation
    deviation (:func:`wristdrake.simulation.runner.logs_tube`). Text, equal for runs one
    simulation can run."""
    fixed = {
        f.name: getattr(scenario, f.name)
        for f in dataclasses.fields(scen.Scenario)
        if f.name not in simulation.RERUN_FIELDS
    }
    block = (
        scenario.controller
        if controller not in controllers.OURS
        else (scenario.controller.period, simulation.logs_tube(scenario))
    )
    return repr((controller, block, sorted(fixed.items())))


SIMULATION_CACHE_SIZE = 12  # built simulations a process keeps (6 controllers x 2)


class SimulationCache:
    """Built simulations, reused for runs that differ only in what
    :func:`wristdrake.simulation.runner.run` changes without a rebuild (the start, the
    command, the controller's parameters, the duration). A build parses the model once
    (the station's :class:`~wristdrake.station.station.ArmModel`, from whose setup the
    controller is made); a run resolves the scenario from it without parsing again.

    Bounded: the least recently used simulation is dropped first. Thread-safe: a
    simulation is taken out while it runs, so two threads never share one (a second
    thread builds its own). A run that raises drops its simulation.

    Attributes:
        builds: simulations built so far; runs: runs made so far.
    """

    def __init__(self, size=SIMULATION_CACHE_SIZE):
        import threading

        self.size = size
        self.token = None
        self.builds = 0
        self.runs = 0
        self._lock = threading.Lock()
        self._sims = collections.OrderedDict()  # build key -> Simulation

    def clear(self, token=None):
        """Drop every simulation; ``token`` names what they are kept for."""
        with self._lock:
            self._sims.clear()
            self.token = token

    def run(self, controller, scenario):
        """The :class:`~wristdrake.simulation.runner.RunLog` of ``scenario`` with ``controller``
        (a name of :data:`wristdrake.simulation.CONTROLLERS`): bit for bit the log of a fresh
        build (:func:`wristdrake.apps.compare.run_pair`); its update times are not taken.
        ``scenario`` is not changed."""
        s = copy.deepcopy(scenario)
        controllers.set_method(controller, s)
        key = build_key(controller, s)
        with self._lock:
            sim = self._sims.pop(key, None)
        if sim is None:
            sim = simulation.make_simulation(
                s, controller=lambda setup: controllers.make_controller(controller, s, setup=setup)
            )
            with self._lock:
                self.builds += 1
        log = simulation.run(sim, s)
        with self._lock:
            self.runs += 1
            self._sims[key] = sim
            self._sims.move_to_end(key)
            while len(self._sims) > self.size:
                self._sims.popitem(last=False)
        return log


_CACHE = SimulationCache()


def process_cache(token=None):
    """This process's :class:`SimulationCache`, emptied when ``token`` (one per sweep:
    a model file may change between sweeps on the same workers) is another one's."""
    if token is not None and token != _CACHE.token:
        _CACHE.clear(token)
    return _CACHE


def run_unit(base, run, controller, values, *, cache=None):
    """One run: the row of (sample ``run``, ``controller``) with ``values`` set.

    The run reuses a simulation of ``cache`` (a :class:`SimulationCache`; default:
    :func:`process_cache`) when one fits. A run that cannot be set up or fails
    returns its row with the first line of the error in ``error`` and no metrics.
    """
    cache = process_cache() if cache is None else cache
    row = {"run": int(run), "controller": controller}
    row.update(values)
    start = time.perf_counter()
    try:
        scenario = scen.load_scenario(data=scenario_mapping(base, values))
        row.update(metric_values(analysis.analyze(cache.run(controller, scenario))))
        row["error"] = ""
    except Exception as e:  # a failed run is a row, not a failed sweep
        for name, _ in METRIC_COLUMNS:
            row[name] = None
        row["error"] = f"{type(e).__name__}: {_first_line(e)}"
    row["wall_s"] = time.perf_counter() - start
    return row


def run_batch(base, units, token=None):
    """Rows of ``units`` [(run, controller, values)], run in turn (one Dask task), with
    this process's simulations of the sweep ``token`` (:func:`process_cache`)."""
    cache = process_cache(token)
    return [run_unit(base, run, c, values, cache=cache) for run, c, values in units]


# ----------------------------------------------------------------- tables and files


def schema(spec):
    """The pyarrow schema of ``results.parquet`` for ``spec``."""
    import pyarrow as pa

    types = {
        "float64": pa.float64(),
        "bool": pa.bool_(),
        "string": pa.string(),
        "int64": pa.int64(),
    }
    fields = [pa.field("run", pa.int64()), pa.field("controller", pa.string())]
    fields += [pa.field(a.path, types[a.dtype]) for a in spec.axes]
    fields += [pa.field(n, types[t]) for n, t in METRIC_COLUMNS]
    fields += [pa.field("error", pa.string()), pa.field("wall_s", pa.float64())]
    return pa.schema(fields)


def _table(spec, rows):
    import pyarrow as pa

    sch = schema(spec)
    return pa.Table.from_pylist(rows, schema=sch)


def _write_atomic(table, path):
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def read_parts(spec, out):
    """Every finished row in ``out/parts`` (a pyarrow Table)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = sorted((Path(out) / "parts").glob("part-*.parquet"))
    tables = [pq.read_table(p, schema=schema(spec)) for p in parts]
    if not tables:
        return schema(spec).empty_table()
    return pa.concat_tables(tables)


def sorted_results(spec, table):
    """``table`` sorted by run, then controller in the spec's order, one row per run."""
    import pyarrow as pa

    order = {c: i for i, c in enumerate(spec.controllers)}
    runs = table.column("run").to_pylist()
    ctrls = table.column("controller").to_pylist()
    seen, keep = set(), []
    for i in sorted(range(len(runs)), key=lambda i: (runs[i], order.get(ctrls[i], 99))):
        if (runs[i], ctrls[i]) not in seen:  # a batch finished twice is kept once
            seen.add((runs[i], ctrls[i]))
            keep.append(i)
    return table.take(pa.array(keep, type=pa.int64()))


def prepare_out(spec, out, *, resume, create=True):
    """Check the output folder against ``spec``; create it and store the spec's hash.

    With ``create`` false, only check.

    Raises:
        SpecError: ``out`` holds another spec's results, or this spec's without
            ``resume``, or other files.
    """
    out = Path(out)
    stamp = out / "spec.json"
    if out.exists() and not out.is_dir():
        raise SpecError(f"--out {str(out)!r} is a file, not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not stamp.is_file():
            raise SpecError(
                f"--out {str(out)!r} is not empty and holds no sweep; choose an empty or new folder"
            )
        try:
            held = json.loads(stamp.read_text()).get("hash")
        except (ValueError, AttributeError):
            held = None
        if held != spec.hash:
            raise SpecError(
                f"--out {str(out)!r} holds the results of another sweep spec; choose another folder"
            )
        _check_models(out, json.loads(stamp.read_text()).get("models"), spec.models)
        if not resume and any((out / "parts").glob("part-*.parquet")):
            raise SpecError(
                f"--out {str(out)!r} holds results of this spec; pass --resume to "
                f"continue it or choose another folder"
            )
    if not create:
        return out
    (out / "parts").mkdir(parents=True, exist_ok=True)
    if not stamp.is_file():
        tmp = out / ".spec.json.tmp"
        tmp.write_text(
            json.dumps(
                {
                    "hash": spec.hash,
                    "models": spec.models,
                    "name": spec.name,
                    "controllers": list(spec.controllers),
                    "samples": spec.samples,
                    "seed": spec.seed,
                    "axes": [a.path for a in spec.axes],
                },
                indent=2,
            )
            + "\n"
        )
        os.replace(tmp, stamp)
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


def _check_models(out, held, now):
    """A SpecError unless the runs in ``out`` read the model files the spec reads now."""
    if held is None:
        raise SpecError(
            f"--out {str(out)!r} does not record what its runs' model files held (an "
            f"earlier version wrote it); choose another folder"
        )
    for model, digest in now.items():
        if held.get(model) != digest:
            raise SpecError(
                f"--out {str(out)!r} holds runs of model {model!r} as its files were then; "
                f"they have changed since (content {str(held.get(model))[:12]} then, "
                f"{digest[:12]} now): choose another folder, or restore the files to resume"
            )


# ---------------------------------------------------------------------- the sweep


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        total: runs in the sweep (within ``limit``).
        executed: runs executed now (the others were in the folder already).
        errors: rows with an error, in the whole table.
        wall_s: wall time of the runs executed now (s).
        files: files written.
        unfinished: runs whose task failed for good (their workers kept dying); a
            later ``--resume`` runs them again.
        failure: the first line of the last such failure ("" when none).
        held: rows in ``results.parquet`` now, this call's and those of earlier
            calls (with ``--resume`` after a longer ``--limit``, more than ``total``).
    """

    total: int
    executed: int
    errors: int
    wall_s: float
    files: tuple
    unfinished: int = 0
    failure: str = ""
    held: int = 0


def units_of(spec, limit=None):
    """[(run, controller, values)] of the sweep's first ``limit`` samples (all: None)."""
    samples = spec.sample_values()
    if limit is not None:
        samples = samples[:limit]
    return [(i, c, values) for i, values in enumerate(samples) for c in spec.controllers]


def batch_size(n_units, n_workers):
    """Runs per task: 16, or fewer for a small sweep (about 32 tasks per worker, at least
    1 run each), so that the workers finish together: the last task of one worker is
    short beside the whole."""
    return max(1, min(16, math.ceil(n_units / max(1, 32 * n_workers))))


def run_sweep(
    spec,
    out,
    client,
    *,
    resume=False,
    limit=None,
    progress=None,
    on_batch=None,
    retries=3,
    token=None,
):
    """Run ``spec`` on the Dask ``client``, write the results into ``out``.

    Args:
        spec: a :class:`Spec`.
        out: the output folder (see :func:`prepare_out`).
        client: a ``distributed.Client``.
        resume: continue the runs of the same spec already in ``out``.
        limit: run only the first ``limit`` samples (every controller each).
        progress: called with (done, total, errors) after each finished batch.
        on_batch: called with the number of finished batches (tests use it).
        retries: times a task that raised is tried again.
        token: names the simulations the workers keep for this sweep
            (:func:`process_cache`); default a new one (a model file may have changed
            since another sweep on the same workers). The bench passes the token of
            the warm-up task it ran on every worker.

    Returns:
        A :class:`SweepResult`.
    """
    from distributed import as_completed

    out = prepare_out(spec, out, resume=resume)
    units = units_of(spec, limit)
    held = read_parts(spec, out)
    done = set(zip(held.column("run").to_pylist(), held.column("controller").to_pylist()))
    todo = [u for u in units if (u[0], u[1]) not in done]
    total = len(units)
    finished = total - len(todo)
    errors = sum(1 for e in held.column("error").to_pylist() if e)
    lost = 0
    failure = ""
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    size = batch_size(len(todo), workers)
    batches = [todo[i : i + size] for i in range(0, len(todo), size)]
    start = time.perf_counter()
    if progress is not None:
        progress(finished, total, errors)
    if batches:
        [base] = client.scatter([spec.base], broadcast=True)
        token = token or uuid.uuid4().hex  # the workers' simulations are this sweep's
        futures = [
            client.submit(
                run_batch,
                base,
                b,
                token,
                retries=retries,
                pure=False,
                key=f"wristdrake-sweep-{uuid.uuid4().hex}",
            )
            for b in batches
        ]
        batch_of = {f.key: b for f, b in zip(futures, batches)}
        n_batches = 0
        for future in as_completed(futures):
            try:
                rows = future.result()
            except Exception as e:  # the task's workers died more often than allowed
                lost += len(batch_of[future.key])
                failure = f"{type(e).__name__}: {_first_line(e)}"
                continue
            _write_atomic(_table(spec, rows), out / "parts" / f"part-{uuid.uuid4().hex}.parquet")
            finished += len(rows)
            errors += sum(1 for r in rows if r["error"])
            n_batches += 1
            future.release()
            if progress is not None:
                progress(finished, total, errors)
            if on_batch is not None:
                on_batch(n_batches)
    wall = time.perf_counter() - start
    table = sorted_results(spec, read_parts(spec, out))
    _write_atomic(table, out / "results.parquet")
    files = [out / "results.parquet"] + write_summary(spec, table, out)
    n_err = sum(1 for e in table.column("error").to_pylist() if e)
    return SweepResult(
        total=total,
        executed=len(todo) - lost,
        errors=n_err,
        wall_s=wall,
        files=tuple(files),
        unfinished=lost,
        failure=failure,
        held=table.num_rows,
    )


# ---------------------------------------------------------------- summary and maps


def controller_summary(table, controller):
    """{runs, errors, completion, lag and deviation medians and worst, oscillation share,
    the bound's completion, the shares late on the path and off it, the median and worst
    lag excess over the bound}."""
    ctrls = table.column("controller").to_pylist()
    sel = [i for i, c in enumerate(ctrls) if c == controller]
    errs = table.column("error").to_pylist()
    ok = [i for i in sel if not errs[i]]

    def col(name):
        values = table.column(name).to_pylist()
        return [values[i] for i in ok]

    lag = [x for x in col("lag_s") if x is not None]
    dev = [x for x in col("path_deviation_m") if x is not None]
    osc = col("oscillation_time_s")
    done = col("completed")
    on_path = col("on_path")
    bound_done = [x for x in col("bound_completed") if x is not None]
    excess = [x for x in col("lag_excess_s") if x is not None]
    late = sum(bool(p) and not bool(d) for p, d in zip(on_path, done, strict=True))
    return {
        "runs": len(sel),
        "errors": len(sel) - len(ok),
        "completion": (sum(bool(x) for x in done) / len(ok)) if ok else None,
        "lag_median_s": float(np.median(lag)) if lag else None,
        "lag_worst_s": float(np.max(lag)) if lag else None,
        "deviation_median_m": float(np.median(dev)) if dev else None,
        "deviation_worst_m": float(np.max(dev)) if dev else None,
        "oscillation_share": (sum(x is not None for x in osc) / len(ok)) if ok else None,
        "bound_completion": (sum(bound_done) / len(bound_done)) if bound_done else None,
        "late_on_path_share": (late / len(ok)) if ok else None,
        "off_path_share": (sum(p is False for p in on_path) / len(ok)) if ok else None,
        "lag_excess_median_s": float(np.median(excess)) if excess else None,
        "lag_excess_worst_s": float(np.max(excess)) if excess else None,
    }


def _scaled(x, factor):
    return None if x is None else x * factor


def _fmt(x, fmt):
    return "-" if x is None else fmt.format(x)


def summary_markdown(spec, table, maps):
    """``summary.md``: the spec, a table of every controller and the maps."""
    n = table.num_rows
    runs = set(table.column("run").to_pylist())
    samples = len(runs)
    whole = spec.num_samples
    if spec.samples is not None:
        of_all, seed = f"{whole} random samples", f", seed {spec.seed}"
    else:
        of_all, seed = f"the full grid's {whole} points", ""
    if samples == whole:
        how = f"{whole} random samples, seed {spec.seed}" if seed else "the full grid"
    elif runs == set(range(samples)):  # --limit: the first samples
        how = f"the first {samples} of {of_all}{seed}, --limit"
    else:  # some runs not done yet (interrupted; --resume runs them)
        how = f"{samples} of {of_all}{seed}"
    lines = [
        f"# Sweep{': ' + spec.name if spec.name else ''}",
        "",
        f"{n} runs: {samples} samples ({how}) x {len(spec.controllers)} controllers. "
        f"Spec hash `{spec.hash[:12]}`.",
        "",
        "Axes:",
        "",
    ]
    for a in spec.axes:
        if a.kind == "uniform":
            rng = f"uniform in [{a.values[0]:g}, {a.values[1]:g}]"
        else:
            shown = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in a.values[:8])
            rng = f"{len(a.values)} values: {shown}{', ...' if len(a.values) > 8 else ''}"
        lines.append(f"- `{a.path}`: {rng}")
    lines += [
        "",
        "| controller | runs | errors | completed | median lag (s) | worst lag (s) | "
        "median deviation (mm) | worst deviation (mm) | oscillation | bound completes | "
        "late on the path | off the path | median lag excess (s) | worst lag excess (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in spec.controllers:
        s = controller_summary(table, c)
        mm = 1000.0
        lines.append(
            f"| {c} | {s['runs']} | {s['errors']} | {_fmt(s['completion'], '{:.1%}')} | "
            f"{_fmt(s['lag_median_s'], '{:.3f}')} | {_fmt(s['lag_worst_s'], '{:.3f}')} | "
            f"{_fmt(_scaled(s['deviation_median_m'], mm), '{:.2f}')} | "
            f"{_fmt(_scaled(s['deviation_worst_m'], mm), '{:.2f}')} | "
            f"{_fmt(s['oscillation_share'], '{:.1%}')} | "
            f"{_fmt(s['bound_completion'], '{:.1%}')} | "
            f"{_fmt(s['late_on_path_share'], '{:.1%}')} | "
            f"{_fmt(s['off_path_share'], '{:.1%}')} | "
            f"{_fmt(s['lag_excess_median_s'], '{:.3f}')} | "
            f"{_fmt(s['lag_excess_worst_s'], '{:.3f}')} |"
        )
    lines += [
        "",
        "Completed: the share of runs (without an error) that end on the ideal path "
        "having reached its end or as far as the joint limits allow; lag: the time shift "
        "that best aligns the hand with the ideal motion; deviation: the largest "
        "distance of the probe tip from the ideal tip path; oscillation: the share of "
        "runs with an oscillation episode (rate reversals on a joint). Bound completes: "
        "the share of samples where the fastest controller within the rate limits on "
        "the exact path (the ideal motion's joint path, to where it leaves the joint "
        "limits) reaches its end in the window; late on the path: runs that never leave "
        "the path (5 mm, 2 deg) but do not complete; off the path: runs that leave it; "
        "lag excess: the run's lag over that fastest controller's, at the farthest "
        "ideal time it reaches less two steps (runs that get there). Errors: runs "
        "that could not be set up or failed (the `error` column of "
        "`results.parquet`).",
    ]
    if maps:
        lines += ["", "## Maps", ""]
        for path, caption in maps:
            lines += [f"![{caption}]({path.name})", "", f"*{caption}*", ""]
    errs = [e for e in table.column("error").to_pylist() if e]
    if errs:
        lines += ["", "## Errors", ""]
        for e, count in sorted(
            {e: errs.count(e) for e in set(errs)}.items(), key=lambda kv: -kv[1]
        )[:10]:
            lines.append(f"- {count} x `{e}`")
    return "\n".join(lines) + "\n"


def map_axes(spec):
    """The two numeric axes the maps are drawn over (the spec's first two), or fewer."""
    return [a for a in spec.axes if a.dtype == "float64"][:2]


def _bins(axis, values, n_bins=12):
    """(cell index per value, tick labels) of ``axis``: its own values, or bins of its range."""
    if axis.kind != "uniform" and len(axis.values) <= 24:
        index = {v: i for i, v in enumerate(axis.values)}
        return [index[v] for v in values], [f"{v:g}" for v in axis.values]
    lo, hi = (
        (axis.values[0], axis.values[1])
        if axis.kind == "uniform"
        else (min(axis.values), max(axis.values))
    )
    edges = np.linspace(lo, hi, n_bins + 1)
    idx = [
        min(n_bins - 1, max(0, int(np.searchsorted(edges, v, side="right")) - 1)) for v in values
    ]
    centres = 0.5 * (edges[:-1] + edges[1:])
    return idx, [f"{c:.3g}" for c in centres]


def write_maps(spec, table, out):
    """One PNG per metric of :data:`MAP_METRICS`: a heat map over the two map axes per
    controller, side by side. Returns [(path, caption)]."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wristdrake.analysis.plots import save

    axes = map_axes(spec)
    if not axes or table.num_rows == 0:
        return []
    errs = table.column("error").to_pylist()
    ctrls = table.column("controller").to_pylist()
    ok = [i for i, e in enumerate(errs) if not e]
    if not ok:
        return []
    xa = axes[0]
    ya = axes[1] if len(axes) > 1 else None
    # Bins of a random axis: about 3 runs of each controller per cell, 3 to 16 bins.
    per_controller = len(ok) / max(1, len(spec.controllers))
    n_bins = max(3, min(16, int(math.sqrt(per_controller / 3.0))))
    xv = table.column(xa.path).to_pylist()
    xi, xlabels = _bins(xa, [xv[i] for i in ok], n_bins)
    if ya is not None:
        yv = table.column(ya.path).to_pylist()
        yi, ylabels = _bins(ya, [yv[i] for i in ok], n_bins)
    else:
        yi, ylabels = [0] * len(ok), [""]
    maps = []
    for metric, title, _ in MAP_METRICS:
        values = table.column(metric).to_pylist()
        ncol = len(spec.controllers)
        fig, axs = plt.subplots(
            1,
            ncol,
            figsize=(2.2 * ncol + 1.0, 2.8),
            squeeze=False,
            sharey=True,
            layout="constrained",
        )
        grids = []
        for c in spec.controllers:
            total = np.zeros((len(ylabels), len(xlabels)))
            count = np.zeros_like(total)
            for k, i in enumerate(ok):
                v = values[i]
                if ctrls[i] != c or v is None:
                    continue
                total[yi[k], xi[k]] += float(v) * (1000.0 if metric == "path_deviation_m" else 1.0)
                count[yi[k], xi[k]] += 1
            with np.errstate(invalid="ignore", divide="ignore"):
                grids.append(np.where(count > 0, total / np.maximum(count, 1), np.nan))
        finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.zeros(0)
        if metric == "completed":
            vmin, vmax, cmap = 0.0, 1.0, "RdYlGn"
        else:
            vmin = 0.0
            vmax = float(np.percentile(finite, 98)) if finite.size else 1.0
            vmax = vmax if vmax > 0 else 1.0
            cmap = "viridis"
        image = None
        for ax, c, g in zip(axs[0], spec.controllers, grids):
            image = ax.imshow(
                g,
                origin="lower",
                aspect="auto",
                vmin=vmin,
                vmax=vmax,
                cmap=cmap,
                interpolation="nearest",
            )
            ax.set_title(c, fontsize=8)
            step = max(1, len(xlabels) // 4)
            ax.set_xticks(range(0, len(xlabels), step), xlabels[::step], fontsize=6)
            ax.set_xlabel(xa.path, fontsize=7)
            ystep = max(1, len(ylabels) // 5)
            ax.set_yticks(range(0, len(ylabels), ystep), ylabels[::ystep], fontsize=6)
        if ya is not None:
            axs[0][0].set_ylabel(ya.path, fontsize=7)
        fig.colorbar(image, ax=list(axs[0]), shrink=0.85).ax.tick_params(labelsize=6)
        fig.suptitle(
            title + ("" if metric == "completed" else " (colours capped at the 98th percentile)"),
            fontsize=9,
        )
        path = Path(out) / f"map_{metric}.png"
        save(fig, path)
        over = f"{xa.path}" + (f" and {ya.path}" if ya is not None else "")
        maps.append(
            (
                path,
                f"{title} over {over}, per controller (mean of the runs in each "
                f"cell; blank: no run)",
            )
        )
    return maps


def write_summary(spec, table, out):
    """Write ``summary.md`` and the maps into ``out``; returns the files written."""
    maps = write_maps(spec, table, out)
    path = Path(out) / "summary.md"
    tmp = path.with_name(".summary.md.tmp")
    tmp.write_text(summary_markdown(spec, table, maps))
    os.replace(tmp, path)
    return [path] + [p for p, _ in maps]


# ----------------------------------------------------------------- command line


def need_dask():
    """Import dask.distributed and pyarrow, or raise a one-line error naming the extra."""
    try:
        import distributed  # noqa: F401
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError as e:
        raise SpecError(
            f"wristdrake sweep needs dask[distributed] and pyarrow ({e.name} is "
            f"missing): pip install 'wristdrake[sweep]'"
        ) from None


def worker_environ():
    """The environment variables the local cluster starts its workers with.

    Dask's own (``distributed.nanny.pre-spawn-environ``): one thread for OpenMP and the
    BLAS libraries, which matters here: numpy's OpenBLAS otherwise keeps a second
    thread busy beside the run, and a run in a plain process took 1.7 times its time in
    a worker on 2 cores (measured with ``wristdrake bench``). Without Dask's
    ``MALLOC_TRIM_THRESHOLD_=65536``, which returns freed memory to the system at once:
    a run, which allocates many small arrays, was 10-30 % slower with it.
    """
    import dask
    import distributed  # noqa: F401  (its configuration)

    env = {
        k: v
        for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
        if k != "MALLOC_TRIM_THRESHOLD_"
    }
    env["WRISTDRAKE_NOTES"] = "0"  # what a model leaves out is said once, by the sweep
    return env


def start_client(*, workers=None, scheduler=None):
    """A ``distributed.Client``: on ``scheduler`` (an address) or on a new LocalCluster.

    Args:
        workers: worker processes of the local cluster (default: the cores).
        scheduler: address of a running Dask scheduler (``tcp://host:port``).

    Returns:
        (client, cluster or None).
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError, ValueError, TypeError) as e:  # a bad address: ValueError
            raise SpecError(
                f"--scheduler {scheduler!r}: cannot connect ({_first_line(e)}); give a "
                f"scheduler address such as tcp://127.0.0.1:8786"
            ) from None
    import dask

    n = workers if workers is not None else (os.cpu_count() or 1)
    env = worker_environ()
    # Dask's nannies put the workers' environment into this process's os.environ before
    # spawning them: put ours back after, so that a sweep leaves the caller's process
    # as it was (WRISTDRAKE_NOTES=0 silenced every later model note in it).
    before = {k: os.environ.get(k) for k in env}
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                silence_logs=40,
            )
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return Client(cluster), cluster
