"""Benchmark: the cost of residual + dense Jacobian + parameter derivatives of the gear, side by side.

In ONE run, at the same consistent state of the one-stay gear (39 equations, 41 variables, 32
parameters) and, where the alternative supports it, of the two-stay gear (73 x 77, 49 parameters),
it measures from Python the median time of one call that returns fresh numpy arrays
``r, dR/dz, dR/dp`` (and of the residual alone) for:

  (a) the retired hand-written model (mlg_solver/gears/{params,kinematics,layout,model,statics}.py
      at commit cc598a7, unpacked from git into a temporary package: residual, hand-derived
      jacobian, complex-step dparams; one stay only);
  (b) CasADi's Function on its virtual machine (CompiledGear(backend="casadi")), with DM in/out
      and with the numpy conversion a caller needs;
  (c) CasADi-generated C through ctypes (CompiledGear(backend="c")): the reference;
  (d) JAX on CPU: residual_rows with jnp ops, jax.jit(jacfwd) in z and p, float64, after warm-up,
      block_until_ready, outputs converted to numpy;
  (e) numba: an honest attempt at njit on the generic ops-based residual_rows (it cannot type it),
      then a residual written for numba (straight-line code traced from residual_rows) with a
      forward-difference Jacobian (NOT exact: does not meet the requirement) and a complex-step
      Jacobian (exact to rounding);

plus one dense solve of the 39 x 39 Newton system (numpy.linalg.solve, LAPACK dgesv, lu_factor +
lu_solve) for scale. Compile/trace times are reported separately (the C build is done afresh in a
temporary directory; the cached library the project uses is left alone).

Every path is checked against (c) at the consistent state and at a perturbed one: the script
exits 1 (after printing the table) when a path that claims exact derivatives differs by more than
1e-8 relative (max |a - b| / max(1, max |b|), per output).

JAX and numba are optional (not project dependencies): without them their rows read "not
installed (pip install jax)". See bench/README_derivatives.md:

    .venv/bin/python bench/bench_derivatives.py [--quick] [--no-fresh-build]
    MLG_COMPILED_DIR=/tmp/altvenv/mlg_compiled PYTHONPATH=/work/main \\
        /tmp/altvenv/bin/python bench/bench_derivatives.py
"""

from __future__ import annotations

import argparse
import atexit
import math
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

HAND_REV = "cc598a7"  # the last commit with the hand-written model
HAND_MODULES = ("params", "kinematics", "layout", "model", "statics")


def unpack_hand_baseline(directory: str, rev: str = HAND_REV) -> None:
    """The retired hand-written model as package ``baseline_hand`` in ``directory``: its modules
    at ``rev`` (git show), imports made package-relative (the only change)."""
    import re
    import subprocess

    pkg = os.path.join(directory, "baseline_hand")
    os.makedirs(pkg)
    for name in HAND_MODULES:
        src = subprocess.run(["git", "-C", ROOT, "show", f"{rev}:mlg_solver/gears/{name}.py"], check=True,
                             capture_output=True, text=True).stdout  # fmt: skip
        with open(os.path.join(pkg, name + ".py"), "w") as f:
            f.write(re.sub(r"from mlg_solver\.gears\.(\w+) import", r"from .\1 import", src))
    with open(os.path.join(pkg, "__init__.py"), "w") as f:
        f.write("from .model import dparams, jacobian, residual\nfrom .params import GearParams, param_vector\n"
                "from .statics import statics\n")


_HAND_DIR = tempfile.mkdtemp(prefix="mlg_hand_baseline_")
atexit.register(shutil.rmtree, _HAND_DIR, True)
unpack_hand_baseline(_HAND_DIR)
sys.path.insert(0, _HAND_DIR)

import baseline_hand as hand  # noqa: E402
from baseline_hand import model as hand_model  # noqa: E402
from baseline_hand.kinematics import P as HandP  # noqa: E402

from mlg_solver.gears import compiled as gc  # noqa: E402
from mlg_solver.gears.equations import Ops, residual_rows  # noqa: E402
from mlg_solver.gears.layout import layout_for  # noqa: E402
from mlg_solver.gears.params import GearParams, param_vector  # noqa: E402

