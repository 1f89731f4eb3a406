"""`mlg cases FILE` and `mlg design`: load cases, actuator placement by optimisation, sizing
(registered through the mlg.commands entry points)."""

from __future__ import annotations

import math
import sys

from mlg_solver.cli.main import (
    EXIT_FAIL, EXIT_OK, _bad_input, _emit, add_gear_options, add_range_options, params_from_args,
)  # fmt: skip


def add_sizing_options(ap):
    from mlg_solver.analysis.sizing import DEFAULT_PRESSURE, DEFAULT_ROD_RATIO

    ap.add_argument("--pressure", type=float, default=DEFAULT_PRESSURE,
                    help=f"hydraulic supply pressure [Pa] (default {DEFAULT_PRESSURE:g}, 3000 psi)")  # fmt: skip
    ap.add_argument("--rod-ratio", type=float, default=DEFAULT_ROD_RATIO,
                    help=f"rod diameter / bore, in (0, 1) (default {DEFAULT_ROD_RATIO:g})")  # fmt: skip


def _sizing_inputs(args):
    from mlg_solver.analysis.sizing import SizingInputs

    return SizingInputs(args.pressure, args.rod_ratio)


def sizing_text(sz) -> str:
    return (
        f"actuator at {sz.pressure / 1e6:.4g} MPa, rod/bore {sz.rod_ratio:g}: bore {1e3 * sz.bore:.1f} mm "
        f"(tension {sz.peak_tension / 1e3:.1f} kN on the rod side needs {1e3 * sz.bore_for_tension:.1f} mm, "
        f"compression {sz.peak_compression / 1e3:.1f} kN on the cap side {1e3 * sz.bore_for_compression:.1f} mm; "
        f"sized by {sz.sized_by}), rod {1e3 * sz.rod:.1f} mm, swept volume {1e3 * sz.swept_volume:.3f} L, "
        f"fluid per retraction {1e3 * sz.fluid_per_retraction:.3f} L (stroke {sz.stroke:.4f} m)"
    )


# --------------------------------------------------------------------------------------------
def case_dict(r, params) -> dict:
    pc = r.case.apply(params)
    m = r.metrics
    return {
        "name": r.case.name, "direction": r.case.direction, "load_factor": r.case.load_factor,
        "gravity": pc.gravity, "flow_speed": pc.flow_speed, "flow_angle_deg": math.degrees(pc.flow_angle),
        "moment": pc.moment, "unlock_force": pc.unlock_force,
        "peak_force": m.peak_force, "peak_kind": str(m.peak_kind), "peak_theta1_deg": math.degrees(m.peak_theta1),
        "efficiency": m.efficiency, "stroke": m.stroke, "work": m.work,
        "peak_tension": r.peak_tension, "peak_compression": r.peak_compression,
        "completed": r.completed, "stop_message": r.stop_message,
    }  # fmt: skip


def cases_text(source, rows, env, sz) -> str:
    head = (f"{'case':<22} {'dir':<10} {'n':>4} {'U [m/s]':>8} {'alpha':>6} {'M [N m]':>8} {'F_unl [N]':>9} "
            f"{'peak [kN]':>10} {'kind':<15} {'at [deg]':>8} {'eff [%]':>7} {'stroke [m]':>10} {'work [kJ]':>9}")  # fmt: skip
    lines = [f"load cases of {source} (retraction 89.5 -> 0 deg, F_unlock fixed per case)", head]
    for d in rows:
        lines.append(
            f"{d['name']:<22} {d['direction']:<10} {d['load_factor']:>4g} {d['flow_speed']:>8.4g} "
            f"{d['flow_angle_deg']:>6.4g} {d['moment']:>8.4g} {d['unlock_force']:>9.4g} {d['peak_force'] / 1e3:>10.2f} "
            f"{d['peak_kind']:<15} {d['peak_theta1_deg']:>8.2f} {100 * d['efficiency']:>7.2f} {d['stroke']:>10.4f} "
            f"{d['work'] / 1e3:>9.3f}" + ("" if d["completed"] else f"  INCOMPLETE: {d['stop_message']}")
        )  # fmt: skip
    lines.append(f"enveloping case: {env} (it sizes the actuator)")
    lines.append(sizing_text(sz))
    return "\n".join(lines)


