"""``wristdrake bench`` / ``python -m wristdrake bench``: controller and simulation speed.

Measured in one run, on one machine, without visualization:

- ``floor_step_us``: wall time per control step of a diagram of two empty
  Python LeafSystems (one periodic discrete update each, at the control
  period, offsets 0 and period / 2 like the controller and the integrator),
  simulated for the basic maneuver's duration: what any Python discrete
  system pays in Drake's event dispatch.
- ``step_us``: the same for the whole simulation diagram of the basic maneuver
  (:func:`wristdrake.simulation.runner.make_simulation`: command, coordinated
  controller, integrator, plant, SceneGraph, probe tip, loggers).
- ``update_us``: median wall time of the coordinated controller's update
  callback in that diagram (timed by the controller's update timer,
  :meth:`wristdrake.control.controller.RateControllerSystem.set_update_timer`);
  ``diffik_update_us`` the same for Drake's differential IK baseline; the
  median and p99 of every controller are printed.
- ``rtf_32hz``, ``rtf_1khz``: real-time factor (simulated s per wall s) of the
  basic maneuver at the paper's 1/32 s and at a 1 ms control period.
- ``solve_step_us``, ``diffik_call_us``: our
  :func:`~wristdrake.control.resolved_rate.solve_step` and Drake's
  ``DoDifferentialInverseKinematics`` called directly, outside any diagram.
- ``compiled``: whether the controller's and the integrator's steps ran compiled
  (:mod:`wristdrake.kernel`); ``python`` the same figures (``step_us``, ``update_us``
  and their ratios) with the controller's pure-Python step
  (``ControllerConfig(compiled=False)``; the integrator still compiled).
- ``arms``: for every shipped arm (the paper's basic maneuver, the others' singular
  tilt) our update, Drake differential IK's update on the same maneuver, the
  step, and the ratios, compiled and pure Python.
- ``breakdown``: where a step's time goes: one Python LeafSystem's empty
  periodic update, our controller's update (compiled and Python) and the
  integrator's (compiled and Python), each alone through
  ``EvalUniquePeriodicDiscreteUpdate`` (after a ``SetTime``, so that it is
  computed, not read from the cache); what one call costs inside an update
  (``InputPort.Eval``, ``DiscreteValues.get_mutable_value``, ``set_value``: eight
  calls in an empty update, less the empty update, over eight) and the two
  kernels called alone (:func:`wristdrake.control.resolved_rate.step_into`,
  :func:`wristdrake.station.integrator.integrate_into`); and the cost per step of one more
  empty Python system, one more C++ primitive (a ``ZeroOrderHold``) and the
  logger (``Multiplexer`` + ``VectorLogSink``) added to the floor diagram.
- ``first_call_s``: the compiled kernels' first calls (the controller's and the
  integrator's, as the diagram calls them) in a fresh process with an empty numba
  cache (compilation) and with the cache filled (what the quick-start command
  pays), each in a subprocess.
- ``analysis_scaling``: wall time (s) of :func:`wristdrake.analysis.metrics.analyze` on a
  60 s and a 600 s run of :func:`varied_maneuver`, and their ratio (target: at most
  15 for ten times the samples, i.e. near-linear).

Each figure is the median over ``--repeats`` runs (the diagram is built
outside the timed part; each timed part is ``Simulator.AdvanceTo``), after one
untimed run of the basic maneuver (the kernels' first calls are ``first_call_s``).

``--quick`` (:data:`QUICK`) prints the same report, every section timed on a small
run: one repeat, each maneuver cut to its first ``QUICK.duration_s``,
``QUICK.calls`` calls per timed call instead of 2000 or 4000, the analysis on a 6 s
and a 60 s varied run, the kernels' first call from the cache only (compiling them
afresh takes half a minute; ``first_call_s["compile"]`` is None), and the sweep on one
sample (6 runs) in one round. Its figures are noisier than the full run's and are not
the ones docs/speed.md quotes: it shows that every section runs.
"""

import copy
import dataclasses
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from wristdrake import outputs
from wristdrake.analysis import metrics as analysis
from wristdrake.apps.cli import number
from wristdrake.control import baselines
from wristdrake.control import config as params
from wristdrake.control import controller as ctl
from wristdrake.control import resolved_rate as rr
from wristdrake.scenarios import catalog as examples_index
from wristdrake.scenarios import scenario as scen
from wristdrake.simulation import controllers
from wristdrake.simulation import runner as simulation
from wristdrake.station import integrator
from wristdrake.station.integrator import JointRateIntegrator
from wristdrake.sweeps import engine as sweep


@dataclasses.dataclass(frozen=True)
class Effort:
    """How much :func:`measure` runs for each figure (the full bench's and ``--quick``'s).

    Attributes:
        repeats: runs per figure when ``--repeats`` is not given.
        duration_s: each maneuver's duration (s); None: the scenario's own.
        calls: calls per :func:`time_call`; None: each figure's own (2000 or 4000).
        analysis_durations_s: the two varied runs of :func:`time_analysis_scaling` (s).
        compile: whether ``first_call_s`` also times the kernels' compilation.
        sweep_samples: samples of the shipped sweep (6 runs each).
        sweep_rounds: rounds of each way of running them.
    """

    repeats: int = 5
    duration_s: float | None = None
    calls: int | None = None
    analysis_durations_s: tuple = (60.0, 600.0)
    compile: bool = True
    sweep_samples: int = 25
    sweep_rounds: int = 3


