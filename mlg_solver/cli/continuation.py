"""`mlg branch`, `mlg fold-curve`, `mlg study`: the continuation subcommands (registered through the mlg.commands entry points)."""

from __future__ import annotations

import math
import sys

from mlg_solver.cli.main import (
    EXIT_FAIL, EXIT_OK, _bad_input, _emit, add_gear_options, add_range_options, params_from_args,
)  # fmt: skip


def _unlock_arg(args):
    return "start" if args.unlock_from_start else "fixed"


def add_unlock_options(ap):
    ap.add_argument(
        "--unlock-from-start", action="store_true",
        help="hold F_unlock at its start-point value (F_act = 0 at the start, the paper's curves)",
    )  # fmt: skip


def branch_dict(br) -> dict:
    m = br.metrics
    return {
        "points": [
            {"theta1_deg": math.degrees(t), "actuator_force": float(f), "actuator_length": float(ln)}
            for t, f, ln in zip(br.theta1, br.actuator_force, br.actuator_length)
        ],
        "folds": [
            {"kind": f.kind, "theta1_deg": math.degrees(f.theta1), "actuator_force": f.actuator_force,
             "actuator_length": f.actuator_length, "located": f.located,
             "bracket_theta1_deg": [math.degrees(x) for x in f.bracket_theta1]}  # fmt: skip
            for f in br.folds
        ],
        "metrics": {
            "peak_force": m.peak_force, "peak_kind": m.peak_kind, "peak_theta1_deg": math.degrees(m.peak_theta1),
            "efficiency": m.efficiency, "stroke": m.stroke, "work": m.work,
            "min_actuator_length": m.min_length, "max_actuator_length": m.max_length,
            "range_deg": [math.degrees(m.theta1_start), math.degrees(m.theta1_end)],
        },  # fmt: skip
        "unlock_force": br.unlock_force,
        "stop": {"reason": br.stop_reason, "message": br.stop_message},
        "n_points": int(len(br.theta1)),
        "n_newton": int(br.n_newton),
        "elapsed_s": br.elapsed_s,
    }


