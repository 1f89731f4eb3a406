"""Exact derivatives generated from :mod:`mlg_solver.gears.equations`, compiled once per topology.

For a gear with ``n_stays`` sidestay assemblies, CasADi builds the residual R(z, p) as an
expression graph (z: every variable of :class:`~mlg_solver.gears.layout.GearLayout`, p: every numeric
parameter) and generates C for these functions:

* ``res(z, p) -> R``
* ``jac(z, p) -> R, dR/dz, dR/dp`` (dense)
* ``jacs(z, p) -> R, dR/dz, dR/dp`` (the structural nonzeros only, CasADi's compressed columns: what
  the compiled corrector assembles its bordered matrix from, a tenth of the dense entries), and
  ``jacz(z, p) -> R, dR/dz`` (the same without dR/dp: 2.7x cheaper for two stays, for the
  continuation in a variable such as F_act)
* ``hess(z, p, w, wp) -> d/deps dR/dz (z + eps w, p + eps wp), d/deps dR/dp (...)``: the directional
  second derivatives that fold location, fold curves and cusp tests need.

Every length, hardpoint, mass and load is a runtime parameter, so a new gear never triggers a
compile: only a new number of stays does. The shared library is cached inside the environment
(``<sys.prefix>/share/mlg/compiled``, or ``$MLG_COMPILED_DIR``) under a hash of the equations'
source; loading it imports neither CasADi nor anything heavy (ctypes over preallocated buffers).
Without a C compiler the same CasADi functions are evaluated by CasADi's virtual machine
(``backend="casadi"``; tested equal).
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from mlg_solver.gears.layout import GearLayout, layout_for

_SOURCES = ("equations.py", "layout.py")  # with casadi_functions below: what the generated code depends on
CFLAGS = ("-O1", "-fPIC")  # -O2 compiles twice as long for a few per cent


def cache_dir() -> Path:
    return Path(os.environ.get("MLG_COMPILED_DIR") or Path(sys.prefix) / "share" / "mlg" / "compiled")


def source_hash(n_stays: int) -> str:
    h = hashlib.sha256(f"n_stays={n_stays};cflags={' '.join(CFLAGS)}".encode())
    here = Path(__file__).parent
    for name in _SOURCES:
        h.update((here / name).read_bytes())
    own = Path(__file__).read_text()  # only casadi_functions: other edits here need no rebuild
    start = own.index("\ndef casadi_functions")
    h.update(own[start : own.index("\ndef ", start + 1)].encode())
    return h.hexdigest()[:16]


def casadi_functions(layout: GearLayout):
    """The CasADi functions res, jac, hess of a layout (imports CasADi). ``hess`` is the forward
    derivative of ``jac`` along (w, wp): about twice the cost of ``jac``, not n times."""
    import casadi as ca

    from mlg_solver.gears.equations import casadi_ops, residual_rows

    nv, npar = layout.n_variables, len(layout.param_names)
    z, p = ca.SX.sym("z", nv), ca.SX.sym("p", npar)
    rows = residual_rows(casadi_ops(), layout, lambda n: z[layout.index[n]], lambda n: p[layout.param_index[n]])
    r = ca.vertcat(*rows)
    d = ca.densify
    jac = ca.Function("mlg_jac", [z, p], [r, d(ca.jacobian(r, z)), d(ca.jacobian(r, p))])
    w, wp = ca.SX.sym("w", nv), ca.SX.sym("wp", npar)
    r_, jz, jp = jac(z, p)
    fwd = jac.forward(1)(z, p, r_, jz, jp, w, wp)
    return {
        "res": ca.Function("mlg_res", [z, p], [r]),
        "jac": jac,
        "jacs": ca.Function("mlg_jacs", [z, p], [r, ca.jacobian(r, z), ca.jacobian(r, p)]),
        "jacz": ca.Function("mlg_jacz", [z, p], [r, ca.jacobian(r, z)]),
        "hess": ca.Function("mlg_hess", [z, p, w, wp], [fwd[1], fwd[2]]),
    }


def build(n_stays: int, directory: Path | None = None) -> Path:
    """Generate and compile the shared library for ``n_stays`` (if not cached); return its path.

    The functions are compiled as separate units in parallel, then linked; libraries of
    the same topology built from older equations are removed from the cache."""
    directory = Path(directory or cache_dir())
    target = directory / f"mlg_gear{n_stays}_{source_hash(n_stays)}.so"
    if target.exists():
        return target
    cc = _compiler()
    import casadi as ca

    fns = casadi_functions(layout_for(n_stays))
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        jobs = []
        for key, f in fns.items():
            gen = ca.CodeGenerator(f"gear{n_stays}_{key}.c", {"with_header": False})
            gen.add(f)
            c_file = gen.generate(tmp + os.sep)
            obj = c_file[:-2] + ".o"
            jobs.append((obj, subprocess.Popen([cc, *CFLAGS, "-c", "-o", obj, c_file], stderr=subprocess.PIPE)))
        for obj, job in jobs:
            _, err = job.communicate()
            if job.returncode != 0:
                raise subprocess.CalledProcessError(job.returncode, job.args, stderr=err)
        so_tmp = Path(tmp) / target.name
        subprocess.run([cc, "-shared", "-o", str(so_tmp), *(o for o, _ in jobs), "-lm"], check=True, capture_output=True)
        os.replace(so_tmp, target)  # atomic: concurrent builders leave one complete file
    _prune(directory, f"mlg_gear{n_stays}_*.so", target)  # libraries of older equations
    return target


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise FileNotFoundError("no C compiler (gcc or cc) on PATH")
    return cc


def _prune(directory: Path, pattern: str, keep: Path) -> None:
    """Remove the cached libraries matching ``pattern`` but ``keep`` (older sources); a process
    that loaded one keeps its mapping."""
    for stale in directory.glob(pattern):
        if stale != keep:
            stale.unlink(missing_ok=True)


class _CFunction:
    """One generated function called through ctypes with argument/result pointers set up once."""

    def __init__(self, lib, name: str, n_in: int, out_shapes):
        real_p = ctypes.POINTER(ctypes.c_double)
        i64 = ctypes.c_longlong
        fn = getattr(lib, name)
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.POINTER(real_p), ctypes.POINTER(real_p), ctypes.POINTER(i64), real_p, ctypes.c_int]
        work = getattr(lib, name + "_work")
        sz = [i64() for _ in range(4)]
        work(*(ctypes.byref(s) for s in sz))
        n_arg, n_res, n_iw, n_w = (s.value for s in sz)
        self._fn = fn
        self._iw = (i64 * max(n_iw, 1))()
        self._w = np.zeros(max(n_w, 1))
        self._wp = self._w.ctypes.data_as(real_p)
        self.inputs = [None] * n_in
        self._arg = (real_p * max(n_arg, n_in))()
        self.outputs = [np.zeros(shape, order="F") for shape in out_shapes]
        self._res = (real_p * max(n_res, len(out_shapes)))()
        for k, out in enumerate(self.outputs):
            self._res[k] = out.ctypes.data_as(real_p)
        self._real_p = real_p

    def bind(self, k: int, array: np.ndarray):
        """Point input k at a float64 C-contiguous buffer (kept alive here)."""
        self.inputs[k] = array
        self._arg[k] = array.ctypes.data_as(self._real_p)

    def __call__(self):
        if self._fn(self._arg, self._res, self._iw, self._wp, 0) != 0:
            raise ArithmeticError("generated gear function failed")


def _sparsity(lib, name: str, k: int) -> tuple[np.ndarray, np.ndarray]:
    """(colind, row) of output k of a generated function, from its ``<name>_sparsity_out``
    (CasADi's compressed columns: nrow, ncol, colind[ncol + 1], row[nnz]; or nrow, ncol, 1 when
    dense)."""
    fn = getattr(lib, name + "_sparsity_out")
    fn.restype = ctypes.POINTER(ctypes.c_longlong)
    fn.argtypes = [ctypes.c_longlong]
    s = fn(k)
    nrow, ncol = s[0], s[1]
    if s[2] == 1 and ncol > 0:  # dense
        return np.arange(ncol + 1, dtype=np.int64) * nrow, np.tile(np.arange(nrow, dtype=np.int64), ncol)
    colind = np.array(s[2 : 3 + ncol], dtype=np.int64)
    return colind, np.array(s[3 + ncol : 3 + ncol + colind[-1]], dtype=np.int64)


class CompiledGear:
    """The generated functions of one topology. ``backend``: 'c' (compiled, cached) or 'casadi'
    (CasADi's virtual machine; no compiler needed). Not thread-safe: one instance per thread
    (:func:`compiled_gear` keeps one per thread and topology)."""

    def __init__(self, n_stays: int = 1, backend: str = "c"):
        self.layout = L = layout_for(n_stays)
        self.n_stays = n_stays
        self.backend = backend
        ne, nv, npar = L.n_equations, L.n_variables, len(L.param_names)
        self._z = np.zeros(nv)
        self._p = np.zeros(npar)
        self._w = np.zeros(nv)
        self._wp = np.zeros(npar)
        # who wrote the input buffers last (a caller's token via `inputs`; None: this class)
        self.owner = None
        self.correctors = {}  # native correctors bound to these buffers, by their users' selection
        if backend == "c":
            lib = ctypes.CDLL(str(build(n_stays)))
            self._res = _CFunction(lib, "mlg_res", 2, [(ne,)])
            self._jac = _CFunction(lib, "mlg_jac", 2, [(ne,), (ne, nv), (ne, npar)])
            self.jacs_pattern = [_sparsity(lib, "mlg_jacs", k) for k in (1, 2)]  # (colind, row) of dR/dz, dR/dp
            self._jacs = _CFunction(lib, "mlg_jacs", 2, [(ne,)] + [(len(row),) for _, row in self.jacs_pattern])
            if any((a != b).any() for a, b in zip(_sparsity(lib, "mlg_jacz", 1), self.jacs_pattern[0])):
                raise RuntimeError("mlg_jacz and mlg_jacs disagree on the nonzeros of dR/dz")
            self._jacz = _CFunction(lib, "mlg_jacz", 2, [(ne,), (len(self.jacs_pattern[0][1]),)])
            self._hess = _CFunction(lib, "mlg_hess", 4, [(ne, nv), (ne, npar)])
            for f in (self._res, self._jac, self._jacs, self._jacz, self._hess):
                f.bind(0, self._z)
                f.bind(1, self._p)
            self._hess.bind(2, self._w)
            self._hess.bind(3, self._wp)
        elif backend == "casadi":
            self._fns = casadi_functions(L)
        else:
            raise ValueError(f"backend must be 'c' or 'casadi', got {backend!r}")

    def _set(self, z, p):
        self.owner = None
        self._z[:] = z
        self._p[:] = p

    def residual(self, z, p) -> np.ndarray:
        self._set(z, p)
        if self.backend == "c":
            self._res()
            return self._res.outputs[0].copy()
        return np.asarray(self._fns["res"](self._z, self._p)).reshape(-1)

    def jacobian(self, z, p):
        """(R, dR/dz, dR/dp) at (z, p); fresh arrays."""
        self._set(z, p)
        if self.backend == "c":
            self._jac()
            r, jz, jp = self._jac.outputs
            return r.copy(), np.array(jz), np.array(jp)
        r, jz, jp = self._fns["jac"](self._z, self._p)
        return np.asarray(r).reshape(-1), np.asarray(jz), np.asarray(jp)

    def jacobian_view(self, z, p):
        """(R, dR/dz, dR/dp) at (z, p) as the C backend's output buffers: no copies, valid only
        until the next call of this instance (copy what you keep)."""
        if self.backend != "c":
            return self.jacobian(z, p)
        self.owner = None
        self._z[:] = z
        self._p[:] = p
        self._jac()
        return self._jac.outputs

    def second_view(self, z, p, w):
        """d/deps of (dR/dz, dR/dp) at (z + eps w, p) as the C backend's output buffers: no
        copies, valid only until the next call of this instance (copy what you keep)."""
        if self.backend != "c":
            return self.second(z, p, w, np.zeros(len(p)))
        self.owner = None
        self._z[:] = z
        self._p[:] = p
        self._w[:] = w
        self._wp.fill(0.0)
        self._hess()
        return self._hess.outputs

    @property
    def inputs(self):
        """(z, p, w) input buffers of the generated functions: write them in place, then call
        :meth:`jacobian_here` / :meth:`second_here` (w: direction in z; wp is zeroed there).
        Set :attr:`owner` to a token of what was written to skip rewriting the same inputs; the
        other methods of this class reset it."""
        return self._z, self._p, self._w

    def jacobian_here(self):
        """:meth:`jacobian_view` at the current input buffers (see :attr:`inputs`)."""
        if self.backend != "c":
            return self.jacobian(self._z, self._p)
        self._jac()
        return self._jac.outputs

    def second_here(self):
        """:meth:`second_view` at the current input buffers (see :attr:`inputs`), wp = 0."""
        if self.backend != "c":
            return self.second(self._z, self._p, self._w, np.zeros(len(self._p)))
        self._wp.fill(0.0)
        self._hess()
        return self._hess.outputs

    def second(self, z, p, w, wp):
        """d/deps of (dR/dz, dR/dp) at (z + eps w, p + eps wp)."""
        self._set(z, p)
        self._w[:] = w
        self._wp[:] = wp
        if self.backend == "c":
            self._hess()
            hz, hp = self._hess.outputs
            return np.array(hz), np.array(hp)
        hz, hp = self._fns["hess"](self._z, self._p, self._w, self._wp)
        return np.asarray(hz), np.asarray(hp)


CORRECTOR_SOURCE = Path(__file__).with_name("corrector.c")
CORRECTOR_CFLAGS = ("-O3", "-fPIC")
CORRECTOR_STATUS = {1: "not converged", 2: "residual not finite", 3: "singular bordered matrix",
                    4: "moved farther than the step", 5: "generated function failed"}  # fmt: skip


def build_corrector(directory: Path | None = None) -> Path:
    """Compile corrector.c (the continuation corrector in C, any topology) if not cached."""
    directory = Path(directory or cache_dir())
    source = CORRECTOR_SOURCE.read_bytes()
    key = hashlib.sha256(source + " ".join(CORRECTOR_CFLAGS).encode()).hexdigest()[:16]
    target = directory / f"mlg_corrector_{key}.so"
    if target.exists():
        return target
    cc = _compiler()
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory) as tmp:
        so_tmp = Path(tmp) / target.name
        subprocess.run([cc, *CORRECTOR_CFLAGS, "-shared", "-o", str(so_tmp), str(CORRECTOR_SOURCE), "-lm"],
                       check=True, capture_output=True)  # fmt: skip
        os.replace(so_tmp, target)
    _prune(directory, "mlg_corrector_*.so", target)
    return target


_CORRECTOR_LIB = {}


def corrector_library() -> ctypes.CDLL:
    """corrector.c's library (built if needed), loaded once per process."""
    lib = _CORRECTOR_LIB.get("lib")
    if lib is None:
        lib = _CORRECTOR_LIB["lib"] = ctypes.CDLL(str(build_corrector()))
    return lib


_DP, _I64P, _IP, _VP = (ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_longlong),
                        ctypes.POINTER(ctypes.c_int), ctypes.c_void_p)  # fmt: skip


