"""``wristdrake sweep SPEC.yaml --out DIR``: many runs over the workspace, on Dask.

The spec and its samples are :mod:`wristdrake.sweeps.spec`'s. Runs go to
the Dask workers in batches; each finished batch is written to
``DIR/parts/`` (one Parquet file, written under a temporary name and renamed),
so a stopped sweep keeps every finished run and ``--resume`` skips them. At the
end the parts are combined into ``DIR/results.parquet`` (one row per run),
``DIR/summary.md`` (a table per controller) and the maps ``DIR/map_*.png``
(:mod:`wristdrake.sweeps.report`); the Dask client: :mod:`wristdrake.sweeps.cluster`.
The public names of those three modules are read here too, as before they had their own.
"""

import collections
import copy
import dataclasses
import json
import math
import os
import time
import uuid
from pathlib import Path

from wristdrake.analysis import metrics as analysis
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import controllers
from wristdrake.simulation import runner as simulation
from wristdrake.sweeps.cluster import (  # noqa: F401
    need_dask,
    start_client,
    worker_environ,
)
from wristdrake.sweeps.report import (  # noqa: F401
    MAP_METRICS,
    controller_summary,
    map_axes,
    summary_markdown,
    write_maps,
    write_summary,
)
from wristdrake.sweeps.spec import (  # noqa: F401
    AXIS_KINDS,
    CONTROLLER_SET_AXES,
    DERIVED_COMMAND_AXES,
    MAX_SAMPLES,
    PENDING_AXES,
    SPEC_KEYS,
    Axis,
    Spec,
    SpecError,
    _first_line,
    field_type,
    load_spec,
    model_digests,
    say_model_notes,
    scenario_mapping,
)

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