THETA1_DEG = 60.0
REL_TOL = 1e-8


# ---- timing ------------------------------------------------------------------------------------


@dataclass
class Timing:
    block: float = 0.02  # seconds per timed block
    repeats: int = 21  # blocks; the median per-call time is reported

    def calls_per_block(self, fn) -> int:
        fn()  # warm-up
        n, dt = 1, 0.0
        while True:
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            dt = time.perf_counter() - t0
            if dt >= self.block / 4 or n >= 1 << 20:
                break
            n *= 4
        return max(1, int(n * self.block / max(dt, 1e-9)))

    def measure(self, rows):
        """Median per-call time of every row's callable, measured in interleaved rounds (one
        block of each row per round) so that a change of machine load hits all rows alike."""
        todo = [(r, r.t, self.calls_per_block(r.t)) for r in rows if callable(r.t)]
        samples = {id(r): [] for r, _, _ in todo}
        for _ in range(self.repeats):
            for r, fn, n in todo:
                t0 = time.perf_counter()
                for _ in range(n):
                    fn()
                samples[id(r)].append((time.perf_counter() - t0) / n)
        for r, _, _ in todo:
            r.t = statistics.median(samples[id(r)])


def call_of(fn, *args):
    """A no-argument callable: fn(*args), with the arguments bound now (timing is deferred)."""
    return lambda: fn(*args)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


# ---- results -----------------------------------------------------------------------------------


@dataclass
class Row:
    path: str
    t: object = None  # seconds per call (a callable until measured)
    exact: str = ""
    compile: str = ""
    notes: str = ""


@dataclass
class Section:
    title: str
    ref_label: str
    rows: list = field(default_factory=list)
    ref: object = None  # the Row whose time the ratios divide by


FAILURES: list[str] = []
T0 = time.perf_counter()


def log(msg):
    print(f"  [{time.perf_counter() - T0:6.1f} s] {msg}", flush=True)


def rel_err(got, ref) -> tuple[float, float]:
    """(max abs difference, that over max(1, max |ref|))."""
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    if got.shape != ref.shape:
        raise AssertionError(f"shape {got.shape} != reference {ref.shape}")
    d = float(np.max(np.abs(got - ref)))
    return d, d / max(1.0, float(np.max(np.abs(ref))))


def compare(name, outputs, refs, claims_exact=True) -> tuple[str, float]:
    """Compare a path's outputs with the generated C's at every check point; print the max abs
    differences; record a failure when a path that claims exactness is off by > REL_TOL."""
    worst_rel, parts = 0.0, []
    labels = ("r", "dR/dz", "dR/dp")
    for got_pt, ref_pt in zip(outputs, refs):
        for k, (g, r) in enumerate(zip(got_pt, ref_pt)):
            d, rel = rel_err(g, r)
            parts.append((labels[k], d, rel))
            worst_rel = max(worst_rel, rel)
    summary = {}
    for lab, d, rel in parts:
        od, orel = summary.get(lab, (0.0, 0.0))
        summary[lab] = (max(od, d), max(orel, rel))
    text = ", ".join(f"{lab} {d:.1e} (rel {rel:.1e})" for lab, (d, rel) in summary.items())
    print(f"  check {name}: max |diff| vs C: {text}")
    if claims_exact and worst_rel > REL_TOL:
        FAILURES.append(f"{name}: max relative difference {worst_rel:.2e} > {REL_TOL:g} ({text})")
    return text, worst_rel


def fmt_t(t):
    if t is None:
        return "—"
    if t >= 1e-3:
        return f"{t * 1e3:.3g} ms"
    return f"{t * 1e6:.3g} µs"


def fmt_s(s):
    if s >= 0.1:
        return f"{s:.2f} s"
    return f"{s * 1e3:.0f} ms" if s >= 0.01 else f"{s * 1e3:.2g} ms"


def print_tables(sections, out=sys.stdout):
    for sec in sections:
        print(f"\n#### {sec.title}\n", file=out)
        print(f"| path | time per call | ratio to {sec.ref_label} | exact? | compile time | notes |", file=out)
        print("| --- | ---: | ---: | --- | --- | --- |", file=out)
        for r in sec.rows:
            ratio = "—" if (r.t is None or sec.ref is None) else f"{r.t / sec.ref.t:.3g}"
            print(f"| {r.path} | {fmt_t(r.t)} | {ratio} | {r.exact} | {r.compile} | {r.notes} |", file=out)