def _ptr(a: np.ndarray, kind=_DP):
    return a.ctypes.data_as(kind)


class _NativeStep:
    """What corrector.c's two entry points share: one CompiledGear's buffers, a square system of
    ``len(cols)`` unknowns, a continuation state x of ``size`` and a residual of ``n_rows`` rows,
    the per-call arrays copied into fixed buffers (a pointer conversion costs more than a copy).
    Subclasses bind the C function and define ``_invoke(rhs, tol, ctol, max_iter, max_dist)``."""

    def __init__(self, gear: "CompiledGear", cols, size: int, n_rows: int):
        if gear.backend != "c":
            raise ValueError("the native corrector needs the compiled backend")
        self.gear = gear
        self.n = n = len(cols)
        if n != gear.layout.n_equations:
            raise ValueError(f"the corrector needs a square system: {n} unknowns, {gear.layout.n_equations} equations")
        self._cols = np.ascontiguousarray(cols, dtype=np.int64)
        self._x, self._row, self._weight, self.tangent = (np.zeros(size) for _ in range(4))
        self._rinv = np.zeros(n_rows)

    @staticmethod
    def _bind(name: str, argtypes: list):
        fn = getattr(corrector_library(), name)
        fn.restype = ctypes.c_int
        fn.argtypes = argtypes
        return fn

    @staticmethod
    def _generated(f: "_CFunction") -> list:
        """A generated function's pointer and its argument, result and work arrays."""
        return [ctypes.cast(f._fn, _VP), ctypes.cast(f._arg, _VP), ctypes.cast(f._res, _VP),
                ctypes.cast(f._iw, _I64P), f._wp]  # fmt: skip

    def correct(self, x: np.ndarray, row: np.ndarray, rhs: float, rinv: np.ndarray, tol: float, ctol: float,
                max_iter: int, max_dist: float, weight: np.ndarray) -> tuple[int, int, float]:
        """(status, iterations, scaled residual norm); status 0: x converged (written back in
        place), the tangent in :attr:`tangent`; else a key of CORRECTOR_STATUS."""
        self._x[:] = x
        self._row[:] = row
        self._rinv[:] = rinv
        self._weight[:] = weight
        self.gear.owner = None  # the input buffers now hold this corrector's last iterate
        status = self._invoke(rhs, tol, ctol, max_iter, max_dist)
        if status == 0:
            x[:] = self._x
        return status, int(self._info[0]), float(self._info[1])