def cmd_branch(args) -> int:
    from mlg_solver.gears.params import ParameterError
    from mlg_solver.analysis.retraction import compute_branch

    try:
        params = params_from_args(args)
        br = compute_branch(params, math.radians(args.from_deg), math.radians(args.to_deg), _unlock_arg(args),
                            ds_max=args.ds_max)  # fmt: skip
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    d = branch_dict(br)
    m = br.metrics
    text = (
        f"retraction branch {args.from_deg:g} -> {math.degrees(br.theta_end):g} deg, F_unlock = {br.unlock_force:.6g} N: "
        f"{d['n_points']} points, {br.n_newton} Newton iterations, {br.elapsed_s:.3f} s; stop: {br.stop_message}\n"
        + "".join(f"  fold ({f.kind}) F_act = {f.actuator_force / 1e3:.4f} kN at Theta1 = "
                  f"{math.degrees(f.theta1):.5f} deg\n" for f in br.folds)  # fmt: skip
        + f"  peak {m.peak_force / 1e3:.3f} kN ({m.peak_kind}), efficiency {100 * m.efficiency:.2f} %, "
        f"stroke {m.stroke:.4f} m, work {m.work / 1e3:.3f} kJ"
    )
    _emit(d, args.json, text)
    ok = br.reached(math.radians(args.to_deg))
    if not ok:
        print(f"mlg: branch did not reach the end angle: {br.stop_message}", file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK


def fold_curve_dict(fc) -> dict:
    return {
        "vary": fc.vary,
        "kind_at_start": fc.kind_start,
        "points": [
            {"psi_d_deg": math.degrees(p), "b": float(b), "theta1_deg": math.degrees(t), "actuator_force": float(f),
             "kind": k}  # fmt: skip
            for p, b, t, f, k in zip(fc.psi_d, fc.b, fc.theta1, fc.actuator_force, fc.kind)
        ],
        "special": [{"type": "cusp", **c} for c in fc.cusps],
        "end": fc.end,
        "n_points": int(len(fc.theta1)),
        "n_newton": int(fc.n_newton),
        "elapsed_s": fc.elapsed_s,
    }


def cmd_fold_curve(args) -> int:
    from mlg_solver.gears.params import ParameterError
    from mlg_solver.analysis.retraction import fold_curve_run

    try:
        params = params_from_args(args)
        conv = math.radians if args.vary == "psi_d" else float
        fc = fold_curve_run(
            params, args.vary, conv(args.start), conv(args.stop), args.kind,
            math.radians(args.theta_from), math.radians(args.theta_to), _unlock_arg(args),
            through_cusp=not args.stop_at_cusp,
        )  # fmt: skip
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    d = fold_curve_dict(fc)
    unit = "deg" if fc.vary == "psi_d" else "m"
    text = (
        f"locus of {fc.kind_start} folds in ({fc.vary}, F_act): {d['n_points']} points, {fc.elapsed_s:.2f} s\n"
        + "".join(f"  cusp at psi_d = {c['psi_d_deg']:.5f} deg, b = {c['b']:.5f} m, Theta1 = {c['theta1_deg']:.4f} deg, "
                  f"F_act = {c['actuator_force'] / 1e3:.3f} kN ({c['kind_before']} -> {c['kind_after']})\n"
                  for c in fc.cusps)  # fmt: skip
        + f"  end: {fc.end.get('message')} (psi_d = {fc.end.get('psi_d_deg')}, b = {fc.end.get('b')}, "
        f"Theta1 = {fc.end.get('theta1_deg')} deg) [{unit}]"
    )
    _emit(d, args.json, text)
    return EXIT_OK if fc.end.get("reason") != "no_fold" and d["n_points"] else EXIT_FAIL


def cmd_study(args) -> int:
    from mlg_solver.gears.params import ParameterError
    from mlg_solver.analysis.study import run_study

    if args.vary_stay is not None:
        return _cmd_stay_study(args)
    try:
        params = params_from_args(args)
        res = run_study(params, out_dir=args.out, unlock=_unlock_arg(args), quick=args.quick)
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    _emit(res.summary_dict(), args.json, res.summary_text())
    return EXIT_OK


def _cmd_stay_study(args) -> int:
    """`mlg study --vary-stay K`: the dual-stay design study over stay K's cone angle phi."""
    from mlg_solver.gears.params import ParameterError
    from mlg_solver.analysis.stay_study import run_stay_study, study_dict, study_text

    try:
        params = params_from_args(args)
        if not 1 <= args.vary_stay <= params.n_stays:
            raise ParameterError("vary-stay", f"must be in 1..{params.n_stays} for this gear, got {args.vary_stay}")
        if args.n_phi < 2:
            raise ParameterError("n-phi", f"must be >= 2, got {args.n_phi}")
        size = dict(n_dense=21, n_theta=481, n_scan=241) if args.quick else {}
        res = run_stay_study(params, args.vary_stay, n_phi=args.n_phi, unlock=_unlock_arg(args), **size)
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    _emit(study_dict(res), args.json, study_text(res))
    return EXIT_OK


def register(sub):
    bp = sub.add_parser("branch", help="retraction branch by continuation in F_act (Theta1 a state), with folds")
    add_gear_options(bp)
    add_unlock_options(bp)
    add_range_options(bp)
    bp.add_argument("--ds-max", type=float, default=0.05, help="largest scaled step (default 0.05)")
    bp.add_argument("--json", action="store_true")
    bp.set_defaults(func=cmd_branch)

    fp = sub.add_parser("fold-curve", help="locus of folds (maxima or minima of F_act) in (psi_d, F_act) or (b, F_act)")
    fp.add_argument("--vary", choices=("psi_d", "b"), required=True)
    fp.add_argument("--from", dest="start", type=float, required=True, help="first value (psi_d in deg, b in m)")
    fp.add_argument("--to", dest="stop", type=float, required=True, help="last value (psi_d in deg, b in m)")
    fp.add_argument("--kind", choices=("maximum", "minimum"), default="maximum")
    fp.add_argument("--theta-from", type=float, default=89.5, help="retraction start angle [deg]")
    fp.add_argument("--theta-to", type=float, default=0.0, help="retraction end angle [deg]")
    fp.add_argument("--stop-at-cusp", action="store_true", help="end the locus at the first cusp")
    add_gear_options(fp)
    add_unlock_options(fp)
    fp.add_argument("--json", action="store_true")
    fp.set_defaults(func=cmd_fold_curve)

    sp = sub.add_parser("study", help="the paper's actuator-placement case study: data files and a summary table")
    add_gear_options(sp)
    add_unlock_options(sp)
    sp.add_argument("--out", default="out/study", help="directory for the data files (default out/study)")
    sp.add_argument("--quick", action="store_true", help="psi_d in 5 deg steps; with --vary-stay coarser grids (for tests)")
    sp.add_argument("--vary-stay", type=int, default=None, metavar="K",
                    help="instead: the design study over stay K's plane angle (cone angle phi of its A)")
    sp.add_argument("--n-phi", type=int, default=10, help="with --vary-stay: representative angles (default 10)")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_study)