# ---- the state ---------------------------------------------------------------------------------


def one_stay_state():
    """(z, p, hand params, hand P) at Theta1 = 60 deg from the old closed-form statics."""
    params = GearParams()
    p = param_vector(params)
    hp = hand.GearParams()
    if not np.array_equal(p[: len(hand.param_vector(hp))], hand.param_vector(hp)):
        FAILURES.append("param_vector(GearParams()) differs from the baseline's parameter vector")
    hP = HandP.of(hp)
    st = hand.statics(np.array(math.radians(THETA1_DEG)), hP, unlock_force=0.0)
    if not bool(st.assembles):
        raise SystemExit("the baseline statics does not assemble at the benchmark angle")
    return st.z.reshape(-1).copy(), p, hp, hP


def two_stay_state(z1, p1, gear2):
    """A consistent two-stay point: the default stay plus its mirror image in X (A_X -> -A_X),
    each stay's state from the old statics, then F_act corrected (the strut moment row is affine
    in F_act) so that the strut moment balances both stays."""
    L1, L2 = layout_for(1), layout_for(2)
    hp = hand.GearParams()
    mirror = hp.replace(A=(-hp.A[0], hp.A[1], hp.A[2]), B=(-hp.B[0], *hp.B[1:]), E=(-hp.E[0], *hp.E[1:]))
    st = hand.statics(np.array(math.radians(THETA1_DEG)), HandP.of(mirror), unlock_force=0.0)
    zm = st.z.reshape(-1)
    pm = hand.param_vector(mirror)
    pv1 = dict(zip(L1.param_names, p1))
    pvm = dict(zip(L1.param_names, pm))
    p2 = np.array([pvm[n.split(".", 1)[1]] if n.startswith("stay2.") else pv1[n] for n in L2.param_names])
    z2 = np.array(
        [zm[L1.index[n.split(".", 1)[1]]] if n.startswith("stay2.") else z1[L1.index[n]] for n in L2.variable_names]
    )
    r, jz, _ = gear2.jacobian(z2, p2)
    row, col = L2.row["strut moment about X"], L2.index["F_act"]
    z2[col] -= r[row] / jz[row, col]
    return z2, p2


def perturbed(z, seed=1):
    rng = np.random.default_rng(seed)
    return z * (1 + 1e-3 * rng.standard_normal(z.size)) + 1e-3 * rng.standard_normal(z.size)


# ---- numba: a residual written for it (straight-line code traced from residual_rows) -----------


class _Sym:
    """A traced scalar: every operation appends one assignment to the trace."""

    __slots__ = ("e", "tr")

    def __init__(self, e, tr):
        self.e, self.tr = e, tr

    def _b(self, o, op, rev=False):
        a, b = (self.tr.term(o), self.e) if rev else (self.e, self.tr.term(o))
        return self.tr.node(f"{a} {op} {b}")

    def __add__(self, o):
        return self if (not isinstance(o, _Sym) and o == 0) else self._b(o, "+")

    def __radd__(self, o):
        return self if o == 0 else self._b(o, "+", True)

    def __sub__(self, o):
        return self._b(o, "-")

    def __rsub__(self, o):
        return self._b(o, "-", True)

    def __mul__(self, o):
        return self._b(o, "*")

    def __rmul__(self, o):
        return self._b(o, "*", True)

    def __truediv__(self, o):
        return self._b(o, "/")

    def __rtruediv__(self, o):
        return self._b(o, "/", True)

    def __pow__(self, k):
        return self._b(self, "*") if k == 2 else self._b(k, "**")

    def __neg__(self):
        return self.tr.node(f"-{self.e}")


class _Trace:
    def __init__(self):
        self.lines, self.memo = [], {}

    def term(self, x):
        if isinstance(x, _Sym):
            return x.e
        x = float(x)
        return f"({x!r})" if x < 0 else repr(x)

    def node(self, expr):
        name = self.memo.get(expr)
        if name is None:
            name = self.memo[expr] = f"t{len(self.memo)}"
            self.lines.append(f"    {name} = {expr}")
        return _Sym(name, self)

    def fn(self, name):
        return lambda x: self.node(f"{name}({self.term(x)})")