FULL = Effort()
QUICK = Effort(
    repeats=1,
    duration_s=1.0,
    calls=100,
    analysis_durations_s=(6.0, 60.0),
    compile=False,
    sweep_samples=1,
    sweep_rounds=1,
)


def shortened(scenario, duration_s):
    """A copy of ``scenario`` cut to its first ``duration_s`` (None: a plain copy)."""
    s = copy.deepcopy(scenario)
    if duration_s is not None and duration_s < s.duration:
        s.duration = float(duration_s)
    return s


class EmptyDiscreteSystem(LeafSystem):
    """A discrete system that does nothing: the floor of a Python discrete update.

    .. pydrake_system::

        name: EmptyDiscreteSystem
        input_ports:
        - u
        output_ports:
        - y

    Args:
        period: update period (s).
        offset: update offset (s).
    """

    def __init__(self, *, period, offset):
        super().__init__()
        self._input = self.DeclareVectorInputPort("u", 6)
        state = self.DeclareDiscreteState(6)
        self.DeclareStateOutputPort("y", state)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=period, offset_sec=offset, update=self._update
        )

    def _update(self, context, discrete_state):
        pass


class CallProbe(EmptyDiscreteSystem):
    """An :class:`EmptyDiscreteSystem` whose update makes ``calls`` calls of one kind.

    Args:
        period: update period (s).
        kind: "eval" (``InputPort.Eval``), "view"
            (``DiscreteValues.get_mutable_value``) or "set" (``DiscreteValues.set_value``).
        calls: how many per update.
    """

    KINDS = ("eval", "view", "set")

    def __init__(self, *, period, kind, calls=8):
        super().__init__(period=period, offset=0.0)
        if kind not in self.KINDS:
            raise ValueError(f"kind must be one of {', '.join(self.KINDS)}; got {kind!r}")
        self._kind = kind
        self._calls = range(calls)
        self._zeros = np.zeros(6)

    def _update(self, context, discrete_state):
        if self._kind == "eval":
            for _ in self._calls:
                self._input.Eval(context)
        elif self._kind == "view":
            for _ in self._calls:
                discrete_state.get_mutable_value(0)
        else:
            for _ in self._calls:
                discrete_state.set_value(0, self._zeros)


def floor_diagram(period):
    """Two :class:`EmptyDiscreteSystem` in a loop, at offsets 0 and period / 2."""
    builder = DiagramBuilder()
    a = builder.AddNamedSystem("a", EmptyDiscreteSystem(period=period, offset=0.0))
    b = builder.AddNamedSystem("b", EmptyDiscreteSystem(period=period, offset=period / 2))
    builder.Connect(a.get_output_port(), b.get_input_port())
    builder.Connect(b.get_output_port(), a.get_input_port())
    return builder.Build()


def _advance(diagram, t_end, context=None):
    simulator = Simulator(diagram, context) if context is not None else Simulator(diagram)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(t_end)
    return time.perf_counter() - start


def time_floor(scenario, repeats):
    """Wall time per step (s) of :func:`floor_diagram` over the scenario's steps."""
    h = scenario.controller.period
    n = simulation.num_steps(scenario) + 1
    return statistics.median(_advance(floor_diagram(h), n * h) / n for _ in range(repeats))


def time_simulation(scenario, repeats, controller="coordinated", compiled=True):
    """(wall time per step in s, update times in s) of the full diagram of ``scenario``.

    ``compiled`` False runs our controllers' pure-Python step.
    """
    h = scenario.controller.period
    n = simulation.num_steps(scenario) + 1
    walls, updates = [], []
    for _ in range(repeats):
        s = copy.deepcopy(scenario)
        times = []
        system = controllers.make_controller(controller, s, update_times=times)
        if not compiled and hasattr(system, "set_config"):
            system.set_config(dataclasses.replace(system.config, compiled=False))
        sim = simulation.make_simulation(s, controller=system)
        walls.append(_advance(sim.diagram, n * h, sim.create_context()) / n)
        updates.extend(times)
    return statistics.median(walls), updates


def _floor_plus(period, extra):
    """:func:`floor_diagram` with ``extra(builder, a)`` adding systems fed by ``a``."""
    builder = DiagramBuilder()
    a = builder.AddNamedSystem("a", EmptyDiscreteSystem(period=period, offset=0.0))
    b = builder.AddNamedSystem("b", EmptyDiscreteSystem(period=period, offset=period / 2))
    builder.Connect(a.get_output_port(), b.get_input_port())
    builder.Connect(b.get_output_port(), a.get_input_port())
    extra(builder, a)
    return builder.Build()


def _time_diagram_step(diagram, n, h, repeats):
    return statistics.median(_advance(diagram, n * h) / n for _ in range(repeats))