def sensitivity_text(names, sens) -> str:
    """d(peak force)/dp per case [kN per m, or per deg for psi_d]; one-sided where the peak kinks."""
    lines = ["d(peak force)/d(design) per case [kN/m; psi_d: kN/deg]; d-/d+ where candidates tie",
             f"{'':<10}" + "".join(f"{n[:21]:>22}" for n in names)]  # fmt: skip
    for j, p in enumerate(sens[0].names):
        scale = 1e-3 * (math.pi / 180 if p == "psi_d" else 1.0)
        cells = [f"{s.peak_right[j] * scale:.4g}" if s.differentiable
                 else f"{s.peak_left[j] * scale:.4g}/{s.peak_right[j] * scale:.4g}" for s in sens]  # fmt: skip
        lines.append(f"{p:<10}" + "".join(f"{c:>22}" for c in cells))
    return "\n".join(lines)


def cmd_cases(args) -> int:
    from mlg_solver.analysis.cases import run_cases
    from mlg_solver.gears.gearfile import read_gear_file
    from mlg_solver.gears.params import ParameterError

    try:
        if args.gear is not None:
            raise ParameterError("gear", "give the gear file as FILE, not --gear")
        gear = read_gear_file(args.file)
        args.gear = args.file
        params = params_from_args(args)
        res = run_cases(params, gear.cases, math.radians(args.from_deg), math.radians(args.to_deg), _sizing_inputs(args))
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    rows = [case_dict(r, params) for r in res.results]
    text = cases_text(gear.source, rows, res.enveloping.case.name, res.sizing)
    if args.sensitivities:
        from mlg_solver.analysis.sensitivity import branch_sensitivity

        sens = [branch_sensitivity(r.branch) for r in res.results]
        for row, s in zip(rows, sens):
            row["sensitivity"] = s.as_dict()
        text += "\n" + sensitivity_text([r.case.name for r in res.results], sens)
    d = {"source": gear.source, "cases": rows, "enveloping_case": res.enveloping.case.name,
         "sizing": res.sizing.as_dict(), "elapsed_s": res.elapsed_s}  # fmt: skip
    _emit(d, args.json, text)
    bad = [r.case.name for r in res.results if not r.completed]
    if bad:
        print(f"mlg: the branch did not reach the end angle for: {', '.join(bad)}", file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK


def register_cases(sub):
    cp = sub.add_parser("cases", help="peak force, kind, efficiency, stroke and work per load case ([[case]] tables "
                        "of a gear file), the enveloping case and the actuator's bore and rod")  # fmt: skip
    cp.add_argument("file", metavar="FILE", help="gear file with [[case]] tables (none: its own loads as one case)")
    add_gear_options(cp)
    add_sizing_options(cp)
    add_range_options(cp)
    cp.add_argument("--sensitivities", action="store_true",
                    help="also the exact derivatives of each case's peak force, efficiency, stroke and work with "
                    "respect to a, b, psi_d and every hardpoint coordinate")  # fmt: skip
    cp.add_argument("--json", action="store_true")
    cp.set_defaults(func=cmd_cases)


# --------------------------------------------------------------------------------------------
def _range(name, text):
    from mlg_solver.gears.params import ParameterError

    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise ParameterError(name, f"takes LO:HI, got {text!r}") from None
    return lo, hi


def spec_from_args(args):
    """The DesignSpec of the options (SI; psi_d bounds given as psi_d_deg=LO:HI in degrees)."""
    from mlg_solver.analysis.design import DesignSpec
    from mlg_solver.gears.params import ParameterError

    variables = tuple(v.strip() for v in args.vary.split(",") if v.strip())
    bounds = {}
    for item in args.bound:
        if "=" not in item:
            raise ParameterError(item, "--bound takes NAME=LO:HI")
        name, rng = (s.strip() for s in item.split("=", 1))
        lo, hi = _range(name, rng)
        if name == "psi_d_deg":
            name, lo, hi = "psi_d", math.radians(lo), math.radians(hi)
        bounds[name] = (lo, hi)
    kw = {}
    if args.c_bounds is not None:
        kw["c_bounds"] = _range("c-bounds", args.c_bounds)
    return DesignSpec(variables=variables, bounds=bounds, stroke_max=args.stroke_max, dead_length=args.dead_length,
                      efficiency_min=args.efficiency_min, **kw)  # fmt: skip


def constraint_dict(c) -> dict:
    return {"name": c.name, "value": c.value, "bound": c.bound, "sense": c.sense, "active": c.active}


def design_dict(res, front=None) -> dict:
    d = {
        "success": res.success, "message": res.message,
        "optimum": res.optimum.as_dict(), "baseline": res.baseline.as_dict(),
        "constraints": [constraint_dict(c) for c in res.constraints],
        "iterations": res.iterations, "elapsed_s": res.elapsed_s,
        "defaults": res.spec.as_dict(),
        "variables": {"optimum": res.optimum.values, "baseline": res.baseline.values},
        "enveloping_case": {"optimum": res.optimum.case, "baseline": res.baseline.case},
        "case_peaks": {"optimum": res.optimum.case_peaks, "baseline": res.baseline.case_peaks},
        "n_evaluations": res.n_evaluations,
        "sizing": res.sizing.as_dict(),
    }  # fmt: skip
    if res.grid_best is not None:
        d["grid_best"] = res.grid_best.as_dict()
    if front is not None:
        d["pareto"] = {
            "stroke_max": list(map(float, front.stroke_max)), "stroke": list(map(float, front.stroke)),
            "peak_force": list(map(float, front.peak_force)), "success": list(map(bool, front.success)),
            "peak_kind": [str(p.peak_kind) for p in front.points],
            "reference": {"stroke": front.reference.stroke, "peak_force": front.reference.peak_force},
            "elapsed_s": front.elapsed_s,
        }  # fmt: skip
    return d


def design_text(res, front=None, plot=None) -> str:
    cols = [("baseline", res.baseline.as_dict()), ("optimum", res.optimum.as_dict())]
    if res.grid_best is not None:
        g = res.grid_best
        cols.append(("grid best", {"a": res.baseline.params.actuator.a, "b": g.b, "psi_d_deg": math.degrees(g.psi_d),
                                   "peak_force": g.peak_force}))  # fmt: skip
    fmt = {"a": ("a [m]", 1, ".4f"), "b": ("b [m]", 1, ".4f"), "psi_d_deg": ("psi_d [deg]", 1, ".3f"),
           "peak_force": ("peak force [kN]", 1e-3, ".3f"), "peak_theta1_deg": ("peak at Theta1 [deg]", 1, ".2f"),
           "stroke": ("stroke [m]", 1, ".4f"), "efficiency": ("efficiency [%]", 100, ".2f"),
           "work": ("work [kJ]", 1e-3, ".3f")}  # fmt: skip
    lines = [f"actuator design over ({', '.join(res.spec.variables)}): {'optimum found' if res.success else 'FAILED'} "
             f"({res.message}; {res.iterations} iterations, {res.n_evaluations} evaluations, {res.elapsed_s:.2f} s)",
             f"{'':<22}" + "".join(f"{name:>18}" for name, _ in cols)]  # fmt: skip
    for key, (label, scale, f) in fmt.items():
        cells = [(format(d[key] * scale, f) if key in d else "") for _, d in cols]
        lines.append(f"{label:<22}" + "".join(f"{c:>18}" for c in cells))
    for v in res.spec.variables:  # hardpoint variables
        if v not in ("a", "b", "psi_d"):
            lines.append(f"{v + ' [m]':<22}{res.baseline.values[v]:>18.5f}{res.optimum.values[v]:>18.5f}")
    lines.append(f"{'peak kind':<22}" + "".join(f"{d.get('peak_kind', ''):>18}" for _, d in cols))
    lines.append(f"{'enveloping case':<22}{res.baseline.case[:17]:>18}{res.optimum.case[:17]:>18}")
    sp = res.spec
    lines.append(f"limits: stroke <= {sp.stroke_max:g} m, retracted length >= stroke + {sp.dead_length:g} m, "
                 f"efficiency >= {sp.efficiency_min:g}, c in [{sp.c_bounds[0]:g}, {sp.c_bounds[1]:g}] m; active: "
                 + (", ".join(c.name for c in res.constraints if c.active) or "none"))  # fmt: skip
    lines.append(sizing_text(res.sizing))
    if front is not None:
        lines.append(f"Pareto front ({len(front.points)} bounds, {front.elapsed_s:.1f} s): "
                     + ", ".join(f"{s:.3f} m: {f / 1e3:.1f} kN" for s, f in zip(front.stroke, front.peak_force)))  # fmt: skip
        if plot:
            lines.append(f"  figure: {plot}")
    return "\n".join(lines)


def cmd_design(args) -> int:
    from mlg_solver.analysis.design import DesignEvaluator, grid_search, optimise, pareto
    from mlg_solver.gears.gearfile import read_gear_file
    from mlg_solver.gears.params import ParameterError

    try:
        params = params_from_args(args)
        cases = read_gear_file(args.gear).cases if args.gear else ()
        spec = spec_from_args(args)
        sizing = _sizing_inputs(args)
        if args.plot and not args.pareto:
            raise ParameterError("plot", "--plot draws the Pareto front: give --pareto too")
        if args.pareto_n < 2:
            raise ParameterError("pareto-n", f"must be >= 2, got {args.pareto_n}")
        if args.grid and tuple(spec.variables) != ("b", "psi_d"):
            raise ParameterError("grid", "the brute-force grid is over (b, psi_d): use --vary b,psi_d")
        ev = DesignEvaluator(params, spec, cases)
        res = optimise(params, spec, cases, sizing, evaluator=ev)
        if args.grid:
            import dataclasses

            res = dataclasses.replace(res, grid_best=grid_search(params, spec, cases, evaluator=ev))
        front = pareto(params, spec, cases, n=args.pareto_n, evaluator=ev) if args.pareto else None
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    if front is not None and args.plot:
        from mlg_solver.figures.design import fig_pareto

        fig_pareto(front, args.plot)
    _emit(design_dict(res, front), args.json, design_text(res, front, args.plot))
    if not res.success:
        print(f"mlg: {res.message}", file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK


def add_design_problem_options(dp) -> None:
    """The design problem's options (variables, boxes, limits): `mlg design` and `mlg call design`."""
    from mlg_solver.analysis.design import DEFAULT_DEAD_LENGTH, DEFAULT_EFFICIENCY_MIN, DEFAULT_STROKE_MAX

    add_gear_options(dp)
    dp.add_argument("--vary", default="a,b,psi_d",
                    help="design variables, comma-separated: a, b, psi_d and hardpoints such as A_Y, B_s, stay2.A_X "
                    "(default a,b,psi_d)")  # fmt: skip
    dp.add_argument("--bound", action="append", default=[], metavar="NAME=LO:HI",
                    help="box of a variable (SI; psi_d_deg in degrees); defaults a 0.1:0.6 m, b 0.29:1.015 m "
                    "(10-35 %% of L1), psi_d_deg 1:60; a hardpoint needs one")  # fmt: skip
    dp.add_argument("--stroke-max", type=float, default=DEFAULT_STROKE_MAX, help=f"S_max [m] (default {DEFAULT_STROKE_MAX:g})")
    dp.add_argument("--dead-length", type=float, default=DEFAULT_DEAD_LENGTH,
                    help=f"actuator length beyond its stroke [m]: retracted length >= stroke + this (default {DEFAULT_DEAD_LENGTH:g})")  # fmt: skip
    dp.add_argument("--efficiency-min", type=float, default=DEFAULT_EFFICIENCY_MIN,
                    help=f"eta_min (default {DEFAULT_EFFICIENCY_MIN:g})")  # fmt: skip


def register_design(sub):
    dp = sub.add_parser("design", help="actuator placement minimising the enveloping peak force (epigraph form, exact "
                        "gradients, SLSQP) under stroke, fit, efficiency and box limits; sizing; Pareto front")  # fmt: skip
    add_design_problem_options(dp)
    dp.add_argument("--c-bounds", default=None, metavar="LO:HI", help="box of Q's horizontal offset c [m] (default 0:1.5)")
    dp.add_argument("--grid", action="store_true", help="also the brute-force grid's best (b, psi_d) (--vary b,psi_d)")
    dp.add_argument("--pareto", action="store_true", help="also the Pareto front of peak force against stroke")
    dp.add_argument("--pareto-n", type=int, default=12, help="stroke bounds on the front (default 12)")
    dp.add_argument("--plot", metavar="OUT.png", help="with --pareto: draw the front (and OUT.csv)")
    add_sizing_options(dp)
    dp.add_argument("--json", action="store_true")
    dp.set_defaults(func=cmd_design)


__all__ = ["register_cases", "register_design"]