def numba_source(layout) -> tuple[str, int]:
    """Python source of ``res(x, out)`` for ``layout`` (x = z then p), traced from residual_rows;
    the elementary functions are the globals _sin, _cos, _tan, _sqrt, _fabs (chosen at exec time)."""
    tr = _Trace()
    ops = Ops(tr.fn("_sin"), tr.fn("_cos"), tr.fn("_tan"), tr.fn("_sqrt"), tr.fn("_fabs"))
    nz = layout.n_variables
    rows = residual_rows(ops, layout, lambda n: tr.node(f"x[{layout.index[n]}]"),
                         lambda n: tr.node(f"x[{nz + layout.param_index[n]}]"))  # fmt: skip
    body = tr.lines + [f"    out[{k}] = {tr.term(v)}" for k, v in enumerate(rows)]
    return "def res(x, out):\n" + "\n".join(body) + "\n", len(tr.lines)


def build_numba(numba, layout, z0, p0):
    """(residual, forward-difference r/Jz/Jp, complex-step r/Jz/Jp) as numpy-in/numpy-out callables
    over njit-compiled code, the compile times (first calls) and the size of the generated code."""
    import cmath

    src, n_lines = numba_source(layout)

    @numba.njit
    def csabs(x):  # |x| for the complex step: analytic continuation of fabs off 0 (x.real != 0)
        return x if x.real >= 0.0 else -x

    def make(g):
        ns = dict(g)
        exec(compile(src, f"<numba residual {layout.n_stays} stay(s)>", "exec"), ns)  # noqa: S102 (generated)
        return numba.njit(error_model="numpy")(ns["res"])

    res_r = make({"_sin": math.sin, "_cos": math.cos, "_tan": math.tan, "_sqrt": math.sqrt, "_fabs": abs})
    res_c = make({"_sin": cmath.sin, "_cos": cmath.cos, "_tan": cmath.tan, "_sqrt": cmath.sqrt, "_fabs": csabs})
    ne, nz = layout.n_equations, layout.n_variables
    nx = nz + len(layout.param_names)

    @numba.njit(error_model="numpy")
    def fd_jac(x, r, jac, xw, rw):  # forward differences, step sqrt(eps) max(1, |x_j|)
        res_r(x, r)
        xw[:] = x
        for j in range(nx):
            h = 1.4901161193847656e-08 * max(1.0, abs(x[j]))
            xw[j] = x[j] + h
            res_r(xw, rw)
            for i in range(ne):
                jac[i, j] = (rw[i] - r[i]) / h
            xw[j] = x[j]

    @numba.njit(error_model="numpy")
    def cs_jac(x, r, jac, xc, rc):  # complex step, h = 1e-30
        for j in range(nx):
            xc[j] = x[j]
        res_c(xc, rc)
        for i in range(ne):
            r[i] = rc[i].real
        for j in range(nx):
            xc[j] = complex(x[j], 1e-30)
            res_c(xc, rc)
            for i in range(ne):
                jac[i, j] = rc[i].imag / 1e-30
            xc[j] = x[j]

    x0 = np.concatenate((z0, p0)).astype(float)
    xw, rw = np.zeros(nx), np.zeros(ne)
    xc, rc = np.zeros(nx, complex), np.zeros(ne, complex)
    times = {}  # first calls: njit compiles for these argument types
    _, times["res"] = timed(call_of(res_r, x0, np.zeros(ne)))
    _, times["fd"] = timed(call_of(fd_jac, x0, np.zeros(ne), np.zeros((ne, nx)), xw, rw))
    _, times["cs"] = timed(call_of(cs_jac, x0, np.zeros(ne), np.zeros((ne, nx)), xc, rc))

    def residual(z, p):
        out = np.empty(ne)
        res_r(np.concatenate((z, p)), out)
        return out

    def jacobian(kernel, work):
        def rjp(z, p):
            r, jac = np.empty(ne), np.empty((ne, nx))
            kernel(np.concatenate((z, p)), r, jac, *work)
            return r, jac[:, :nz], jac[:, nz:]

        return rjp

    return residual, jacobian(fd_jac, (xw, rw)), jacobian(cs_jac, (xc, rc)), times, n_lines


