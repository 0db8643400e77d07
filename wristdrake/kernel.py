"""How the control law runs compiled: the ``jit`` decorator and the 3x3 primitives.

The law (:mod:`wristdrake.control.resolved_rate`, the scalar kinematics of
:mod:`wristdrake.arms.kinematics`, the integrator's step of
:mod:`wristdrake.station.integrator`) is written once, in the subset of Python that numba
compiles. With numba installed (the optional ``fast`` extra: ``pip install
wristdrake[fast]``) :func:`jit` compiles each function of it in nopython mode;
without numba, or with ``WRISTDRAKE_NO_JIT`` set, the same functions run as plain
Python. A compiled function keeps its plain-Python self as ``.py_func``.

- :data:`AVAILABLE`: True when numba imports and ``WRISTDRAKE_NO_JIT`` is not set
  to a non-empty value other than ``0``.
- :func:`jit`: the decorator of the law's functions; :func:`plain` the plain-Python
  form of one of them (with numba installed too).
- :func:`svd3`, :func:`solve3`: the two 3x3 primitives, ``np.linalg.svd`` and
  ``np.linalg.solve`` as plain Python; under numba (whose ``np.linalg`` would
  need SciPy's LAPACK) a one-sided Jacobi SVD and Gaussian elimination with
  partial pivoting, registered with ``numba.extending.overload``.

The compiled functions are cached on disk: the first call in a new environment
compiles them (see ``wristdrake bench``), later processes load them. numba checks a
cached function only against its own source file, not against a constant or a
function of another module it calls (``kinematics.mul3``, the status bits,
:func:`svd3`), so the cache lives in a folder keyed by :func:`cache_key`: a digest of
the law's source files (:data:`LAW_MODULES`) and the numba version. Any change to any
of them compiles afresh into a new folder (:data:`CACHE_DIR`, set before the first
function is decorated): under ``NUMBA_CACHE_DIR`` when it is set, else in
``__pycache__`` next to this module, else (not writable) in ``$WRISTDRAKE_CACHE``
(default ``~/.cache/wristdrake``); with none writable the law compiles in each process.
"""

import hashlib
import math
import os
import tempfile
import types

import numpy as np

try:
    if os.environ.get("WRISTDRAKE_NO_JIT", "") not in ("", "0"):
        raise ImportError("WRISTDRAKE_NO_JIT is set")
    import numba
    import numba.extending
except ImportError:  # the plain-Python path only
    numba = None

AVAILABLE = numba is not None

EPS = 2.220446049250313e-16  # float64 machine epsilon (numpy's finfo(float).eps)


# The modules whose source the compiled law is made of (its functions and everything
# they read at compile time): their text keys the cache.
LAW_MODULES = (
    "wristdrake.control.resolved_rate",
    "wristdrake.arms.kinematics",
    "wristdrake.kernel",
    "wristdrake.station.integrator",
    "wristdrake.control.status",
)


def law_sources():
    """{module name: source bytes} of :data:`LAW_MODULES`, read from the files beside this
    module (not imported, and without importing their packages)."""
    root = os.path.dirname(os.path.abspath(__file__))
    sources = {}
    for name in LAW_MODULES:
        path = os.path.join(root, *name.split(".")[1:]) + ".py"
        if not os.path.isfile(path):
            raise ImportError(f"wristdrake.kernel.LAW_MODULES names {name}, which is not found")
        with open(path, "rb") as f:
            sources[name] = f.read()
    return sources