def _block_spans(blocks, m: int) -> tuple[np.ndarray, int]:
    """corrector.c's (span, border) of square diagonal blocks [start, end) that tile [0, border)
    in order; no blocks: border = m."""
    span = np.tile(np.array([0, m], dtype=np.intc), m)
    border = 0
    for start, end in blocks:
        if start != border or not start < end <= m:
            raise ValueError(f"blocks must tile [0, border) in order, got {list(blocks)}")
        span[2 * start : 2 * end] = (start, end) * (end - start)
        border = end
    return span, (border if blocks else m)


class _CorrectorSetup(ctypes.Structure):
    """corrector.c's ``mlg_corrector``, field for field."""

    _fields_ = [("fn", _VP), ("arg", _VP), ("res", _VP), ("iw", _I64P), ("w", _DP), ("z", _DP), ("p", _DP),
                ("zcol", _I64P), ("zrow", _I64P), ("pcol", _I64P), ("prow", _I64P), ("cols", _I64P),
                ("lam_idx", ctypes.c_longlong), ("n", ctypes.c_int), ("lam_in_p", ctypes.c_int),
                ("pc", _IP), ("pr", _IP), ("span", _IP), ("border", ctypes.c_int),
                ("x", _DP), ("row", _DP), ("rinv", _DP), ("weight", _DP), ("mat", _DP), ("piv", _IP), ("nz", _IP),
                ("vec", _DP), ("start", _DP), ("tangent", _DP), ("info", _DP)]  # fmt: skip


