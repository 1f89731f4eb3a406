"""Benchmark: our pseudo-arclength engine (mlg_solver.numerics.continuation) vs AUTO-07p (through bifpy).

Both engines continue the SAME scaled gear problem from the SAME start point with the same Newton
tolerances, and report wall time, point count, model-call counts and the folds of F_act they find:

  * the problem: GearProblem(GearParams()) (39 equations, lam = actuator force F_act [N]) in
    scaled variables x = u / u_scale, p = F_act / lam_scale, rows multiplied by the row scales w:
        G(x, p) = w * R(s_u x, s_l p),  G_x = diag(w) J diag(s_u),  G_p = w * R_lam s_l.
    AUTO has no variable scaling, so our engine gets the wrapper too (u_scale = None, lam_scale = 1,
    residual_scale = None): both measure arclength in the same coordinates.
  * the branch: from the equilibrium at Theta1 = 89.5 deg, towards decreasing F_act, down to
    Theta1 = 0 exactly (ours: state bound on x[THETA1_U]; AUTO: PVLS copies Theta1 into PAR(2) and
    UZSTOP={2: 0} stops the run at the located zero). Theta1 has u_scale = 1, so x[THETA1_U] is
    Theta1 in rad.
  * tolerances: ours newton_tol = 1e-10 on the scaled residual, fold_tol = 1e-10; AUTO EPSL = EPSU =
    1e-10, EPSS = 1e-8, analytic Jacobian (JAC = 1, the same G_x / G_p callbacks).
  * fold values: AUTO prints 11 significant digits; its PVLS hook logs every converged point in full
    double precision (state and PAR(1)), and the logged point nearest the LP label is taken. The
    smallest singular value of G_x there is printed as an independent check that it is a fold.
  * timing: median of --repeat runs of each engine in this process. AUTO's time is the whole
    bifpy.auto.run() call: fork of a child, ctypes callbacks, fort.7/8/9 written to a temp dir and
    parsed. Its "compute" time (first model callback to last PVLS call, measured in the child) is
    printed too, to separate that fixed overhead from the continuation proper.

Ours is timed twice: through the wrapper (both engines calling the same Python callbacks: the
algorithms compared), and on the product's path (GearProblem itself with the same scaled norm,
residual scale and tolerances: its compiled corrector does Newton and the tangent of each step in
one C call over the generated code). The folds of both are compared with AUTO's.

bifpy is not a project dependency; without it this script prints how to install it and exits 0.

Run:  <python with bifpy> bench/bench_auto.py [--repeat 3]
e.g.  /tmp/bifpy_probe/venv/bin/python bench/bench_auto.py
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import resource
import statistics
import sys
import time
import traceback

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

try:
    from bifpy import auto
except ImportError as exc:  # pragma: no cover - depends on the interpreter
    print(f"bifpy is not importable ({exc}); nothing to compare against.\n"
          "Install it into a separate venv (it builds AUTO-07p with gfortran, ~30 s):\n"
          "  apt-get install -y gfortran && python3 -m venv /tmp/autovenv && "
          "/tmp/autovenv/bin/pip install bifpy numpy\n"
          "then run: /tmp/autovenv/bin/python bench/bench_auto.py")
    sys.exit(0)

from mlg_solver.numerics.continuation import ContinuationOptions, run_continuation  # noqa: E402
from mlg_solver.analysis.equilibrium import solve  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402
from mlg_solver.analysis.problem import THETA1_U, GearProblem  # noqa: E402

THETA_START = math.radians(89.5)
NEWTON_TOL = 1e-10
# Step lengths chosen so that both engines put ~200 points on the branch 89.5 deg -> 0 deg.
OURS_DS, OURS_DS_MAX = 0.005, 0.025
AUTO_DS, AUTO_DS_MAX = 0.005, 0.025

# Fork-shared counters (AUTO's callbacks run in a forked child): residual, jacobian, dparam,
# jacobian_derivative, pvls calls; times: first callback, last pvls.
COUNT = mp.RawArray("l", 5)
TIMES = mp.RawArray("d", 2)
LOGMAX = 20000
N = 39
PLOG = mp.RawArray("d", (N + 1) * LOGMAX)  # per PVLS call: x (N), p


class ScaledGear:
    """G(x, p) = w * R(s_u x, s_l p): the gear in scaled variables and rows, for both engines."""

    def __init__(self, pr: GearProblem):
        self.pr = pr
        self.su = np.asarray(pr.u_scale(), dtype=float)
        self.sl = float(pr.lam_scale())
        self.w = np.asarray(pr.w, dtype=float)
        self.n = self.su.size
        assert self.n == N, f"the shared PVLS log is sized for {N} states, the problem has {self.n}"

    def residual(self, x, p):
        COUNT[0] += 1
        return self.w * self.pr.residual(self.su * x, self.sl * p)

    def jacobian(self, x, p):
        COUNT[1] += 1
        return (self.w[:, None] * self.pr.jacobian(self.su * x, self.sl * p)) * self.su

    def dparam(self, x, p):
        COUNT[2] += 1
        return self.w * self.pr.dparam(self.su * x, self.sl * p) * self.sl

    def jacobian_derivative(self, x, p, wx, wp):
        """d/deps G_x(x + eps wx, p + eps wp) (exact: complex step of the analytic Jacobian)."""
        COUNT[3] += 1
        d = self.pr.jacobian_derivative(self.su * x, self.sl * p, self.su * np.asarray(wx), self.sl * wp)
        return (self.w[:, None] * d) * self.su


def reset_counters():
    for i in range(len(COUNT)):
        COUNT[i] = 0
    TIMES[0] = TIMES[1] = 0.0


def timed(fn):
    """(wall, cpu, result, counters) of fn(); cpu includes reaped children (AUTO's forked run)."""
    reset_counters()
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    c0 = time.process_time()
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - c0 + (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, out, list(COUNT)


# ------------------------------------------------------------------------------------------------
# Our engine


def run_ours(g: ScaledGear, x0, p0, ds_max=OURS_DS_MAX):
    opts = ContinuationOptions(ds=min(OURS_DS, ds_max), ds_max=ds_max, newton_tol=NEWTON_TOL, fold_tol=1e-10,
                               state_bounds=((THETA1_U, 0.0, THETA_START),), max_steps=5000)
    return run_continuation(g, x0, p0, opts, direction=-1)


def run_ours_native(g: ScaledGear, x0, p0, ds_max=OURS_DS_MAX):
    """The product's path: GearProblem itself (its compiled corrector: Newton and the tangent of a
    step in one C call) with the same scaled norm, residual scale, tolerances and stop as the
    wrapper gives both engines (u_scale = s_u, lam_scale = s_l, residual_scale = 1 / w)."""
    opts = ContinuationOptions(ds=min(OURS_DS, ds_max), ds_max=ds_max, newton_tol=NEWTON_TOL, fold_tol=1e-10,
                               state_bounds=((THETA1_U, 0.0, THETA_START),), max_steps=5000,
                               u_scale=tuple(g.su), lam_scale=g.sl, residual_scale=tuple(1.0 / g.w))  # fmt: skip
    return run_continuation(g.pr, g.su * x0, g.sl * p0, opts, direction=-1)


# ------------------------------------------------------------------------------------------------
# AUTO-07p through bifpy


def guarded(f):
    """A callback exception kills the AUTO child (-> auto.AutoError) instead of AUTO going on with
    garbage (ctypes swallows callback exceptions)."""
    def wrapper(*args):
        try:
            return f(*args)
        except BaseException:
            traceback.print_exc()
            os._exit(70)
    return wrapper


def auto_callbacks(g: ScaledGear, x0, p0):
    def func(x, par):
        if TIMES[0] == 0.0:
            TIMES[0] = time.perf_counter()
        return g.residual(np.array(x), float(par[0]))

    def jac(x, par):
        x = np.array(x)
        p = float(par[0])
        return g.jacobian(x, p), g.dparam(x, p).reshape(-1, 1)

    def stpnt(x, par, t):
        x[:] = x0
        par[0] = p0
        par[1] = x0[THETA1_U]

    def pvls(x, par, extras):
        par[1] = x[THETA1_U]  # PAR(2) = Theta1 [rad], for UZSTOP
        k = COUNT[4]
        if k < LOGMAX:
            PLOG[(N + 1) * k:(N + 1) * k + N] = np.asarray(x, dtype=float)
            PLOG[(N + 1) * k + N] = par[0]
        COUNT[4] = k + 1
        TIMES[1] = time.perf_counter()

    return guarded(func), guarded(jac), guarded(stpnt), guarded(pvls)


def run_auto(g: ScaledGear, x0, p0, ds_max=AUTO_DS_MAX):
    func, jac, stpnt, pvls = auto_callbacks(g, x0, p0)
    settings = dict(
        ips=auto.IPS_ALGEBRAIC_SYSTEM, ndim=g.n, npar=2,
        nmx=5000, npr=0,
        ilp=1,            # detect and locate folds (LP)
        isp=0,            # no branch-point detection (ours has none either)
        jac=1,            # analytic G_x and G_p
        ds=-min(AUTO_DS, ds_max),  # negative: start towards decreasing PAR(1) = F_act
        dsmin=1e-6, dsmax=ds_max, iads=1,
        rl0=-10.0, rl1=10.0, a0=0.0, a1=1e30,
        epsl=NEWTON_TOL, epsu=NEWTON_TOL, epss=1e-8,
        itmx=8, itnw=7, nwtn=3,
    )
    return auto.run(func, stpnt, settings, icu=[1], jac=jac, pvls=pvls, uzstop={2: 0.0})


def auto_log():
    k = min(COUNT[4], LOGMAX)
    return np.frombuffer(PLOG, dtype=float)[: (N + 1) * k].reshape(k, N + 1).copy()


def auto_folds(result, log):
    """[(kind, p, theta1, x, point_number, printed p)] of AUTO's LP labels; p, theta1, x at full
    precision from the PVLS log."""
    folds = []
    pts = [p for b in result.branches for p in b.points]
    for b in result.branches:
        for pt in b.labeled_points:
            if pt.point_type is not auto.PointType.FOLD:
                continue
            p_lab = pt.parameters[0]
            xe = np.asarray(pt.extended_state, dtype=float)
            # nearest logged point to the label, in (p, x) relative to the printed precision
            d = np.abs(log[:, N] - p_lab) / max(abs(p_lab), 1.0) + np.max(
                np.abs(log[:, :N] - xe) / np.maximum(np.abs(xe), 1.0), axis=1)
            row = log[int(np.argmin(d))]
            i = next(j for j, q in enumerate(pts) if q is pt)
            before = pts[i - 1].parameters[0] if i > 0 else p_lab
            kind = "maximum" if p_lab > before else "minimum"
            folds.append((kind, float(row[N]), float(row[THETA1_U]), row[:N].copy(), pt.point_number, p_lab))
    return folds


# ------------------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed runs of each engine (median)")
    ap.add_argument("--ds-max-ours", type=float, default=OURS_DS_MAX,
                    help=f"our ds_max (default {OURS_DS_MAX}: ~200 points)")
    ap.add_argument("--ds-max-auto", type=float, default=AUTO_DS_MAX,
                    help=f"AUTO's DSMAX (default {AUTO_DS_MAX}: ~200 points; AUTO can mislocate "
                         "folds with large steps)")
    args = ap.parse_args()

    params = GearParams()
    pr = GearProblem(params)
    g = ScaledGear(pr)
    e = solve(params, THETA_START)
    u0 = pr.state_of(e.z)
    x0 = u0 / g.su
    p0 = float(e.actuator_force) / g.sl
    print(f"start: Theta1 = {math.degrees(x0[THETA1_U]):.4f} deg, F_act = {p0 * g.sl:.6f} N, "
          f"|G(x0, p0)|_inf = {np.max(np.abs(g.residual(x0, p0))):.1e}")

    print(f"settings: ours ds_max = {args.ds_max_ours}, AUTO DSMAX = {args.ds_max_auto}; "
          f"median of {args.repeat} runs each")
    run_ours(g, x0, p0, args.ds_max_ours)  # warm-up (imports, caches)
    # Interleaved runs, so that load from other processes hits both engines alike.
    run_ours_native(g, x0, p0, args.ds_max_ours)
    w_ours, cpu_ours, w_auto, cpu_auto, compute, w_nat = [], [], [], [], [], []
    for _ in range(args.repeat):
        wall, cpu, br, c_ours = timed(lambda: run_ours(g, x0, p0, args.ds_max_ours))
        w_ours.append(wall)
        cpu_ours.append(cpu)
        wall, _cpu, br_nat, _c = timed(lambda: run_ours_native(g, x0, p0, args.ds_max_ours))
        w_nat.append(wall)
        wall, cpu, res, c_auto = timed(lambda: run_auto(g, x0, p0, args.ds_max_auto))
        w_auto.append(wall)
        cpu_auto.append(cpu)
        compute.append(TIMES[1] - TIMES[0])
    med = statistics.median
    t_ours, t_auto, compute_auto = med(w_ours), med(w_auto), med(compute)
    log = auto_log()

    # -- our branch
    n_ours = len(br.lam)
    th_end_ours = br.u[-1, THETA1_U]
    print(f"\nours   : {n_ours} points, stop {br.stop.reason.value} ({br.stop.message}), "
          f"Theta1 end = {math.degrees(th_end_ours):.3g} deg")
    print(f"         wall median {t_ours:.3f} s  (runs: {', '.join(f'{t:.3f}' for t in w_ours)}); "
          f"CPU median {med(cpu_ours):.3f} s")
    print(f"         Newton iterations {br.n_newton} (all: steps, rejected steps, fold/bound location); "
          f"calls: residual {c_ours[0]}, jacobian {c_ours[1]}, dparam {c_ours[2]}, "
          f"jacobian_derivative {c_ours[3]} (fold location only); residual calls/point {c_ours[0] / len(br.lam):.2f}")
    for f in br.folds:
        sv = np.linalg.svd(g.jacobian(f.u, f.lam), compute_uv=False)
        print(f"         fold {f.kind:7s}: F_act = {f.lam * g.sl!r} N  Theta1 = {math.degrees(f.u[THETA1_U])!r} deg"
              f"  located={f.located}; sigma_min/sigma_max(G_x) = {sv[-1] / sv[0]:.1e}, "
              f"|G|_inf = {f.residual_norm:.1e}")

    t_nat = med(w_nat)
    nat_native = g.pr.native_corrector() is not None
    print(f"\nours, the product's path (GearProblem, compiled corrector {'on' if nat_native else 'NOT available'}): "
          f"{len(br_nat.lam)} points, wall median {t_nat:.3f} s (runs: {', '.join(f'{t:.3f}' for t in w_nat)})")
    for f in br_nat.folds:
        twin = min(br.folds, key=lambda h: abs(h.lam * g.sl - f.lam))
        print(f"         fold {f.kind:7s}: F_act = {f.lam!r} N (rel diff to the wrapper's "
              f"{abs(f.lam - twin.lam * g.sl) / abs(f.lam):.1e})")

    # -- AUTO's branch
    pts = [p for b in res.branches for p in b.points]
    n_auto = len(pts)
    last = pts[-1]
    print(f"\nAUTO   : {n_auto} points, last label {last.point_type.name} "
          f"(PAR(2) = Theta1 = {math.degrees(last.all_parameters[1]):.3g} deg)")
    print(f"         wall median {t_auto:.3f} s  (runs: {', '.join(f'{t:.3f}' for t in w_auto)}); "
          f"CPU median {med(cpu_auto):.3f} s (parent + child)\n"
          f"         of which compute in the child (first callback -> last PVLS): median {compute_auto:.3f} s; "
          f"fork/startup/fort.7-9 output/parse overhead ~{t_auto - compute_auto:.3f} s")
    print(f"         calls: func {c_auto[0]} (= residual), jac {c_auto[1]} (each = jacobian + dparam), "
          f"PVLS {c_auto[4]}; func calls/point {c_auto[0] / n_auto:.2f}\n"
          f"         (every func call also evaluates the Jacobian: one call = one Newton iteration, "
          f"tangent or location evaluation)")
    folds_a = auto_folds(res, log)
    for kind, p, th, x, ptn, p_lab in folds_a:
        sv = np.linalg.svd(g.jacobian(x, p), compute_uv=False)
        print(f"         fold {kind:7s}: F_act = {p * g.sl!r} N  Theta1 = {math.degrees(th)!r} deg  (PT {ptn}, "
              f"printed PAR(1) {p_lab!r}); sigma_min/sigma_max(G_x) = {sv[-1] / sv[0]:.1e}, "
              f"|G|_inf = {np.max(np.abs(g.residual(x, p))):.1e}")

    # -- comparison
    print("\ncomparison (goals: the product's path >= 10x faster than AUTO through bifpy; folds agree to 1e-8 "
          "relative)")
    ratio = t_auto / t_ours
    cratio = med(cpu_auto) / med(cpu_ours)
    print(f"  speed (wall, whole auto.run() incl. fork): AUTO / ours = {t_auto:.3f} / {t_ours:.3f} = {ratio:.2f}x  "
          "(both engines calling the same Python callbacks)")
    print(f"  speed (CPU time):                          AUTO / ours = {med(cpu_auto):.3f} / {med(cpu_ours):.3f} "
          f"= {cratio:.2f}x")
    print(f"  speed (AUTO compute only, no fork/parse):  AUTO / ours = {compute_auto / t_ours:.2f}x")
    print(f"  speed, the product's path (wall):           AUTO / ours = {t_auto:.3f} / {t_nat:.3f} = "
          f"{t_auto / t_nat:.2f}x  [{'MET' if t_auto / t_nat >= 10.0 else 'NOT MET'}] "
          f"(AUTO compute only: {compute_auto / t_nat:.2f}x)")
    print(f"  model evaluations (residual + Jacobian + dF/dF_act triples): ours {c_ours[0]}, AUTO {c_auto[0]} "
          f"(ratio {c_auto[0] / c_ours[0]:.2f})")
    print(f"  points: ours {n_ours}, AUTO {n_auto}")
    worst = 0.0
    for f in br.folds:
        cands = [a for a in folds_a if a[0] == f.kind]
        if not cands:
            print(f"  fold {f.kind}: AUTO found no matching LP")
            worst = math.inf
            continue
        kind, p, th, _x, _ptn, _pl = min(cands, key=lambda a: abs(a[1] - f.lam))
        rl = abs(p - f.lam) / abs(f.lam)
        rt = abs(th - f.u[THETA1_U]) / abs(f.u[THETA1_U])
        worst = max(worst, rl, rt)
        print(f"  fold {kind:7s}: rel diff F_act {rl:.1e}, Theta1 {rt:.1e} "
              f"(|dTheta1| = {math.degrees(abs(th - f.u[THETA1_U])):.1e} deg)")
    if len(folds_a) != len(br.folds):
        print(f"  fold counts differ: ours {len(br.folds)}, AUTO {len(folds_a)}")
        worst = math.inf
    print(f"  fold agreement: worst relative difference {worst:.1e}  [{'MET' if worst <= 1e-8 else 'NOT MET'}]")


if __name__ == "__main__":
    main()
