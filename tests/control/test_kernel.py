"""The law compiled with numba against its plain-Python self (wristdrake.kernel.plain).

One source (:mod:`wristdrake.control.resolved_rate`, :mod:`wristdrake.station.integrator`):
on random steps of every shipped arm, with random parameters and memories, including singular,
near-limit, at-limit, huge, tiny, zero, NaN and infinite inputs, the compiled step and
the same functions run as plain Python give the same mode, status and fault, and
rates, scale and memory equal to 1e-12 (they differ where the 3x3 primitives do:
numpy's LAPACK SVD and solve in plain Python, a Jacobi SVD and a pivoting solve
compiled). The primitives are checked against numpy (U S V^T = J, orthonormal U and
V, a lost direction exact) with numba or without.
"""

import dataclasses
import math

import numpy as np
import pytest

from wristdrake import kernel as fast
from wristdrake.arms import kinematics
from wristdrake.arms import model as arm
from wristdrake.control import controller as ctl
from wristdrake.control import resolved_rate as rr
from wristdrake.control.config import ControllerConfig
from wristdrake.scenarios import catalog as examples_index
from wristdrake.simulation import runner as simulation
from wristdrake.station import station

needs_numba = pytest.mark.skipif(
    not fast.AVAILABLE, reason="numba is not installed (the fast extra) or WRISTDRAKE_NO_JIT is set"
)
_PLAIN = {}


def plain_solve(q, twist, p, memory):
    """:func:`wristdrake.control.resolved_rate.solve_step` as plain Python (``compiled`` off)."""
    if id(p) not in _PLAIN or _PLAIN[id(p)][0] is not p:
        _PLAIN[id(p)] = (p, dataclasses.replace(p, compiled=False))
    return rr.solve_step(q, twist, _PLAIN[id(p)][1], memory)


ARM_MODELS = {
    "paper": ("package://wristdrake/arm.sdf", None),
    "abb_irb2400": ("package://wristdrake/abb_irb2400.urdf", "tool0"),
    "kuka_kr6r900sixx": ("package://wristdrake/kuka_kr6r900sixx.urdf", "tool0"),
}
_FITTED = {}
MAGNITUDES = (0.0, 1e-300, 1e-16, 1e-9, 1e-3, 0.1, 1.0, 1e3, 1e200, 1e308)


def arm_setup(name):
    """(ArmKinematics, lower, upper) of shipped arm ``name`` (rad, model joints)."""
    if name not in _FITTED:
        url, hand = ARM_MODELS[name]
        plant, handles = arm.make_arm_plant(url=url, spec=arm.ArmSpec(hand_frame=hand))
        kin = arm.fit_arm_kinematics(plant, handles)
        lower, upper, _ = arm.joint_limits(plant, handles)
        _FITTED[name] = (kin, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float))
    return _FITTED[name]


def random_parameters(rng, kin, lower, upper):
    config = ctl.ControllerConfig(
        method=str(rng.choice(["coordinated", "resolved_rate"])),
        dead_band=float(rng.choice([1e-5, 1e-3, 0.1, 1e-12])),
        coordination_band=float(rng.choice([0.01, 1.0, 10.0])) * math.pi / 180,
        rate_limits=tuple(rng.uniform(0.05, 2.0, 6)),
        position_lower=tuple(lower),
        position_upper=tuple(upper),
        period=float(rng.choice([1 / 32, 1e-3, 0.1])),
        integrator=str(rng.choice(["ab2", "euler"])),
        arm_singular_threshold=float(rng.choice([0.02, 0.2, 1e-4])),
        # At s_i = 0 the filter's gain moves by 1/lambda^2 per unit of s_i, so both
        # paths' rounding of s_i (eps s_1) shows as eps s_1 / lambda^2 in the rates:
        # below 1e-12 for lambda >= 0.02 m/rad (the default).
        arm_max_damping=float(rng.choice([0.02, 0.0, 0.5, 0.1])),
        limit_aware=bool(rng.integers(2)),
        arm=kin,
    )
    return config