class NativeCorrector(_NativeStep):
    """corrector.c's ``mlg_correct`` bound to one CompiledGear's generated sparse Jacobian (jacz,
    or jacs when lam is a parameter: its input and output buffers, its nonzero pattern) for one selection of unknowns: ``cols``
    (indices in z of u), lam in z (``lam_in_p`` False) or in p at ``lam_idx``. :meth:`correct`
    runs Newton from x in place and leaves the tangent at the converged point in :attr:`tangent`.
    The caller writes the fixed values into the gear's input buffers first (``gear.inputs``);
    this writes only u and lam. ``order``: the block order (positions of the unknowns, lam last,
    and of the rows, the arclength row last, in the factored matrix, and the square stay blocks,
    see GearProblem.block_order); identity without blocks when not given."""

    def __init__(self, gear: "CompiledGear", cols, lam_in_p: bool, lam_idx: int, order=None):
        n = len(cols)
        super().__init__(gear, cols, n + 1, gear.layout.n_equations)
        pc, pr, blocks = order if order is not None else (np.arange(n + 1), np.arange(n + 1), ())
        self._pc, self._pr = (np.ascontiguousarray(a, dtype=np.intc) for a in (pc, pr))
        if sorted(self._pc) != list(range(n + 1)) or sorted(self._pr) != list(range(n + 1)):
            raise ValueError("order must be two permutations of 0..n")
        self._span, self._border = _block_spans(blocks, n + 1)
        self._nz, self._piv = np.zeros(n + 1, dtype=np.intc), np.zeros(n + 1, dtype=np.intc)
        self.mat, self._vec, self._start, self._info = np.zeros((n + 1) ** 2), np.zeros(n + 1), np.zeros(n + 1), np.zeros(2)
        (zcol, zrow), (pcol, prow) = gear.jacs_pattern
        fn, arg, res, iw, w = self._generated(gear._jacs if lam_in_p else gear._jacz)  # dR/dp only for lam in p
        self._setup = _CorrectorSetup(
            fn, arg, res, iw, w, _ptr(gear._z), _ptr(gear._p), *(_ptr(a, _I64P) for a in (zcol, zrow, pcol, prow)),
            _ptr(self._cols, _I64P), int(lam_idx), n, int(bool(lam_in_p)), _ptr(self._pc, _IP), _ptr(self._pr, _IP),
            _ptr(self._span, _IP), self._border, *(_ptr(a) for a in (self._x, self._row, self._rinv, self._weight,
                                                                      self.mat)),
            _ptr(self._piv, _IP), _ptr(self._nz, _IP), *(_ptr(a) for a in (self._vec, self._start, self.tangent,
                                                                           self._info)),
        )  # fmt: skip
        self._setup_ref = ctypes.byref(self._setup)
        self._fn = self._bind("mlg_correct", [ctypes.POINTER(_CorrectorSetup), ctypes.c_double, ctypes.c_double,
                                              ctypes.c_double, ctypes.c_int, ctypes.c_double])  # fmt: skip

    def _invoke(self, rhs, tol, ctol, max_iter, max_dist) -> int:
        return self._fn(self._setup_ref, rhs, tol, ctol, max_iter, max_dist)