def time_breakdown(scenario, repeats, calls=None):
    """Where a simulation step's time goes (s); see the module docstring.

    ``calls``: evaluations of each update and calls of each kernel timed (default 4000
    and 2000)."""
    from pydrake.systems.primitives import Multiplexer, ZeroOrderHold

    h = scenario.controller.period
    n = simulation.num_steps(scenario) + 1
    out = {}

    def one_update(system, inputs):
        # A new time before each evaluation: the update is computed, not the cached one.
        context = system.CreateDefaultContext()
        for name, value in inputs.items():
            system.GetInputPort(name).FixValue(context, value)
        ticks = iter(range(10**9))

        def once():
            context.SetTime(next(ticks) * h)
            system.EvalUniquePeriodicDiscreteUpdate(context)

        return time_call(once, calls or 4000)

    q = np.radians([0.0, 30.0, 60.0, 20.0, 30.0, 40.0])
    twist = np.array([0.3, -0.2, 0.1, 0.01, 0.0, 0.0])
    empty = one_update(EmptyDiscreteSystem(period=h, offset=0.0), {"u": np.zeros(6)})
    out["empty_python_update"] = empty
    for key, compiled in (("controller_update", True), ("controller_update_python", False)):
        out[key] = one_update(
            ctl.WristRateController(ctl.ControllerConfig(compiled=compiled)),
            {"commanded_twist": twist, "joint_positions": q},
        )
    lower, upper = np.array(params.DEFAULT_LOWER), np.array(params.DEFAULT_UPPER)
    for key, compiled in (("integrator_update", True), ("integrator_update_python", False)):
        out[key] = one_update(
            JointRateIntegrator(
                period=h,
                scheme="ab2",
                lower=lower,
                upper=upper,
                initial_positions=q,
                compiled=compiled,
            ),
            {"joint_rates": twist},
        )
    calls = 8
    for kind, key in (
        ("eval", "port_eval_call"),
        ("view", "state_view_call"),
        ("set", "state_set_call"),
    ):
        probe = CallProbe(period=h, kind=kind, calls=calls)
        out[key] = (one_update(probe, {"u": np.zeros(6)}) - empty) / calls
    out.update(time_kernels(q, twist, lower, upper, h, calls))
    floor = _time_diagram_step(floor_diagram(h), n, h, repeats)

    def one_more_python(builder, a):
        builder.AddNamedSystem("c", EmptyDiscreteSystem(period=h, offset=0.0))

    def one_more_cxx(builder, a):
        zoh = builder.AddNamedSystem("zoh", ZeroOrderHold(h, 6))
        builder.Connect(a.get_output_port(), zoh.get_input_port())

    def logger(builder, a):
        mux = builder.AddNamedSystem("mux", Multiplexer([6, 6]))
        builder.Connect(a.get_output_port(), mux.get_input_port(0))
        builder.Connect(a.get_output_port(), mux.get_input_port(1))
        LogVectorOutput(mux.get_output_port(), builder, h)

    for key, extra in (
        ("one_more_python_system_step", one_more_python),
        ("one_more_cxx_primitive_step", one_more_cxx),
        ("logger_step", logger),
    ):
        out[key] = _time_diagram_step(_floor_plus(h, extra), n, h, repeats) - floor
    return out


def time_kernels(q, twist, lower, upper, h, calls=None):
    """{"controller_kernel", "integrator_kernel"}: s per call of each compiled law
    alone, on the arguments an update gives it (empty without numba); ``calls`` calls
    each (default 2000)."""
    from wristdrake import kernel as fast

    if not fast.AVAILABLE:
        return {}
    parameters = rr.pack_parameters(rr.step_parameters(params.ControllerConfig(integrator="ab2")))
    groups = _state_groups()
    positions, history, started = q.copy(), np.zeros(6), np.zeros(1)
    return {
        "controller_kernel": time_call(
            lambda: rr.step_into(q, twist, parameters, rr.METHOD_RESOLVED_RATE, *groups),
            calls or 2000,
        ),
        "integrator_kernel": time_call(
            lambda: integrator.integrate_into(
                twist, positions, history, started, h, True, lower, upper
            ),
            calls or 2000,
        ),
    }


def _state_groups():
    """The controller's output and memory groups, as an update hands them to
    :func:`wristdrake.control.resolved_rate.step_into`."""
    sizes = (6, 1, 1, 1, 1, 6, 6, 1, 1, 9, 1)
    return [np.zeros(n) for n in sizes]


_FIRST_CALL = """
import time
import numpy as np
t = time.perf_counter()
from wristdrake.control import config as params
from wristdrake.control import resolved_rate as rr
from wristdrake.station import integrator
q, twist, v = np.zeros(6), np.array([0.5, 0, 0, 0, 0, 0.0]), np.zeros(6)
groups = [np.zeros(n) for n in (6, 1, 1, 1, 1, 6, 6, 1, 1, 9, 1)]
P = rr.pack_parameters(rr.step_parameters(params.ControllerConfig(integrator="ab2")))
rr.step_into(q, twist, P, 0, *groups)
integrator.integrate_into(v, q, np.zeros(6), np.zeros(1), 0.03125, True, q - 1.0, q + 1.0)
print(time.perf_counter() - t)
"""


def time_first_call(compile=True):
    """{"compile", "cached"} s: the compiled kernels' first calls in a new process,
    with an empty numba cache and then with that cache filled. ``compile`` False: only
    a new process loading them from this process's cache ("compile" None)."""
    from wristdrake import kernel as fast

    if not fast.AVAILABLE:
        return None
    if not compile:
        done = subprocess.run(
            [sys.executable, "-c", _FIRST_CALL], check=True, capture_output=True, text=True
        )
        return {"compile": None, "cached": float(done.stdout.strip().splitlines()[-1])}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        times = []
        for _ in range(2):
            done = subprocess.run(
                [sys.executable, "-c", _FIRST_CALL],
                env=env,
                check=True,
                capture_output=True,
                text=True,
            )
            times.append(float(done.stdout.strip().splitlines()[-1]))
    return {"compile": times[0], "cached": times[1]}