def cache_key(sources, numba_version):
    """The compiled law's cache key: a hex digest of ``sources`` ({module name: source
    bytes or text}, :func:`law_sources`) and ``numba_version``; any change to either
    changes the key.

    >>> cache_key({"m": "x = 1"}, "0.60") == cache_key({"m": "x = 2"}, "0.60")
    False
    """
    digest = hashlib.sha256(f"numba {numba_version}\0".encode())
    for name in sorted(sources):
        text = sources[name]
        data = text.encode() if isinstance(text, str) else bytes(text)
        digest.update(f"{name}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()[:20]


def _writable(folder):
    try:
        os.makedirs(folder, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def user_cache_dir():
    """The package's user cache folder (a path string): ``$WRISTDRAKE_CACHE``, else
    ``$XDG_CACHE_HOME/wristdrake`` (``~/.cache/wristdrake``); the converted meshes'
    too (:func:`wristdrake.arms.model_files.cache_dir`)."""
    if os.environ.get("WRISTDRAKE_CACHE"):
        return os.environ["WRISTDRAKE_CACHE"]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "wristdrake")


def _cache_folder(key):
    """The first writable of the places named in the module docstring, keyed, or None."""
    if numba.config.CACHE_DIR:
        roots = [numba.config.CACHE_DIR]
    else:
        here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__")
        roots = [here, user_cache_dir()]
    for root in roots:
        folder = os.path.join(root, f"wristdrake-law-{key}")
        if _writable(folder):
            return folder
    return None


# The folder the compiled law is cached in (None: no cache, or numba not available).
CACHE_DIR = _cache_folder(cache_key(law_sources(), numba.__version__)) if numba else None


def jit(fn):
    """``fn`` compiled with numba (nopython, no GIL, cached in :data:`CACHE_DIR`), or
    ``fn`` itself when numba is not available."""
    if numba is None:
        return fn
    if CACHE_DIR is None:
        return numba.njit(cache=False, nogil=True)(fn)
    # numba picks a function's cache folder when it is decorated, from
    # numba.config.CACHE_DIR: pointed at the keyed folder for this decoration only.
    saved = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = CACHE_DIR
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    finally:
        numba.config.CACHE_DIR = saved


def svd3(J):
    """(U, S, Vt) with J = U diag(S) Vt, S decreasing, U and Vt orthonormal (3x3).

    ``np.linalg.svd`` as plain Python; compiled, :func:`jacobi_svd3`.
    """
    return np.linalg.svd(J)


def solve3(A, b):
    """x with A x = b (3x3 A); ``np.linalg.solve`` as plain Python, compiled
    :func:`pivoting_solve3`."""
    return np.linalg.solve(A, b)


def jacobi_svd3(J):
    """:func:`svd3` by a one-sided Jacobi sweep (what runs compiled).

    The columns of U: the largest's J V_i / S_i; the middle one's too, made
    orthogonal to it (any unit vector orthogonal to it when S_i is rounding noise);
    the smallest's the cross product of those two, signed as J V_i, so U is
    orthonormal even where J has rank 1 or 2 and a lost direction is exact.
    """
    A = J.copy()
    V = np.eye(3)
    for _ in range(60):
        rotated = False
        for p in range(2):
            for r in range(p + 1, 3):
                alpha = A[0, p] * A[0, p] + A[1, p] * A[1, p] + A[2, p] * A[2, p]
                beta = A[0, r] * A[0, r] + A[1, r] * A[1, r] + A[2, r] * A[2, r]
                gamma = A[0, p] * A[0, r] + A[1, p] * A[1, r] + A[2, p] * A[2, r]
                if gamma == 0.0 or abs(gamma) <= 1e-17 * math.sqrt(alpha * beta):
                    continue
                if abs(beta - alpha) * 1e-300 >= abs(gamma):
                    continue  # the rotation's tangent below 1e-300: none
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.hypot(1.0, zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(3):
                    ap, ar = A[i, p], A[i, r]
                    A[i, p], A[i, r] = c * ap - s * ar, s * ap + c * ar
                    vp, vr = V[i, p], V[i, r]
                    V[i, p], V[i, r] = c * vp - s * vr, s * vp + c * vr
        if not rotated:
            break
    norms = np.empty(3)
    for j in range(3):
        norms[j] = math.sqrt(A[0, j] * A[0, j] + A[1, j] * A[1, j] + A[2, j] * A[2, j])
    # Columns by decreasing singular value: i0 >= i1 >= i2.
    i0, i1, i2 = 0, 1, 2
    if norms[i1] > norms[i0]:
        i0, i1 = i1, i0
    if norms[i2] > norms[i1]:
        i1, i2 = i2, i1
    if norms[i1] > norms[i0]:
        i0, i1 = i1, i0
    order = (i0, i1, i2)
    S = np.empty(3)
    Vt = np.empty((3, 3))
    for n in range(3):
        S[n] = norms[order[n]]
        for i in range(3):
            Vt[n, i] = V[i, order[n]]
    U = np.zeros((3, 3))
    if S[0] > 0.0:
        for i in range(3):
            U[i, 0] = A[i, i0] / S[0]
    else:
        U[0, 0] = 1.0
    if S[1] > S[0] * 3.0 * EPS:
        for i in range(3):
            U[i, 1] = A[i, i1] / S[1]
    else:
        # Any unit vector orthogonal to U_0: across the axis U_0 leans on least.
        axis = 0
        for i in range(1, 3):
            if abs(U[i, 0]) < abs(U[axis, 0]):
                axis = i
        U[axis, 1] = 1.0
    # Gram-Schmidt against U_0, then normalize.
    proj = U[0, 1] * U[0, 0] + U[1, 1] * U[1, 0] + U[2, 1] * U[2, 0]
    for i in range(3):
        U[i, 1] -= proj * U[i, 0]
    norm = math.sqrt(U[0, 1] ** 2 + U[1, 1] ** 2 + U[2, 1] ** 2)
    for i in range(3):
        U[i, 1] /= norm
    U[0, 2] = U[1, 0] * U[2, 1] - U[2, 0] * U[1, 1]
    U[1, 2] = U[2, 0] * U[0, 1] - U[0, 0] * U[2, 1]
    U[2, 2] = U[0, 0] * U[1, 1] - U[1, 0] * U[0, 1]
    # The pair (U_2, V_2) must have J V_2 = S_2 U_2: A's column (J V_2) signs it.
    dot = U[0, 2] * A[0, i2] + U[1, 2] * A[1, i2] + U[2, 2] * A[2, i2]
    if dot < 0.0:
        for i in range(3):
            U[i, 2] = -U[i, 2]
    return U, S, Vt


def pivoting_solve3(A, b):
    """:func:`solve3` by Gaussian elimination with partial pivoting (what runs compiled)."""
    M = A.copy()
    y = b.copy()
    for col in range(3):
        piv = col
        for r in range(col + 1, 3):
            if abs(M[r, col]) > abs(M[piv, col]):
                piv = r
        if piv != col:
            for j in range(3):
                M[col, j], M[piv, j] = M[piv, j], M[col, j]
            y[col], y[piv] = y[piv], y[col]
        for r in range(col + 1, 3):
            f = M[r, col] / M[col, col]
            for j in range(col, 3):
                M[r, j] -= f * M[col, j]
            y[r] -= f * y[col]
    x = np.empty(3)
    for r in range(2, -1, -1):
        acc = y[r]
        for j in range(r + 1, 3):
            acc -= M[r, j] * x[j]
        x[r] = acc / M[r, r]
    return x


if numba is not None:

    @numba.extending.overload(svd3, jit_options={"cache": True})
    def _svd3_compiled(J):
        return jacobi_svd3

    @numba.extending.overload(solve3, jit_options={"cache": True})
    def _solve3_compiled(A, b):
        return pivoting_solve3


def plain(fn):
    """The plain-Python form of a law function ``fn``: ``fn`` itself without numba;
    with numba, its ``.py_func`` calling the plain-Python forms of the compiled
    functions it calls (by name or through their module), so that the whole law
    runs as plain Python from the same source (``ControllerConfig(compiled=False)``,
    and the tests that compare the two)."""
    if numba is None or not isinstance(fn, _Dispatcher):
        return fn
    return _plain_globals(fn.py_func.__globals__)[fn.py_func.__name__]


_PLAIN = {}  # module name -> the module's globals with its compiled functions plain


class _Module:
    """A module seen through :func:`_plain_globals` (attributes from that dict)."""

    def __init__(self, names):
        self._names = names

    def __getattr__(self, name):
        return self._names[name]


def _plain_globals(names):
    key = names["__name__"]
    if key in _PLAIN:
        return _PLAIN[key]
    plain_names = _PLAIN[key] = dict(names)
    for name, value in names.items():
        if isinstance(value, _Dispatcher):
            f = value.py_func
            plain_names[name] = types.FunctionType(
                f.__code__, plain_names, f.__name__, f.__defaults__, f.__closure__
            )
        elif isinstance(value, types.ModuleType) and value.__name__.startswith("wristdrake."):
            plain_names[name] = _Module(_plain_globals(vars(value)))
    return plain_names


_Dispatcher = numba.core.registry.CPUDispatcher if numba is not None else None