_TAIL = [_DP, _DP, ctypes.c_double, _DP, ctypes.c_double, ctypes.c_double, ctypes.c_int, ctypes.c_double, _DP]


class NativeFoldCorrector(_NativeStep):
    """corrector.c's ``mlg_fold_correct`` bound to one CompiledGear's generated Jacobian and
    second derivative: Newton on the fold system x = (u, v, lam, mu) with the normalisation
    weights ``nw`` (see the C source); lam and mu each a variable (in z) or a parameter (in p).
    After a converged :meth:`correct`: :attr:`tangent` and :attr:`normal_form` at the point.
    The caller writes the fixed values into the gear's input buffers and zeroes its direction
    buffers (w, wp) first."""

    def __init__(self, gear: "CompiledGear", cols, lam_slot: tuple, mu_slot: tuple, nw):
        n = len(cols)
        m = n + 1
        super().__init__(gear, cols, 2 * n + 2, 2 * n + 1)
        self._fn = self._bind("mlg_fold_correct", [_VP, _VP, _VP, _I64P, _DP] * 2 + [
            _DP, _DP, _DP, ctypes.c_int, _I64P, ctypes.c_int, ctypes.c_longlong, ctypes.c_int, ctypes.c_longlong,
            _DP] + _TAIL + [_DP, _IP, _DP, _DP, _DP, _DP, _DP, _DP])  # fmt: skip
        self._xp, self._rowp, self._rinvp, self._weightp = (_ptr(a) for a in (self._x, self._row, self._rinv,
                                                                               self._weight))  # fmt: skip
        self._nw = np.ascontiguousarray(nw, dtype=float)
        self._a, self._piv = np.zeros(m * m), np.zeros(m, dtype=np.intc)
        self._f, self._g, self._zc = np.zeros(3 * m), np.zeros(3 * n + 2), np.zeros(3 * m)
        self._start, self._info = np.zeros(2 * n + 2), np.array([0.0, np.nan, np.nan])
        self._fixed = (*self._generated(gear._jac), *self._generated(gear._hess), _ptr(gear._z), _ptr(gear._p),
                       _ptr(gear._w), n, _ptr(self._cols, _I64P), int(lam_slot[0] == 1), int(lam_slot[1]),
                       int(mu_slot[0] == 1), int(mu_slot[1]), _ptr(self._nw))  # fmt: skip
        self._bufs = (_ptr(self._a), _ptr(self._piv, _IP), _ptr(self._f), _ptr(self._g), _ptr(self._zc),
                      _ptr(self._start), _ptr(self.tangent), _ptr(self._info))  # fmt: skip

    def _invoke(self, rhs, tol, ctol, max_iter, max_dist) -> int:
        return self._fn(*self._fixed, self._xp, self._rowp, rhs, self._rinvp, tol, ctol, max_iter, max_dist,
                        self._weightp, *self._bufs)  # fmt: skip

    @property
    def normal_form(self) -> float:
        """The normal-form coefficient at the last converged point (NaN before one)."""
        return float(self._info[2])


_LOCAL = threading.local()


def compiled_gear(n_stays: int = 1) -> CompiledGear:
    """The compiled functions for ``n_stays`` in this thread (built and cached on first use);
    CasADi's virtual machine when no compiler is available."""
    cache = getattr(_LOCAL, "gears", None)
    if cache is None:
        cache = _LOCAL.gears = {}
    g = cache.get(n_stays)
    if g is None:
        try:
            g = CompiledGear(n_stays, "c")
        except (FileNotFoundError, subprocess.CalledProcessError, OSError):
            g = CompiledGear(n_stays, "casadi")
        cache[n_stays] = g
    return g


def main(argv=None) -> int:
    """``python -m mlg_solver.gears.compiled [N ...]``: build (or find) the libraries for N stays
    and the corrector's."""
    import time

    t0 = time.perf_counter()
    print(f"corrector: {build_corrector()} ({time.perf_counter() - t0:.1f} s)")
    for arg in (argv if argv is not None else sys.argv[1:]) or ["1", "2"]:
        t0 = time.perf_counter()
        path = build(int(arg))
        print(f"{arg} stay(s): {path} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