def numba_generic_attempt(numba, layout):
    """Try njit on the generic ops-based code as it is; return one line per attempt."""
    import types

    from mlg_solver.gears import equations as eq

    ops = Ops(math.sin, math.cos, math.tan, math.sqrt, abs)
    zf, pf = numba.njit(lambda n: 1.0), numba.njit(lambda n: 1.0)  # the name -> value accessors
    # 2: every helper of equations.py njit-compiled too (copies over a private namespace)
    ns = dict(vars(eq))
    for name, f in list(ns.items()):
        if isinstance(f, types.FunctionType) and f.__module__ == eq.__name__:
            ns[name] = numba.njit(types.FunctionType(f.__code__, ns, name, f.__defaults__, f.__closure__))
    reasons = []
    for label, fn in (("njit(residual_rows)", numba.njit(residual_rows)),
                      ("njit(residual_rows) with every helper njit too", ns["residual_rows"])):  # fmt: skip
        try:
            fn(ops, layout, zf, pf)
            reasons.append(f"{label}: compiled")
        except Exception as exc:  # noqa: BLE001 (numba.core.errors.TypingError and friends)
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            keys = ("Untyped", "non-precise", "Cannot", "Unknown attribute", "No implementation")
            msg = next((ln for ln in lines if any(k in ln for k in keys)), lines[0] if lines else "")
            reasons.append(f"{label}: {type(exc).__name__}: {msg[:160]}")
    return reasons


