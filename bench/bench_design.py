"""Benchmark of `mlg design` against one retraction branch, in the same run (a script, not a timed test).

Prints, each the best of ``--repeat`` runs in this process after a warm-up, and as a ratio to the
default retraction branch (89.5 -> 0 deg by continuation, both folds located):

  * the branch itself (the baseline of every ratio);
  * the exact sensitivities of that branch (peak, efficiency, stroke, work to the 3 actuator and
    9 hardpoint coordinates: adjoint solves at the candidates and at the work's 1024 nodes);
  * the paper's (b, psi_d) problem: DesignEvaluator (one branch + closed-form samples) + optimise;
  * the (a, b, psi_d) problem, the same;
  * (b, psi_d) with a hardpoint coordinate (B_s +- 5 cm), which recomputes the statics per design;
  * the brute-force grid of the check (1 % L1 x 0.5 deg, refined twice);
  * the load cases of gears/cases_example.toml (one branch per case).

Run: .venv/bin/python bench/bench_design.py [--repeat N]
"""

from __future__ import annotations

import argparse
import time


def best_of(fn, repeat):
    fn()  # warm-up
    out = None
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    from mlg_solver.analysis.cases import run_cases
    from mlg_solver.analysis.design import DesignEvaluator, DesignSpec, grid_search, optimise
    from mlg_solver.analysis.retraction import compute_branch
    from mlg_solver.analysis.sensitivity import branch_sensitivity
    from mlg_solver.gears.gearfile import read_gear_file
    from mlg_solver.gears.params import GearParams

    p = GearParams()
    t_branch, br = best_of(lambda: compute_branch(p), args.repeat)
    rows = [("one retraction branch (baseline)", t_branch, f"{len(br.theta1)} points")]
    t, _ = best_of(lambda: branch_sensitivity(br), args.repeat)
    rows.append(("sensitivities of that branch, 12 coordinates", t, ""))

    def design(spec):
        def run():
            return optimise(p, spec, evaluator=DesignEvaluator(p, spec))
        return run

    specs = [("design (b, psi_d)", DesignSpec(variables=("b", "psi_d"))),
             ("design (a, b, psi_d)", DesignSpec()),
             ("design (b, psi_d, B_s)", DesignSpec(variables=("b", "psi_d", "B_s"), bounds={"B_s": (p.B[1] - 0.05, p.B[1] + 0.05)}))]  # fmt: skip
    results = {}
    for label, spec in specs:
        t, res = best_of(design(spec), args.repeat)
        results[label] = res
        rows.append((label, t, f"peak {res.optimum.peak_force / 1e3:.3f} kN, {res.iterations} iterations, "
                               f"{res.n_evaluations} evaluations"))  # fmt: skip
    spec = specs[0][1]
    t, grid = best_of(lambda: grid_search(p, spec), max(1, args.repeat // 2))
    rows.append(("brute-force grid (b, psi_d)", t, f"{grid.n_designs} designs, best {grid.peak_force / 1e3:.3f} kN"))
    cases = read_gear_file("gears/cases_example.toml").cases
    t, _ = best_of(lambda: run_cases(p, cases), args.repeat)
    rows.append((f"load cases ({len(cases)}, gears/cases_example.toml)", t, ""))

    print(f"{'workload':<48} {'time [s]':>9} {'x branch':>9}  note")
    for label, t, note in rows:
        print(f"{label:<48} {t:>9.4f} {t / t_branch:>9.1f}  {note}")
    opt = results["design (b, psi_d)"].optimum.peak_force
    print(f"(b, psi_d): optimum / grid best = {opt / grid.peak_force:.6f} (must be <= 1.001)")


if __name__ == "__main__":
    main()