def time_call(fn, repeats=2000):
    """Median wall time (s) of ``fn()`` over batches of ``repeats // 20`` calls."""
    batch = max(1, repeats // 20)
    samples = []
    for _ in range(20):
        start = time.perf_counter()
        for _ in range(batch):
            fn()
        samples.append((time.perf_counter() - start) / batch)
    return statistics.median(samples)


def time_bare_calls(scenario, calls=2000):
    """(our solve_step, Drake's DoDifferentialInverseKinematics) alone, in s per call
    (``calls`` calls each).

    Both at the same non-singular configuration (theta5 = 30 deg, arm bent) with
    the same rotation command, outside any diagram: the arithmetic without
    Drake's ports and state.
    """
    from pydrake.multibody.inverse_kinematics import DoDifferentialInverseKinematics

    s = copy.deepcopy(scenario)
    lower, upper, rates = controllers.scenario_limits(s)
    config = scen.controller_config(s, lower=lower, upper=upper, rate_limits=rates)
    q = np.radians([0.0, 30.0, 60.0, 20.0, 30.0, 40.0])
    twist = np.array([0.3, -0.2, 0.1, 0.0, 0.0, 0.0])
    memory = rr.StepMemory()
    ours = time_call(lambda: rr.solve_step(q, twist, config, memory), calls)
    ik = baselines.DrakeDiffIkController(
        rate_limits=rates, lower=lower, upper=upper, period=s.controller.period
    )
    plant, context = ik._plant, ik._plant_context
    plant.SetPositions(context, q)
    frame, params_ik = ik._hand, ik.parameters
    R_WH = plant.CalcRelativeTransform(context, plant.world_frame(), frame).rotation().matrix()
    V_WE = np.concatenate([R_WH @ twist[:3], R_WH @ twist[3:]])
    theirs = time_call(
        lambda: DoDifferentialInverseKinematics(plant, context, V_WE, frame, params_ik), calls
    )
    return ours, theirs


# A varied maneuver: rotations each undone by the next segment, about axes turning by
# the golden angle from pair to pair (no two pairs alike, so the path never repeats),
# with a linear velocity cycling over the six hand-axis directions.
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))  # rad
VARIED_TRANSLATIONS = ((1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


def varied_maneuver(duration, *, segment=3.0, angular=0.1, linear=0.02):
    """A long coordinated run with a new command every ``segment`` s.

    Segments 2k and 2k + 1 turn the hand at ``angular`` about the hand axis
    (cos phi_k, sin phi_k, sin 2 phi_k) / norm and back, phi_k = k x the golden angle;
    the wrist centre moves at ``linear`` along X6, Y6, -X6, -Y6, Z6, -Z6 in turn.

    Args:
        duration: the run's duration (s).
        segment: how long each command lasts (s).
        angular: the rotation rate of each command (rad/s).
        linear: the wrist centre's speed of each command (m/s).

    Returns:
        A :class:`wristdrake.scenarios.scenario.Scenario` starting at
        [0, 30, 60, 0, 30, 0] deg, away from every singularity and limit.
    """
    command = []
    for i in range(max(int(duration // segment), 1)):
        phi = (i // 2) * GOLDEN_ANGLE
        axis = np.array([math.cos(phi), math.sin(phi), math.sin(2.0 * phi)])
        w = (angular * (1.0 if i % 2 == 0 else -1.0) / np.linalg.norm(axis)) * axis
        v = [linear * x for x in VARIED_TRANSLATIONS[i % len(VARIED_TRANSLATIONS)]]
        command.append({"start": i * segment, "twist": [float(x) for x in w] + v})
    text = json.dumps(
        {
            "name": f"varied maneuver, {duration:g} s",
            "duration": float(duration),
            "initial_positions_deg": [0, 30, 60, 0, 30, 0],
            "command": command,
            "controller": {"method": "coordinated"},
        }
    )
    return scen.load_scenario(text=text)  # JSON is YAML


def time_analysis_scaling(repeats, durations=(60.0, 600.0)):
    """Wall time (s) of :func:`wristdrake.analysis.metrics.analyze` on :func:`varied_maneuver` runs.

    Args:
        repeats: timed analyses per run (the median is reported).
        durations: the two runs' durations (s).

    Returns:
        A dict: ``durations_s``, ``samples``, ``analyze_s`` (one per duration) and
        ``ratio`` (the last time over the first).
    """
    times, samples = [], []
    for d in durations:
        log = simulation.simulate(varied_maneuver(d))
        walls = []
        for _ in range(repeats):
            start = time.perf_counter()
            analysis.analyze(log)
            walls.append(time.perf_counter() - start)
        times.append(statistics.median(walls))
        samples.append(len(log.t))
    return {
        "durations_s": list(durations),
        "samples": samples,
        "analyze_s": times,
        "ratio": times[-1] / times[0],
    }


def report_analysis_scaling(m):
    """The ``analysis_scaling`` figure as text."""
    a = m["analysis_scaling"]
    (d0, d1), (t0, t1) = a["durations_s"], a["analyze_s"]
    return (
        f"analysis of a varied run:               {d0:g} s in {t0:.2f} s, {d1:g} s in "
        f"{t1:.2f} s ({a['ratio']:.1f} x for {d1 / d0:g} x the samples; target <= 15 x)"
    )


def _warm(base, units, token=None):
    """Run ``units`` once, untimed: imports, first-use caches and the process's built
    simulations (of the sweep ``token``, :func:`wristdrake.sweeps.engine.process_cache`), in a
    worker or here."""
    sweep.run_batch(base, units, token)
    return True


SWEEP_SPEC = "singular_neighbourhood.yaml"  # in examples/sweeps: the shipped 10,002-run sweep

_DIRECT_BATCH = """
import statistics, sys, time
from wristdrake.apps import bench
from wristdrake.sweeps import engine as sweep
spec = sweep.load_spec(sys.argv[1])
units = sweep.units_of(spec, int(sys.argv[2]))
bench._warm(spec.base, units[:len(spec.controllers)], "plain")
walls = []
for _ in range(int(sys.argv[3])):
    start = time.perf_counter()
    rows = sweep.run_batch(spec.base, units, "plain")
    walls.append((time.perf_counter() - start, statistics.fmean(r["wall_s"] for r in rows)))
print(*min(walls))
"""


def time_plain_processes(spec_path, samples, n, rounds=1):
    """``n`` plain Python processes each running the same runs at once, warm, in the
    environment of a sweep's worker (:func:`wristdrake.sweeps.cluster.worker_environ`).

    Returns:
        (wall time s, mean wall time of a run s) of the slowest process's fastest of
        ``rounds`` rounds.
    """
    import subprocess

    env = dict(os.environ, **{k: str(v) for k, v in sweep.worker_environ().items()})
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _DIRECT_BATCH, str(spec_path), str(samples), str(rounds)],
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        for _ in range(n)
    ]
    times = [
        tuple(float(x) for x in p.communicate()[0].strip().splitlines()[-1].split()) for p in procs
    ]
    return max(times)


def time_sweep(*, examples_dir=None, samples=25, rounds=3, progress=None):
    """The sweep's overhead and parallel efficiency, with warm workers, on the shipped sweep.

    Runs the first ``samples`` samples of ``examples/sweeps/singular_neighbourhood.yaml``
    (6 controllers each: 150 runs by default, batched as :func:`wristdrake.sweeps.engine.run_sweep`
    batches them) three ways: directly, one run after the other in a plain process with
    a worker's environment (``t0``, :func:`time_plain_processes`); on a local Dask
    cluster of one worker process (``t1``); and of two (``t2``). Each way first runs one
    sample of every controller untimed in each of its processes (on every worker, in
    the thread that runs the sweep's tasks): imports, the compiled kernel and the built
    simulations the runs then reuse (:class:`wristdrake.sweeps.engine.SimulationCache`), as a
    long sweep amortises them. Each way runs ``rounds`` times and its figure is its
    fastest round (other work on the machine only slows a round down). Cluster start-up
    is not timed; a sweep's time is from the first submission to the last result.

    Returns:
        {"sweep_spec", "sweep_runs", "sweep_rounds", "sweep_direct_s", "sweep_1_worker_s",
        "sweep_2_workers_s", "sweep_round_walls_s": {1, 2: every round's wall time},
        "sweep_overhead_ratio": t1 / t0 - 1,
        "sweep_parallel_efficiency": t1 / (2 t2), and what bounds them:
        "sweep_worker_busy": {n: the runs' own wall times summed over the workers /
        (n t_n), the share of the workers' time in runs (the rest: Dask's scheduling,
        transfers, waiting for the last task)}, "sweep_run_slowdown": {n: a run's mean
        wall time on n workers / directly (above 1: the run itself is slower there)},
        "sweep_client_cpu_share": the client process's CPU time (scheduler, Parquet
        writes) / t2, "sweep_machine_parallel_efficiency": the same ratio as
        ``sweep_parallel_efficiency`` for plain processes without Dask (one process
        running the runs against two running them each at once; below 1 when other
        work shares the cores)},
        or {} without dask and pyarrow (``wristdrake[sweep]``).
    """
    import tempfile
    import uuid

    say = progress or (lambda s: None)
    try:
        from wristdrake.sweeps import engine as sweep

        sweep.need_dask()
    except ValueError as e:
        say(f"sweep figures skipped: {e}")
        return {}
    import pyarrow.parquet as pq

    folder = (
        Path(examples_dir) if examples_dir is not None else examples_index.default_examples_dir()
    )
    spec_path = folder / "sweeps" / SWEEP_SPEC
    spec = sweep.load_spec(spec_path)
    units = sweep.units_of(spec, samples)
    warm = units[: len(spec.controllers)]
    rounds_text = _count(rounds, "round")
    say(f"sweep: {len(units)} runs directly in one and in two plain processes, {rounds_text} ...")
    direct = time_plain_processes(spec_path, samples, 1, rounds)
    plain2 = time_plain_processes(spec_path, samples, 2, rounds)
    # (wall s, mean run wall s, client CPU s) of every round, by number of workers.
    got = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        for n in (1, 2):
            # One cluster at a time: an idle cluster's scheduler (a thread of this process)
            # and workers took up to 40 % from the runs beside them.
            say(f"sweep: the same runs on {n} Dask worker(s), {rounds_text} ...")
            client, cluster = sweep.start_client(workers=n)
            try:
                client.wait_for_workers(n, timeout=120)
                token = uuid.uuid4().hex
                client.gather(
                    [
                        client.submit(
                            _warm,
                            spec.base,
                            warm,
                            token,
                            workers=[w],
                            allow_other_workers=False,
                            pure=False,
                        )
                        for w in client.scheduler_info()["workers"]
                    ]
                )
                for k in range(rounds):
                    out = Path(tmp) / f"w{n}-{k}"
                    cpu = time.process_time()
                    result = sweep.run_sweep(spec, out, client, limit=samples, token=token)
                    cpu = time.process_time() - cpu
                    wall_s = pq.read_table(out / "results.parquet").column("wall_s").to_pylist()
                    got[n].append((result.wall_s, statistics.fmean(wall_s), cpu))
            finally:
                client.close()
                cluster.close()
    best = {0: direct + (0.0,), **{n: min(got[n]) for n in got}}
    t0, t1, t2 = best[0][0], best[1][0], best[2][0]
    return {
        "sweep_spec": SWEEP_SPEC,
        "sweep_runs": len(units),
        "sweep_rounds": rounds,
        "sweep_direct_s": t0,
        "sweep_1_worker_s": t1,
        "sweep_2_workers_s": t2,
        "sweep_round_walls_s": {n: [g[0] for g in got[n]] for n in got},
        "sweep_overhead_ratio": t1 / t0 - 1.0,
        "sweep_parallel_efficiency": t1 / (2.0 * t2),
        "sweep_worker_busy": {n: best[n][1] * len(units) / (n * best[n][0]) for n in (1, 2)},
        "sweep_run_slowdown": {n: best[n][1] / best[0][1] for n in (1, 2)},
        "sweep_client_cpu_share": best[2][2] / t2,
        "sweep_machine_parallel_efficiency": t0 / plain2[0],
    }


def _count(n, noun):
    """``1 run``, ``3 runs``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def sweep_report(m):
    """The sweep figures of :func:`time_sweep` as text (empty without them)."""
    if "sweep_parallel_efficiency" not in m:
        return ""
    busy, slow = m["sweep_worker_busy"], m["sweep_run_slowdown"]
    return "\n".join(
        [
            f"sweep ({m['sweep_runs']} runs of examples/sweeps/{m['sweep_spec']}, warm workers, "
            f"fastest of {_count(m['sweep_rounds'], 'round')}): "
            f"{m['sweep_direct_s']:.1f} s direct, "
            f"{m['sweep_1_worker_s']:.1f} s on 1 worker, {m['sweep_2_workers_s']:.1f} s on 2",
            f"  overhead {m['sweep_overhead_ratio']:+.1%} against the same runs direct (target "
            f"<= 10 %): the worker in runs {busy[1]:.1%} of the time, a run {slow[1]:.3f} x its "
            f"direct time",
            f"  parallel efficiency {m['sweep_parallel_efficiency']:.2f} on 2 workers (target "
            f">= 0.8) = busy {busy[2]:.1%} / {busy[1]:.1%} / run slowdown "
            f"{slow[2] / slow[1]:.3f}; the client used {m['sweep_client_cpu_share']:.0%} of a "
            f"core; two plain processes without Dask reach "
            f"{m['sweep_machine_parallel_efficiency']:.2f} on this machine now",
        ]
    )


def measure(*, repeats=None, examples_dir=None, progress=None, effort=FULL):
    """Every figure of the benchmark (a dict; times in us), with ``effort`` (:data:`FULL`
    or :data:`QUICK`); ``repeats`` None: the effort's."""
    say = progress or (lambda s: None)
    quick = effort != FULL
    repeats = effort.repeats if repeats is None else repeats
    basic = shortened(examples_index.load_maneuver("basic", examples_dir), effort.duration_s)
    out = {
        "duration_s": basic.duration,
        "period_s": basic.controller.period,
        "repeats": repeats,
        "quick": quick,
    }
    say("warm-up: one untimed run (the kernels' first calls, first-use caches) ...")
    time_simulation(basic, 1)
    say("floor: two empty Python LeafSystems ...")
    out["floor_step_us"] = time_floor(basic, repeats) * 1e6
    per_controller = {}
    step = None
    for name in controllers.CONTROLLERS:
        say(f"basic maneuver with {name} ...")
        wall, times = time_simulation(basic, repeats, name)
        per_controller[name] = {
            "median_us": float(np.median(times)) * 1e6,
            "p99_us": float(np.percentile(times, 99)) * 1e6,
            "mean_us": float(np.mean(times)) * 1e6,
            "step_us": wall * 1e6,
        }
        if name == "coordinated":
            step = wall
    out["controllers"] = per_controller
    out["step_us"] = step * 1e6
    out["update_us"] = per_controller["coordinated"]["median_us"]
    out["diffik_update_us"] = per_controller["drake_diffik"]["median_us"]
    out["update_ratio_to_diffik"] = out["update_us"] / out["diffik_update_us"]
    out["step_ratio_to_floor"] = out["step_us"] / out["floor_step_us"]
    out["rtf_32hz"] = basic.controller.period / step
    from wristdrake import kernel as fast

    out["compiled"] = bool(fast.AVAILABLE)
    say("basic maneuver with the pure-Python step ...")
    py_wall, py_times = time_simulation(basic, repeats, "coordinated", compiled=False)
    out["python"] = {"step_us": py_wall * 1e6, "update_us": float(np.median(py_times)) * 1e6}
    out["python"]["update_ratio_to_diffik"] = out["python"]["update_us"] / out["diffik_update_us"]
    out["python"]["step_ratio_to_floor"] = out["python"]["step_us"] / out["floor_step_us"]
    say("basic maneuver at a 1 kHz control rate ...")
    fast_rate = copy.deepcopy(basic)
    fast_rate.controller.period = 0.001
    fast_step, _ = time_simulation(fast_rate, max(1, repeats // 2))
    out["step_1khz_us"] = fast_step * 1e6
    out["rtf_1khz"] = fast_rate.controller.period / fast_step
    out["floor_1khz_step_us"] = time_floor(fast_rate, max(1, repeats // 2)) * 1e6
    say("basic maneuver on the dynamic arm ...")
    dynamic = copy.deepcopy(basic)
    dynamic.plant = scen.PlantScenario(type="dynamic")
    dyn_step, _ = time_simulation(dynamic, 1)
    out["dynamic_step_us"] = dyn_step * 1e6
    out["dynamic_step_ratio_to_kinematic"] = dyn_step / step
    out["arms"] = {}
    for arm_name in examples_index.ARM_MANEUVERS:
        say(f"{arm_name} ...")
        if arm_name == "paper":
            maneuver = basic
            figures = {
                "maneuver": "basic",
                "update_us": out["update_us"],
                "step_us": out["step_us"],
                "diffik_update_us": out["diffik_update_us"],
                "update_python_us": out["python"]["update_us"],
                "step_python_us": out["python"]["step_us"],
            }
        else:
            maneuver = shortened(
                examples_index.load_maneuver("singular_tilt", examples_dir, arm=arm_name),
                effort.duration_s,
            )
            r = max(1, repeats // 2)
            wall, times = time_simulation(maneuver, r)
            py_wall, py_times = time_simulation(maneuver, r, compiled=False)
            _, ik_times = time_simulation(maneuver, r, "drake_diffik")
            figures = {
                "maneuver": "singular_tilt",
                "update_us": float(np.median(times)) * 1e6,
                "step_us": wall * 1e6,
                "diffik_update_us": float(np.median(ik_times)) * 1e6,
                "update_python_us": float(np.median(py_times)) * 1e6,
                "step_python_us": py_wall * 1e6,
            }
        floor_us = out["floor_step_us"]
        figures.update(
            {
                "update_ratio_to_diffik": figures["update_us"] / figures["diffik_update_us"],
                "step_ratio_to_floor": figures["step_us"] / floor_us,
                "update_python_ratio_to_diffik": (
                    figures["update_python_us"] / figures["diffik_update_us"]
                ),
                "step_python_ratio_to_floor": figures["step_python_us"] / floor_us,
            }
        )
        out["arms"][arm_name] = figures
    say("where a step's time goes ...")
    breakdown = time_breakdown(basic, repeats, effort.calls)
    out["breakdown"] = {k: v * 1e6 for k, v in breakdown.items()}
    say("the compiled kernel's first call (fresh processes) ...")
    out["first_call_s"] = time_first_call(effort.compile)
    say("bare calls: solve_step and DoDifferentialInverseKinematics ...")
    ours, theirs = time_bare_calls(basic, effort.calls or 2000)
    out["solve_step_us"] = ours * 1e6
    out["diffik_call_us"] = theirs * 1e6
    d0, d1 = effort.analysis_durations_s
    say(f"analysis of a {d0:g} s and a {d1:g} s varied run ...")
    out["analysis_scaling"] = time_analysis_scaling(
        max(1, min(repeats, 3)), effort.analysis_durations_s
    )
    out.update(
        time_sweep(
            examples_dir=examples_dir,
            samples=effort.sweep_samples,
            rounds=effort.sweep_rounds,
            progress=say,
        )
    )
    return out


def report(m):
    """The benchmark as text."""
    quick = " (--quick: every maneuver cut short, small samples)" if m.get("quick") else ""
    lines = [
        f"basic maneuver, {m['duration_s']:g} s simulated, period {m['period_s']:g} s, "
        f"median of {_count(m['repeats'], 'run')}, no visualization{quick}",
        "",
        "controller update cost in the diagram (us):",
        f"  {'controller':<14} {'median':>8} {'p99':>8}   step (us)",
    ]
    for name, c in m["controllers"].items():
        lines.append(f"  {name:<14} {c['median_us']:8.1f} {c['p99_us']:8.1f}   {c['step_us']:8.1f}")
    lines += [
        "",
        f"floor (two empty Python LeafSystems):  {m['floor_step_us']:8.1f} us per step",
        f"our simulation step (coordinated):      {m['step_us']:8.1f} us per step "
        f"({m['step_ratio_to_floor']:.2f} x floor)",
        f"real-time factor at 32 Hz:              {m['rtf_32hz']:8.1f}",
        f"real-time factor at 1 kHz:              {m['rtf_1khz']:8.2f} "
        f"({m['step_1khz_us']:.1f} us per step; floor {m['floor_1khz_step_us']:.1f} us)",
        f"our update / Drake diff IK update:      {m['update_ratio_to_diffik']:8.2f} "
        f"({m['update_us']:.1f} us / {m['diffik_update_us']:.1f} us)",
    ]
    kernel = "compiled kernel" if m.get("compiled") else "pure Python (numba not installed)"
    lines[-4] += f", {kernel}"
    if "python" in m:
        p = m["python"]
        lines += [
            f"  with the pure-Python step:            update {p['update_us']:.1f} us "
            f"({p['update_ratio_to_diffik']:.2f} x diff IK), step {p['step_us']:.1f} us "
            f"({p['step_ratio_to_floor']:.2f} x floor)"
        ]
    lines += [
        f"bare calls outside the diagram:         solve_step {m['solve_step_us']:.1f} us, "
        f"DoDifferentialInverseKinematics {m['diffik_call_us']:.1f} us",
    ]
    b = m.get("breakdown")
    if b:
        lines += breakdown_report(m)
    first = m.get("first_call_s")
    if first:
        compiling = (
            "compiling not timed (--quick)"
            if first["compile"] is None
            else f"{first['compile']:.1f} s with an empty cache (compiling)"
        )
        lines.append(
            f"compiled kernels' first calls:          {compiling}, {first['cached']:.2f} s "
            f"from the cache (every later process)"
        )
    if "dynamic_step_us" in m:
        lines.append(
            f"dynamic arm step (1 ms plant, one run): {m['dynamic_step_us']:8.1f} us "
            f"per control step ({m['dynamic_step_ratio_to_kinematic']:.1f} x the "
            f"kinematic step)"
        )
    for name, a in m.get("arms", {}).items():
        if "diffik_update_us" not in a:
            continue
        lines.append(
            f"{name + ' ' + a['maneuver'] + ':':<40}update {a['update_us']:.1f} us "
            f"({a['update_ratio_to_diffik']:.2f} x diff IK {a['diffik_update_us']:.1f} us), "
            f"step {a['step_us']:.1f} us ({a['step_ratio_to_floor']:.2f} x floor); "
            f"pure Python {a['update_python_ratio_to_diffik']:.2f} x, "
            f"{a['step_python_ratio_to_floor']:.2f} x"
        )
    return "\n".join(lines)


def breakdown_report(m):
    """The lines of "where a step's time goes" (``m["breakdown"]``, us)."""
    b = m["breakdown"]
    empty = b["empty_python_update"]
    lines = [
        "where a step's time goes (us; each update alone: SetTime, then "
        "EvalUniquePeriodicDiscreteUpdate):",
        f"  empty Python update {empty:.1f}, our controller {b['controller_update']:.1f} "
        f"(pure Python {b['controller_update_python']:.1f}), the integrator "
        f"{b['integrator_update']:.1f} (pure Python {b['integrator_update_python']:.1f})",
        f"  one call in an update: InputPort.Eval {b['port_eval_call']:.2f}, "
        f"get_mutable_value {b['state_view_call']:.2f}, set_value {b['state_set_call']:.2f}",
    ]
    if "controller_kernel" in b:
        # Our updates' calls: the controller's 2 port reads, 8 state groups and its
        # kernel; the integrator's 1 port read, 3 state groups and its kernel.
        ev, view = b["port_eval_call"], b["state_view_call"]
        controller = empty + 2 * ev + 8 * view + b["controller_kernel"]
        integrator = empty + ev + 3 * view + b["integrator_kernel"]
        lines.append(
            f"  the kernels alone: controller {b['controller_kernel']:.1f}, integrator "
            f"{b['integrator_kernel']:.1f}; empty update + port reads + state groups + "
            f"kernel: controller {empty:.1f} + 2 x {ev:.2f} + 8 x {view:.2f} + "
            f"{b['controller_kernel']:.1f} = {controller:.1f}, integrator {empty:.1f} + "
            f"{ev:.2f} + 3 x {view:.2f} + {b['integrator_kernel']:.1f} = {integrator:.1f}"
        )
    added = b["controller_update"] + b["integrator_update"] - 2.0 * empty
    lines += [
        f"  per step added to the floor diagram: one more empty Python system "
        f"{b['one_more_python_system_step']:.1f}, one more C++ primitive "
        f"{b['one_more_cxx_primitive_step']:.1f}, the logger (Multiplexer + "
        f"VectorLogSink) {b['logger_step']:.1f}",
        f"  the step is bounded below by the floor + what our two updates add to empty "
        f"ones = {m['floor_step_us']:.1f} + {added:.1f} = {m['floor_step_us'] + added:.1f} us "
        f"(measured {m['step_us']:.1f} us, the rest the logger, the command source and "
        f"the ports between the diagrams; 5 x floor = {5 * m['floor_step_us']:.1f} us)",
    ]
    return lines


def add_arguments(parser):
    """Arguments of ``wristdrake bench``."""
    parser.add_argument("--json", default=None, help="also write the figures to FILE")
    parser.add_argument(
        "--repeats",
        type=number(int),
        default=None,
        help="runs per figure; the median is reported (default 5, with --quick 1)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="the same report, each section timed on a small run (one repeat, maneuvers "
        "cut to 1 s, 100 calls per timed call, no fresh compilation, a 6-run sweep): "
        "seconds instead of minutes; noisier figures",
    )
    parser.add_argument(
        "--examples",
        default=None,
        help="folder holding the scenario files (default: the shipped wristdrake.examples)",
    )


def run(args):
    """``wristdrake bench``: print the figures (and write them with --json)."""
    if args.repeats is not None and args.repeats < 1:
        raise ValueError(f"--repeats must be at least 1, got {args.repeats!r}")
    path = None
    if args.json:  # checked before the minutes of measuring
        path = outputs.check_output_file(args.json, option="--json")
    m = measure(
        repeats=args.repeats,
        examples_dir=args.examples,
        progress=lambda s: print(s, file=sys.stderr, flush=True),
        effort=QUICK if args.quick else FULL,
    )
    print(report(m))
    print(report_analysis_scaling(m))
    if sweep_report(m):
        print(sweep_report(m))
    if path is not None:
        outputs.write_text(path, json.dumps(m, indent=2) + "\n")
        print(f"wrote {path}")
    return 0


def main(argv=None):
    """``python -m wristdrake bench``."""
    from wristdrake.apps import cli

    return cli.main(["bench"] + list(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