def optional(module, label, sections):
    """The module, imported lazily; None (and a "not installed" row in each section) without it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        for sec in sections:
            sec.rows.append(Row(label, None, "—", "—", f"not installed (pip install {module})"))
        return None


# ---- main --------------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter timing blocks (noisier)")
    ap.add_argument("--no-fresh-build", action="store_true",
                    help="do not time a fresh C build (about 35 s for 1 and 2 stays)")  # fmt: skip
    ap.add_argument("--markdown", metavar="PATH", help="also write the tables to PATH")
    args = ap.parse_args(argv)
    timing = Timing(0.005, 7) if args.quick else Timing()
    T = call_of

    print(
        f"# bench_derivatives: {platform.python_version()}, numpy {np.__version__}, "
        f"{platform.machine()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, {sys.prefix}"
    )
    L1, L2 = layout_for(1), layout_for(2)
    z, p, hp, hP = one_stay_state()
    zs = [z, perturbed(z)]

    # (c) reference: CasADi-generated C through ctypes
    log("generated C: fresh build and load" if not args.no_fresh_build else "generated C: load")
    compile_c = {}
    if not args.no_fresh_build:
        with tempfile.TemporaryDirectory() as tmp:
            for n in (1, 2):
                _, compile_c[n] = timed(call_of(gc.build, n, os.path.join(tmp, "fresh")))
    g1, load1 = timed(lambda: gc.CompiledGear(1, "c"))
    g2, load2 = timed(lambda: gc.CompiledGear(2, "c"))
    z2, p2 = two_stay_state(z, p, g2)
    z2s = [z2, perturbed(z2)]
    ref1 = [g1.jacobian(x, p) for x in zs]
    ref2 = [g2.jacobian(x, p2) for x in z2s]
    print(f"  state: Theta1 = {THETA1_DEG} deg, max |R| 1 stay {np.abs(ref1[0][0]).max():.1e}, "
          f"2 stays {np.abs(ref2[0][0]).max():.1e} (consistent points); perturbed copies for the checks")  # fmt: skip

    def c_compile(n, load):
        fresh = (
            f"{fmt_s(compile_c[n])} fresh build (codegen + gcc -O1, res/jac/hess)" if n in compile_c else "not timed"
        )
        return f"{fresh}; load {fmt_s(load)}"

    full = Section("residual + dR/dz + dR/dp, one stay (39 x 41 and 39 x 32), fresh numpy arrays", "hand code")
    resid = Section("residual only, one stay", "hand residual")
    two = Section("residual + dR/dz + dR/dp, two stays (73 x 77 and 73 x 49)", "hand code (one stay)")
    solve = Section("one dense solve of the 39 x 39 Newton system (Theta1 and F_unlock fixed)", "hand code r+J+dp")

    # (a) the retired hand-written model
    log("hand code")

    def hand_full(x=z):
        geo = hand_model._Geo(x, hP)
        return hand_model.residual(x, hP, geo), hand_model.jacobian(x, hP, geo), hand_model.dparams(x, hp)

    def hand_rj(x=z):
        geo = hand_model._Geo(x, hP)
        return hand_model.residual(x, hP, geo), hand_model.jacobian(x, hP, geo)

    compare("hand", [hand_full(x) for x in zs], ref1)
    full.ref = Row("(a) hand numpy/math: residual + jacobian + dparams", T(hand_full),
                   "yes (hand-derived; dR/dp complex step, exact to rounding)", "none",
                   "Python floats via math for one point; dparams = 32 complex residuals")  # fmt: skip
    full.rows.append(full.ref)
    full.rows.append(Row("(a) hand: residual + jacobian only (shared _Geo)", T(hand_rj), "yes", "none",
                         "what Newton needed; part of the row above"))  # fmt: skip
    full.rows.append(Row("(a) hand: dparams only", T(hand_model.dparams, z, hp), "yes (to rounding)", "none",
                         "part of the first row"))  # fmt: skip
    resid.ref = Row("(a) hand: residual", T(hand_model.residual, z, hP), "—", "none", "")
    resid.rows.append(resid.ref)

    # (b) CasADi Function on its virtual machine
    log("CasADi VM")
    import casadi as ca

    for n, sec, zz, pp, refs in ((1, full, zs, p, ref1), (2, two, z2s, p2, ref2)):
        gv, t_sx = timed(call_of(gc.CompiledGear, n, "casadi"))
        compare(f"casadi VM {n} stay(s)", [gv.jacobian(x, pp) for x in zz], refs)
        fj = gv._fns["jac"]
        zdm, pdm = ca.DM(zz[0]), ca.DM(pp)
        note = f"SX graph + AD + Function ({fmt_s(t_sx)})"
        sec.rows.append(Row("(b) CasADi Function (VM), DM in / DM out: no numpy conversion", T(fj, zdm, pdm),
                            "yes (AD)", fmt_s(t_sx), note))  # fmt: skip
        sec.rows.append(Row("(b) CasADi Function (VM), numpy in / DM out", T(fj, zz[0], pp), "yes (AD)",
                            fmt_s(t_sx), "input conversion only"))  # fmt: skip
        sec.rows.append(
            Row(
                "(b) CasADi Function (VM), numpy in / numpy out (CompiledGear backend='casadi')",
                T(gv.jacobian, zz[0], pp),
                "yes (AD)",
                fmt_s(t_sx),
                "what a caller gets",
            )
        )
        if n == 1:
            fr = gv._fns["res"]
            compare("casadi VM residual", [(gv.residual(x, p),) for x in zs], ref1)
            resid.rows.append(Row("(b) CasADi Function (VM), numpy in / numpy out", T(gv.residual, z, p),
                                  "—", fmt_s(t_sx), ""))  # fmt: skip
            resid.rows.append(Row("(b) CasADi Function (VM), DM in / DM out", T(fr, zdm, pdm), "—",
                                  fmt_s(t_sx), ""))  # fmt: skip

    # (c) generated C through ctypes
    for n, sec, g, zz, pp, load in ((1, full, g1, zs, p, load1), (2, two, g2, z2s, p2, load2)):
        compile_txt = c_compile(n, load)

        def raw(g=g, x=zz[0], pp=pp):
            g._set(x, pp)
            g._jac()

        sec.rows.append(
            Row(
                "(c) CasADi-generated C via ctypes: CompiledGear.jacobian",
                T(g.jacobian, zz[0], pp),
                "yes (AD) — the reference",
                compile_txt,
                "numpy in, fresh numpy out (3 copies)",
            )
        )
        sec.rows.append(Row("(c) generated C via ctypes, raw call into preallocated buffers", T(raw), "yes (AD)",
                            compile_txt, "no copies out; lower bound of the ctypes path"))  # fmt: skip
    resid.rows.append(Row("(c) generated C via ctypes: CompiledGear.residual", T(g1.residual, z, p), "—",
                          c_compile(1, load1), ""))  # fmt: skip

    # (d) JAX on CPU
    log("JAX")
    jax = optional("jax", "(d) JAX jit(jacfwd), CPU", (full, resid, two))
    if jax is not None:
        jax.config.update("jax_enable_x64", True)
        import jax.numpy as jnp

        jops = Ops(jnp.sin, jnp.cos, jnp.tan, jnp.sqrt, jnp.abs)

        def jax_f(layout):
            def f(zv, pv):
                rows = residual_rows(jops, layout, lambda n: zv[layout.index[n]], lambda n: pv[layout.param_index[n]])
                return jnp.stack([jnp.asarray(r, dtype=jnp.float64) for r in rows])

            return f

        dev = jax.devices()[0]
        for n, sec, layout, zz, pp, refs in ((1, full, L1, zs, p, ref1), (2, two, L2, z2s, p2, ref2)):
            f = jax_f(layout)

            def rjp(zv, pv, f=f):
                return f(zv, pv), jax.jacfwd(f, 0)(zv, pv), jax.jacfwd(f, 1)(zv, pv)

            _, t_lower = timed(call_of(lambda a, b, rjp=rjp: jax.jit(lambda u, v: rjp(u, v)).lower(a, b), zz[0], pp))
            jj = jax.jit(rjp)

            def call(x, pp=pp, jj=jj):
                out = jax.block_until_ready(jj(x, pp))
                return tuple(np.asarray(o) for o in out)

            _, t_first = timed(call_of(call, zz[0]))
            log(f"JAX {n} stay(s): trace {t_lower:.1f} s, first call {t_first:.1f} s")
            compare(f"jax {n} stay(s)", [call(x) for x in zz], refs)
            zj, pj = jax.device_put(zz[0], dev), jax.device_put(pp, dev)
            ctext = f"{fmt_s(t_first)} first call (trace {fmt_s(t_lower)} + XLA compile)"
            sec.rows.append(
                Row(
                    "(d) JAX jit(jacfwd in z and p), CPU, numpy in / numpy out",
                    T(call, zz[0]),
                    "yes (AD)",
                    ctext,
                    f"float64, block_until_ready; jax {jax.__version__}",
                )
            )
            sec.rows.append(Row("(d) JAX jit(jacfwd), device arrays in / out, no conversion",
                                T(lambda jj=jj, a=zj, b=pj: jax.block_until_ready(jj(a, b))), "yes (AD)", ctext,
                                "lower bound of the JAX path"))  # fmt: skip
            if n == 1:
                jr = jax.jit(f)
                _, t_r = timed(call_of(lambda jr: jax.block_until_ready(jr(z, p)), jr))
                compare("jax residual", [(np.asarray(jr(x, p)),) for x in zs], ref1)
                resid.rows.append(Row("(d) JAX jit(residual), numpy in / numpy out",
                                      T(lambda jr=jr: np.asarray(jax.block_until_ready(jr(z, p)))), "—",
                                      f"{fmt_s(t_r)} first call", ""))  # fmt: skip

    # (e) numba
    log("numba")
    numba = optional("numba", "(e) numba njit", (full, resid, two))
    if numba is not None:
        reasons, t_try = timed(lambda: numba_generic_attempt(numba, L1))
        generic_ok = all(r.endswith(": compiled") for r in reasons)
        for r in reasons:
            print(f"  numba on the generic ops-based residual_rows: {r}")
        why = "; ".join(r.replace("TypingError: ", "") for r in reasons)
        full.rows.append(Row("(e) numba njit on the generic ops-based residual_rows", None, "—",
                             f"{fmt_s(t_try)} (attempts)",
                             "compiled" if generic_ok else
                             f"**numba cannot compile it** ({why}): the Ops dataclass, the GearLayout, the "
                             "name -> value accessors, name-keyed dicts and SimpleNamespace results are not "
                             "typable in nopython mode"))  # fmt: skip
        for n, layout, zz, pp, refs in ((1, L1, zs, p, ref1), (2, L2, z2s, p2, ref2)):
            (nres, nfd, ncs, nt, n_lines), t_build = timed(call_of(build_numba, numba, layout, zz[0], pp))
            sec = full if n == 1 else two
            log(f"numba {n} stay(s): built in {t_build:.1f} s ({nt})")
            gen = f"straight-line code traced from residual_rows ({n_lines} assignments)"
            t_gen = t_build - sum(nt.values())
            if n == 1:
                compare("numba residual", [(nres(x, p),) for x in zs], ref1)
                resid.rows.append(
                    Row(
                        "(e) numba njit residual written for it",
                        T(nres, z, p),
                        "—",
                        f"{fmt_s(nt['res'])} njit (+{fmt_s(t_gen)} trace/codegen)",
                        gen,
                    )
                )
            _, rel = compare(f"numba FD {n} stay(s)", [nfd(x, pp) for x in zz], refs, claims_exact=False)
            sec.rows.append(Row("(e) numba njit residual + forward-difference Jacobian", T(nfd, zz[0], pp),
                                f"**no**: forward differences (rel err {rel:.0e}); does not meet the exact-derivative requirement",
                                f"{fmt_s(nt['res'] + nt['fd'])} njit",
                                f"{len(pp) + layout.n_variables + 1} real residuals; {gen}"))  # fmt: skip
            compare(f"numba complex step {n} stay(s)", [ncs(x, pp) for x in zz], refs)
            sec.rows.append(Row("(e) numba njit complex-step Jacobian (residual written for it)",
                                T(ncs, zz[0], pp), "yes to rounding (complex step, h = 1e-30)",
                                f"{fmt_s(nt['cs'])} njit (complex residual)",
                                f"{len(pp) + layout.n_variables + 1} complex residuals; fabs -> complex-step-safe "
                                "sign flip; not the generic code"))  # fmt: skip

    # dense solves of the Newton system, for scale
    log("dense solves")
    import scipy.linalg as sla
    from scipy.linalg import lapack

    keep = [i for i, nm in enumerate(L1.variable_names) if nm not in ("theta1", "F_unlock")]
    A = np.ascontiguousarray(ref1[1][1][:, keep])
    b = ref1[1][0].copy()
    x_ref = np.linalg.solve(A, b)
    lu = sla.lu_factor(A)
    cond = np.linalg.cond(A)
    for name, fn in (
        ("numpy.linalg.solve", lambda: np.linalg.solve(A, b)),
        ("scipy.linalg.lapack.dgesv", lambda: lapack.dgesv(A, b)[2]),
        ("scipy.linalg.lu_factor + lu_solve", lambda: sla.lu_solve(sla.lu_factor(A), b)),
        ("scipy.linalg.lu_solve only (factorisation reused)", lambda: sla.lu_solve(lu, b)),
    ):
        x = fn()
        err = np.abs(x - x_ref).max() / np.abs(x_ref).max()
        solve.rows.append(Row(name, T(fn), f"rel diff {err:.0e}", "—", f"cond(A) = {cond:.1e}"))
    solve.ref = full.ref
    two.ref = full.ref

    sections = [full, resid, two, solve]
    rows = [r for sec in sections for r in sec.rows]
    log(f"timing {sum(callable(r.t) for r in rows)} paths: {timing.repeats} interleaved rounds of "
        f"~{timing.block * 1e3:.0f} ms blocks")  # fmt: skip
    timing.measure(rows)
    print_tables(sections)
    if args.markdown:
        with open(args.markdown, "w") as fh:
            print_tables(sections, fh)
    if FAILURES:
        print("\nFAIL: derivatives differ from the generated C's:", file=sys.stderr)
        for f in FAILURES:
            print("  " + f, file=sys.stderr)
        return 1
    log(f"done; load average {os.getloadavg()[0]:.1f}")
    print(f"\nall exact paths agree with the generated C to {REL_TOL:g} relative")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except Exception:  # noqa: BLE001 (fail loudly, with the trace)
        traceback.print_exc()
        sys.exit(2)