def random_positions(rng, kin, lower, upper, damped=True):
    """Random angles; elbow- and shoulder-singular ones only with ``damped`` (with
    max_damping 0 the filter is the plain inverse, whose answer there is rounding
    noise amplified by 1/s_min in either path: nothing to agree on)."""
    q = rng.uniform(lower, upper)
    theta = kin.canonical(q)
    kind = rng.integers(8)
    if not damped and kind in (1, 5):
        kind = 7
    if kind == 0:  # wrist singular: theta5 = 0 or within the coordination band
        theta[4] = float(rng.choice([0.0, 1e-12, -1e-7, 1e-5, -1e-4]))
    elif kind == 1:  # elbow straight: the forearm along the upper arm
        theta[2] = -kin.lengths.forearm[1] + float(rng.choice([0.0, 1e-9, -1e-4]))
    elif kind == 2:  # on a limit, or one ulp inside
        j = rng.integers(6)
        q[j] = float(rng.choice([lower[j], upper[j], math.nextafter(upper[j], 0.0)]))
        return q
    elif kind == 3:  # near a limit
        j = rng.integers(6)
        q[j] = upper[j] - float(rng.choice([1e-9, 1e-4, 1e-2]))
        return q
    elif kind == 4 and rng.random() < 0.2:  # not finite or out of range
        q[rng.integers(6)] = float(rng.choice([math.nan, math.inf, -math.inf, 2e3]))
        return q
    elif kind == 5:  # wrist centre over axis 1 (shoulder singular) for the paper's arm
        theta[1], theta[2] = 0.0, 0.0
    q = kin.joints(theta)
    return np.clip(q, lower, upper) if rng.random() < 0.9 else q


def random_twist(rng):
    with np.errstate(over="ignore"):
        twist = rng.normal(size=6) * rng.choice(MAGNITUDES)
    mask = rng.random(6) < 0.3
    twist[mask] = 0.0
    if rng.random() < 0.3:
        twist[3:] = 0.0  # rotation only (the paper's maneuvers)
    if rng.random() < 0.03:
        twist[rng.integers(6)] = float(rng.choice([math.nan, math.inf, -math.inf]))
    return twist


def random_memory(rng):
    if rng.random() < 0.2:
        return rr.StepMemory()
    scale = float(rng.choice([0.0, 1e-13, 1e-3, 0.5]))
    clean = rng.normal(size=6) * scale
    pending = rng.normal(size=6) * float(rng.choice([0.0, 1e-13, 1e-3, 0.3]))
    if rng.random() < 0.2:  # the coordinated movement's books: joints 4, 6 opposite
        clean[:] = 0.0
        clean[3], clean[5] = -0.4, 0.4
    return rr.StepMemory(clean_rates=clean, pending=pending, started=bool(rng.integers(2)))


def assert_same_result(fast_out, ref, where, tol=1e-12):
    assert fast_out.fault == ref.fault, where
    assert fast_out.mode == ref.mode, where
    assert fast_out.status == ref.status, where
    np.testing.assert_allclose(fast_out.rates, ref.rates, rtol=tol, atol=tol, err_msg=where)
    np.testing.assert_allclose(fast_out.scale, ref.scale, rtol=tol, atol=tol, err_msg=where)
    np.testing.assert_allclose(
        fast_out.memory.clean_rates, ref.memory.clean_rates, rtol=tol, atol=tol, err_msg=where
    )
    np.testing.assert_allclose(
        fast_out.memory.pending, ref.memory.pending, rtol=tol, atol=tol, err_msg=where
    )
    assert fast_out.memory.started == ref.memory.started, where


@needs_numba
@pytest.mark.parametrize("name", sorted(ARM_MODELS))
def test_kernel_equals_reference_on_random_steps(name):
    kin, lower, upper = arm_setup(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    counts = {"faults": 0, "coordinated": 0, "at_limit": 0, "damped": 0, "scaled": 0}
    for i in range(3000):
        if i % 50 == 0:
            p = random_parameters(rng, kin, lower, upper)
        q = random_positions(rng, kin, lower, upper, damped=p.arm_max_damping > 0.0)
        twist = random_twist(rng)
        memory = random_memory(rng)
        with np.errstate(all="ignore"):
            ref = plain_solve(q, twist, p, memory)
        out = rr.solve_step(q, twist, p, memory)
        assert_same_result(
            out, ref, f"{name} step {i}: q={q!r} twist={twist!r} p={p!r} memory={memory!r}"
        )
        counts["faults"] += ref.fault != 0
        counts["coordinated"] += ref.mode == rr.MODE_COORDINATED
        counts["at_limit"] += bool(ref.status & rr.STATUS_AT_LIMIT)
        counts["damped"] += bool(ref.status & rr.STATUS_ARM_DAMPED)
        counts["scaled"] += 0.0 < ref.scale < 1.0
    # The draws reach every branch named (not a test that cannot fail on them).
    assert all(v > 10 for v in counts.values()), counts


@needs_numba
def test_kernel_through_a_whole_run_equals_the_reference_memory_chain():
    # Feed each path its own memory for 400 steps of a coordinated pass through the
    # singularity with AB2 books: the chains stay together (same modes and status
    # every step; the rates to 1e-9, as near theta5 = 0 eq. 4 divides the memory's
    # 1e-16 differences by sin theta5).
    kin, lower, upper = arm_setup("abb_irb2400")
    p = ctl.ControllerConfig(
        method="coordinated",
        integrator="ab2",
        position_lower=tuple(lower),
        position_upper=tuple(upper),
        arm=kin,
    )
    q = kin.joints(np.array([0.1, 0.2, 0.3, 0.0, 0.0, 0.0]))
    twist = np.array([0.3, 0.2, 0.1, 0.02, 0.0, 0.01])
    m_ref, m_fast = rr.StepMemory(), rr.StepMemory()
    for i in range(400):
        ref = plain_solve(q, twist, p, m_ref)
        out = rr.solve_step(q, twist, p, m_fast)
        assert_same_result(out, ref, f"step {i}", tol=1e-9)
        m_ref, m_fast = ref.memory, out.memory
        q = q + p.period * ref.rates


@needs_numba
def test_the_controller_uses_the_kernel_and_can_be_switched_off():
    on = ctl.WristRateController(ctl.ControllerConfig())
    off = ctl.WristRateController(ctl.ControllerConfig(compiled=False))
    assert on.compiled and not off.compiled
    outputs = []
    for system in (on, off):
        context = system.CreateDefaultContext()
        system.GetInputPort("commanded_twist").FixValue(context, [0.5, 0, 0, 0, 0, 0])
        system.GetInputPort("joint_positions").FixValue(context, np.zeros(6))
        state = system.EvalUniquePeriodicDiscreteUpdate(context)
        outputs.append(
            np.concatenate([state.get_vector(i).value() for i in range(state.num_groups())])
        )
    # Paper, basic maneuver, first step: joints 4 and 6 counter-rotate at 0.5 rad/s.
    # Compiled and plain Python to 1e-12, as everywhere (docs/speed.md): two compilers,
    # so not bitwise on every CPU.
    np.testing.assert_allclose(outputs[0], outputs[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(outputs[0][:6], [0, 0, 0, -0.5, 0, 0.5], rtol=0, atol=1e-15)


def test_compiled_must_be_a_bool():
    with pytest.raises(ValueError, match="compiled"):
        ctl.ControllerConfig(compiled="yes")


def test_step_parameters_hold_the_canonical_limits_by_field_name():
    kin, lower, upper = arm_setup("kuka_kr6r900sixx")
    p = ctl.ControllerConfig(position_lower=tuple(lower), position_upper=tuple(upper), arm=kin)
    P = rr.step_parameters(p)
    lo, hi = kin.canonical_limits(lower, upper)
    np.testing.assert_array_equal(P.position_lower, lo)
    np.testing.assert_array_equal(P.position_upper, hi)
    np.testing.assert_array_equal(P.model_lower, lower)
    np.testing.assert_array_equal(P.signs, kin.signs)
    assert (P.dead_band, P.period, P.limit_aware) == (p.dead_band, p.period, p.limit_aware)
    assert dataclasses.replace(p).canonical.position_lower == tuple(lo)


@pytest.mark.parametrize("name", sorted(ARM_MODELS))
def test_packed_parameters_give_back_every_field_by_name(name):
    # The packed vector a controller hands the compiled law per call (docs/speed.md, "call
    # boundary"): its layout comes from StepParameters' field names and annotations, and
    # unpacking it, compiled and as plain Python, gives back every field of random
    # configs of each shipped arm exactly (a copy of the numbers, no arithmetic).
    rng = np.random.default_rng(11)
    kin, lower, upper = arm_setup(name)
    for _ in range(5):
        P = rr.step_parameters(random_parameters(rng, kin, lower, upper))
        packed = rr.pack_parameters(P)
        assert packed.shape == (rr.PARAMETERS_SIZE,) and packed.dtype == np.float64
        for unpack in (rr.unpack_parameters, fast.plain(rr.unpack_parameters)):
            Q = unpack(packed)
            assert type(Q) is rr.StepParameters
            for field in P._fields:
                a, b = getattr(P, field), getattr(Q, field)
                assert np.shape(a) == np.shape(b), field
                np.testing.assert_array_equal(np.asarray(a, float), np.asarray(b, float), field)
                if isinstance(a, bool):
                    assert bool(b) is a, field


def test_the_packed_layout_is_made_from_the_field_annotations():
    # Every field in order, without gaps or overlaps, each as long as the shape its
    # annotation states, and that shape the one step_parameters makes (68 numbers: 14
    # scalars and flags, 7 six-vectors, a 3x3 and a 3-vector).
    P = rr.step_parameters(ControllerConfig())
    at, end, shapes = rr.PARAMETERS_AT, rr.PARAMETERS_END, rr.PARAMETER_SHAPES
    assert at._fields == end._fields == shapes._fields == rr.StepParameters._fields
    assert at[0] == 0 and all(end[i] == at[i + 1] for i in range(len(at) - 1))
    for field in P._fields:
        assert getattr(shapes, field) == np.shape(getattr(P, field)), field
        assert getattr(end, field) - getattr(at, field) == math.prod(getattr(shapes, field))
    assert rr.PARAMETERS_SIZE == 14 + 7 * 6 + 9 + 3
    # Every slot a distinct number (the flags 0 or 1): unpacking and packing again gives
    # the same vector, so no field reads another's slot.
    slots = np.arange(1.0, rr.PARAMETERS_SIZE + 1.0)
    for flag in ("limit_aware", "ab2", "canonical_is_model"):
        slots[getattr(at, flag)] = 1.0
    for unpack in (rr.unpack_parameters, fast.plain(rr.unpack_parameters)):
        np.testing.assert_array_equal(rr.pack_parameters(unpack(slots)), slots)


def test_packing_parameters_of_a_wrong_shape_names_the_field():
    P = rr.step_parameters(ControllerConfig())
    with pytest.raises(ValueError, match=r"StepParameters\.signs has shape \(5,\)"):
        rr.pack_parameters(P._replace(signs=np.ones(5)))


def _random_limits(rng):
    lower = rng.uniform(-3.0, 0.5, 6) * float(rng.choice([1.0, 30.0]))
    upper = lower + rng.uniform(1e-6, 5.0, 6)
    return np.clip(lower, -100.0, 99.0), np.clip(upper, -99.0, 100.0)


@needs_numba
def test_integrator_kernel_equals_the_reference_on_random_steps():
    # integrator.integrate_into compiled and as plain Python. Random limits, positions
    # on, near and between them, rates with held (zero, -0.0) joints, non-finite
    # entries and huge values, both schemes, started or not: the same positions and
    # history to the bit (so within 1e-12 a fortiori).
    from wristdrake.station import integrator as integ

    def plain_step(q, rates, history, started, period, scheme, lower, upper):
        q_new, h_new, flag = q.copy(), history.copy(), np.array([1.0 if started else 0.0])
        fast.plain(integ.integrate_into)(
            rates, q_new, h_new, flag, period, scheme == "ab2", lower, upper
        )
        return q_new, h_new

    rng = np.random.default_rng(2024)
    counts = {"held": 0, "clamped": 0, "not_finite": 0, "predicted": 0}
    for i in range(5000):
        lower, upper = _random_limits(rng)
        if lower.min() >= upper.min():
            continue
        q = rng.uniform(lower, upper)
        j = rng.integers(6)
        q[j] = float(
            rng.choice([lower[j], upper[j], math.nextafter(upper[j], lower[j]), upper[j] - 1e-9])
        )
        with np.errstate(over="ignore"):
            rates = rng.normal(size=6) * float(rng.choice([1e-12, 1e-3, 0.5, 5.0, 1e3]))
        rates[rng.random(6) < 0.2] = 0.0
        if rng.random() < 0.1:
            rates[rng.integers(6)] = -0.0
        if rng.random() < 0.05:
            rates[rng.integers(6)] = float(rng.choice([math.nan, math.inf, -math.inf]))
        history = rng.normal(size=6) * float(rng.choice([0.0, 1e-3, 0.5]))
        started = bool(rng.integers(2))
        period = float(rng.choice([1 / 32, 1e-3, 0.1, 2.0]))
        scheme = str(rng.choice(["ab2", "euler"]))
        ref_q, ref_h = plain_step(q, rates, history, started, period, scheme, lower, upper)
        out_q, out_h = integ.integrate_step(
            q, rates, history, started, period, scheme, lower, upper
        )
        where = f"step {i}: q={q!r} rates={rates!r} history={history!r} {started} {scheme}"
        np.testing.assert_array_equal(out_q, ref_q, err_msg=where)
        np.testing.assert_array_equal(out_h, ref_h, err_msg=where)
        assert np.array_equal(np.signbit(out_q), np.signbit(ref_q)), where
        finite = np.all(np.isfinite(rates))
        counts["not_finite"] += not finite
        counts["held"] += finite and bool(np.any(rates == 0.0))
        counts["clamped"] += finite and bool(np.any((ref_q == lower) | (ref_q == upper)))
        counts["predicted"] += finite and started and scheme == "ab2"
    # The draws reach every branch named (not a test that cannot fail on them).
    assert all(v > 50 for v in counts.values()), counts


@needs_numba
@pytest.mark.parametrize("name", examples_index.scenario_names())
def test_the_integrator_kernel_logs_every_shipped_run_bit_for_bit(name, monkeypatch):
    # The same run with the integrator's kernel and with its Python reference (the
    # controller compiled in both): every logged array equal to the bit.
    s = examples_index.load_example(name)
    logs = []
    for compiled in (True, False):
        controller = ctl.WristRateController(station.resolve_arm(s).config)
        assert controller.compiled
        monkeypatch.setattr(fast, "AVAILABLE", compiled)  # read when the integrator is built
        sim = simulation.make_simulation(s, controller=controller)
        monkeypatch.undo()
        assert sim.integrator.compiled == compiled
        logs.append(simulation.run(sim))
    for field in ("t", "q", "v", "tip", "mode", "scale", "status", "fault"):
        np.testing.assert_array_equal(
            getattr(logs[0], field), getattr(logs[1], field), err_msg=field
        )


# Closed loops where the compiled kernel and the Python reference took different dead-band
# branches before (status 6 against 7, rates some 1e-12 apart): (length scale of the paper
# arm, method, q0, twist with the linear part per metre of scale). Joints 1-3 move (a
# linear command at the straight elbow, the arm filter's SVD path), the coordinated
# movement lands, and the next step's eq. 4 numerator is zero to rounding: 0.0 in one
# path, an ulp in the other.
BRANCH_CASES = [
    (
        1.0,
        [0.0, 0.2383, 0.0, 0.5514, 0.0, -0.5496],
        [0.018, 0.4021, -0.1477, -0.031, 0.0245, 0.0178],
    ),
    (0.02, [0.0, 0.0, 0.038, 0.0, 0.0, 0.0], [0.0191, -0.3675, 0.0228, 0.0679, -0.0774, 0.043]),
    (
        0.058,
        [0.0, -0.1917, 0.0, 0.7681, 0.0, 0.2831],
        [-0.1331, 0.3498, 0.1959, -0.0012, 0.0334, -0.017],
    ),
    (
        0.058,
        [0.0, 0.1102, 0.0, -0.2892, 0.0, 0.0382],
        [0.156, -0.3101, -0.0238, 0.0018, -0.0527, 0.013],
    ),
    (
        1.0,
        [0.0, 0.1892, 0.0, -0.9715, 0.0, 0.2569],
        [-0.5993, -0.3394, 0.1089, -0.1064, 0.0423, -0.0873],
    ),
    (
        0.1,
        [0.0, 0.0967, 0.0, 0.2639, 0.0, 0.6478],
        [-0.2997, -0.266, 0.0586, -0.0391, 0.0178, 0.017],
    ),
    (1.0, [0.0] * 6, [-0.1391, 0.2315, 0.1136, -0.1307, 0.0125, -0.0031]),
    (
        0.058,
        [0.0, 0.1562, 0.0, 0.9859, 0.0, -0.704],
        [-0.2312, 0.1731, 0.4573, -0.0157, -0.0301, 0.0096],
    ),
]


def _closed_loop(solve, q0, twist, config, steps=64):
    from wristdrake.station.integrator import integrate_step

    lower, upper = np.array(config.position_lower), np.array(config.position_upper)
    q, memory, history, started = np.array(q0, dtype=float), rr.StepMemory(), np.zeros(6), False
    rows = []
    for _ in range(steps + 1):
        out = solve(q, twist, config, memory)
        rows.append((q.copy(), memory, out))
        memory = out.memory
        q, history = integrate_step(
            q, out.rates, history, started, config.period, "ab2", lower, upper
        )
        started = True
    return rows


@needs_numba
@pytest.mark.parametrize("k, q0, twist", BRANCH_CASES)
def test_kernel_and_reference_take_the_same_dead_band_branch_in_a_closed_loop(k, q0, twist):
    """The paper's arm scaled by k (down to a 1.7 cm one), coordinated, AB2: the same status
    at every step of a 2 s closed loop, with the kernel and with the reference, and on the
    same input (each step's q and memory of the reference's loop fed to the kernel). The
    dead-band flag no longer hangs on whether a numerator that is zero to rounding came
    out 0.0 (resolved_rate.ALIGNED_TOLERANCE)."""
    lengths = kinematics.OpwLengths(
        **{f: k * v for f, v in dataclasses.asdict(kinematics.PAPER_LENGTHS).items()}
    )
    arm = kinematics.ArmKinematics(lengths=lengths, p_HT=k * kinematics.PAPER_ARM.p_HT)
    config = ControllerConfig(arm=arm, integrator="ab2", method="coordinated")
    twist = np.array([*twist[:3], *(k * np.array(twist[3:]))])
    ref = _closed_loop(plain_solve, q0, twist, config)
    got = _closed_loop(rr.solve_step, q0, twist, config)
    for step, ((q, memory, a), (_, _, b)) in enumerate(zip(ref, got)):
        assert a.status == b.status, (step, a.status, b.status)
        same_input = rr.solve_step(q, twist, config, memory)
        assert same_input.status == a.status, (step, a.status, same_input.status)
        np.testing.assert_allclose(same_input.rates, a.rates, rtol=1e-10, atol=1e-10)
    assert any(a.mode == rr.MODE_COORDINATED for _, _, a in ref)  # the movement ran
    assert any(a.status & rr.STATUS_ARM_DAMPED for _, _, a in ref)  # the filter's SVD path


def _svd_cases():
    """3x3 matrices of full rank, rank 2, rank 1 and zero, well and badly scaled, and
    the arm filter's own: the wrist-centre Jacobian at the straight elbow."""
    rng = np.random.default_rng(7)
    cases = [rng.normal(size=(3, 3)) * float(rng.choice([1e-6, 1.0, 1e6])) for _ in range(200)]
    for rank in (1, 2):
        for _ in range(50):
            a, b = rng.normal(size=(3, rank)), rng.normal(size=(rank, 3))
            cases.append(a @ b)
    cases.append(np.zeros((3, 3)))
    cases.append(kinematics.wrist_centre_jacobian(np.array([0.3, 0.2, 0.0, 0, 0, 0])))
    return cases


def _compiled_svd3():
    if not fast.AVAILABLE:
        return []
    import numba

    return [numba.njit(lambda J: fast.svd3(J))]


@pytest.mark.parametrize("svd", [fast.jacobi_svd3, *_compiled_svd3()])
def test_svd3_is_a_singular_value_decomposition_with_a_lost_direction_exact(svd):
    # Source: the definition, and numpy's singular values (LAPACK). Each case: U S V^T
    # = J to rounding of |J|; U and V orthonormal to 1e-14; S decreasing and equal to
    # numpy's to 1e-14 |J|; for a rank-deficient J, the lost singular value at rounding
    # of |J| and J V_lost = 0 to that rounding (the direction is exact).
    for J in _svd_cases():
        U, S, Vt = svd(J)
        size = max(np.abs(J).max(), 1e-300)
        np.testing.assert_allclose(U @ np.diag(S) @ Vt, J, rtol=0, atol=1e-14 * size * 10)
        np.testing.assert_allclose(U.T @ U, np.eye(3), rtol=0, atol=1e-14)
        np.testing.assert_allclose(Vt @ Vt.T, np.eye(3), rtol=0, atol=1e-14)
        assert S[0] >= S[1] >= S[2] >= 0.0
        np.testing.assert_allclose(S, np.linalg.svd(J)[1], rtol=0, atol=1e-14 * size * 10)
        if np.linalg.matrix_rank(J) < 3:
            assert np.abs(J @ Vt[2]).max() <= 1e-14 * size * 10
    # a lost direction: joint 3 straight (the elbow singularity), U_2 along the arm
    J = kinematics.wrist_centre_jacobian(np.array([0.0, 0.0, 0.0, 0, 0, 0]))
    U, S, Vt = svd(J)
    assert S[2] <= 3 * fast.EPS * S[0]


def _compiled_solve3():
    if not fast.AVAILABLE:
        return []
    import numba

    return [numba.njit(lambda A, b: fast.solve3(A, b))]


@pytest.mark.parametrize("solve", [fast.pivoting_solve3, *_compiled_solve3()])
def test_solve3_equals_numpy(solve):
    # Source: np.linalg.solve (LAPACK gesv); the residual A x - b at rounding.
    rng = np.random.default_rng(11)
    for _ in range(500):
        A = rng.normal(size=(3, 3)) * float(rng.choice([1e-3, 1.0, 1e3]))
        b = rng.normal(size=3)
        x = solve(A, b)
        ref = np.linalg.solve(A, b)
        cond = np.linalg.cond(A)
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-13 * cond * np.abs(ref).max())
        np.testing.assert_allclose(A @ x, b, rtol=0, atol=1e-12 * cond)


@needs_numba
def test_each_law_function_compiled_equals_its_plain_python_self():
    # Numba's semantics (round, integer casts, float-to-bool, tuple returns) against
    # Python's, function by function, on the same random arguments.
    rng = np.random.default_rng(5)
    p = ControllerConfig()
    P = rr.step_parameters(p)
    for _ in range(300):
        w = rng.normal(size=3) * float(rng.choice([1e-9, 1.0, 1e6]))
        t5 = float(rng.choice([0.0, 1e-12, -1e-7, 0.3]))
        t6 = float(rng.uniform(-4, 4))
        calls = [
            (rr.wrist_rates_of, (w, t5, t6, float(rng.choice([1e-12, 1e-3])))),
            (rr.scale_to_limits_of, (rng.normal(size=6) * 3, rng.uniform(0, 1, 6))),
            (
                rr.coordination_candidate,
                (
                    float(rng.uniform(-3, 3)),
                    t5,
                    t6,
                    w[0],
                    w[1],
                    np.array(p.position_lower),
                    np.array(p.position_upper),
                    float(rng.choice([0.0, 1e-9])),
                ),
            ),
            (rr.displacement, (float(rng.choice([0.0, -0.0, 0.3])), 0.2, 1 / 32, True, True)),
            (
                rr.limit_step,
                (
                    float(rng.choice([rng.uniform(-0.1, 1.0), 0.0, rr.LIMIT_MARGIN, 2e-9])),
                    float(rng.uniform(0.1, 5.0)),
                    float(rng.choice([1 / 32, 1e-3])),
                ),
            ),
            (rr.rotation_exp, (w,)),
            (rr.rotation_log, (rr.rotation_exp(rng.normal(size=3)),)),
            (rr.rotation_log, (rr.rotation_exp(np.array([math.pi - 1e-9, 0.0, 0.0])),)),
            (rr.closest_approach, (rr.forearm_axis_in_hand(t5, t6), w)),
            (rr.cut_ahead, (t5 + 0.01, t6, w, 0.02)),
            (
                rr.chord_joint4,
                (
                    rng.uniform(-1, 1, 6),
                    rr.rotation_exp(rng.normal(size=3)),
                    w,
                    float(rng.uniform(0, 1)),
                ),
            ),
            (rr.arm_rates_of, (rng.normal(size=3), rng.uniform(-1, 1, 6), P)),
            (
                rr.least_deviation_step,
                (
                    rng.uniform(-1, 1, 6),
                    rr.rotation_exp(rng.normal(size=3) * 0.01),
                    -0.01 * np.ones(3),
                    0.01 * np.ones(3),
                ),
            ),
        ]
        for fn, args in calls:
            a, b = fn(*args), fast.plain(fn)(*args)
            for x, y in zip(
                np.atleast_1d(np.asarray(a, dtype=object)),
                np.atleast_1d(np.asarray(b, dtype=object)),
            ):
                np.testing.assert_allclose(
                    np.asarray(x, dtype=float),
                    np.asarray(y, dtype=float),
                    rtol=1e-12,
                    atol=1e-12,
                    err_msg=fn.__name__,
                )


def test_the_method_is_an_input_of_the_step():
    # One config, the method per call: each step equals the step of the config with
    # that method (exactly: the same law on the same numbers), at theta5 = 0.005 deg
    # inside the coordination band, where the two methods differ; a method that is
    # neither is refused in one line naming it.
    q = np.radians([0.0, 20.0, 40.0, 10.0, 0.005, 30.0])
    twist = np.array([0.2, -0.1, 0.05, 0.0, 0.0, 0.0])
    p = ControllerConfig(method="coordinated")
    modes = {}
    for method in ("resolved_rate", "coordinated"):
        got = rr.solve_step(q, twist, p, rr.StepMemory(), method=method)
        ref = rr.solve_step(q, twist, dataclasses.replace(p, method=method), rr.StepMemory())
        np.testing.assert_array_equal(got.rates, ref.rates)
        assert (got.mode, got.status) == (ref.mode, ref.status)
        modes[method] = got.mode
    assert modes == {"resolved_rate": rr.MODE_RESOLVED_RATE, "coordinated": rr.MODE_COORDINATED}
    with pytest.raises(ValueError, match="method must be one of resolved_rate, coordinated"):
        rr.solve_step(q, twist, p, rr.StepMemory(), method="fastest")


# --- the compiled law's cache, keyed by its sources -----------------------------------


def test_the_cache_key_changes_with_any_law_file_and_the_numba_version():
    # numba checks a cached function against its own file only; the key (the cache
    # folder's name) must move when any file of the law changes, even by a constant
    # of another module the compiled code reads (here on modified text: no file is
    # touched).
    sources = fast.law_sources()
    assert set(sources) == set(fast.LAW_MODULES)
    key = fast.cache_key(sources, "0.60.0")
    assert fast.cache_key(dict(sources), "0.60.0") == key  # the same text, the same key
    assert fast.cache_key(sources, "0.60.1") != key
    edits = {
        "wristdrake.control.resolved_rate": (b"LIMIT_MARGIN = 1e-9", b"LIMIT_MARGIN = 2e-9"),
        "wristdrake.arms.kinematics": (b"def mul3(", b"def mul3 ("),
        "wristdrake.control.status": (b"AT_LIMIT = ", b"AT_LIMIT  = "),
        "wristdrake.kernel": (b"EPS = 2.220446049250313e-16", b"EPS = 2.220446049250314e-16"),
        "wristdrake.station.integrator": (b"def integrate_into(", b"def integrate_into ("),
    }
    assert set(edits) == set(fast.LAW_MODULES)
    for name, (old, new) in edits.items():
        assert sources[name].count(old) == 1, (name, old)
        changed = dict(sources, **{name: sources[name].replace(old, new)})
        assert fast.cache_key(changed, "0.60.0") != key, name
    # Moving text from one file to the next is a change too.
    a, b = fast.LAW_MODULES[:2]
    moved = dict(sources, **{a: sources[a] + sources[b][:1], b: sources[b][1:]})
    assert fast.cache_key(moved, "0.60.0") != key


def _compiled_functions(module):
    """The compiled functions defined in ``module`` (not those a package re-exports)."""
    return [
        v
        for v in vars(module).values()
        if isinstance(v, fast._Dispatcher) and v.py_func.__module__ == module.__name__
    ]


def _names_read(code):
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, type(code)):
            names |= _names_read(const)
    return names


@needs_numba
def test_the_cache_key_covers_every_module_the_compiled_law_reads():
    # Every module that holds a compiled function is one of LAW_MODULES, and every
    # name those functions read from another wristdrake module (imported by name, or
    # the module itself) comes from one of LAW_MODULES: else a change there would
    # leave a stale cached function.
    import ast
    import importlib
    import pkgutil
    import sys

    import wristdrake

    for info in pkgutil.iter_modules(wristdrake.__path__, "wristdrake."):
        if info.name not in ("wristdrake.__main__",):
            importlib.import_module(info.name)
    holders = {
        name
        for name, module in list(sys.modules.items())
        if name.startswith("wristdrake") and _compiled_functions(module)
    }
    assert holders and holders <= set(fast.LAW_MODULES), holders - set(fast.LAW_MODULES)
    for name in fast.LAW_MODULES:
        module = sys.modules[name]
        origin = {}  # a name bound by an import -> the wristdrake module it comes from
        for node in ast.walk(ast.parse(fast.law_sources()[name])):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("wristdrake"):
                for alias in node.names:
                    submodule = f"{node.module}.{alias.name}"
                    source = submodule if submodule in sys.modules else node.module
                    origin[alias.asname or alias.name] = source
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("wristdrake"):
                        origin[alias.asname or alias.name] = alias.name
        for fn in _compiled_functions(module):
            for read in _names_read(fn.py_func.__code__) & set(origin):
                assert origin[read] in fast.LAW_MODULES, (name, fn.__name__, read)


@needs_numba
def test_the_compiled_law_is_cached_in_the_keyed_folder():
    key = fast.cache_key(fast.law_sources(), fast.numba.__version__)
    assert fast.CACHE_DIR is not None and fast.CACHE_DIR.endswith(f"wristdrake-law-{key}")
    for fn in (rr.step_into, rr.limit_step, kinematics.mul3):
        assert fn._cache._cache_path.startswith(fast.CACHE_DIR), fn.__name__
    # ... and only these: numba's own setting is as it was after the decorations.
    assert fast.numba.config.CACHE_DIR != fast.CACHE_DIR
