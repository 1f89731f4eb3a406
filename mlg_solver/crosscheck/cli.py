"""`mlg crosscheck`: the gear in Exudyn against mlg, statically (default) or in time (--dynamic)."""

from __future__ import annotations

import math
import sys

from mlg_solver.cli.main import EXIT_FAIL, EXIT_OK, _bad_input, _emit, add_gear_options, params_from_args

FORCE_GOAL = 1e-6  # |F_exudyn - F_mlg| / force scale
POSITION_GOAL = 1e-9  # [m]


def static_dict(r, count) -> dict:
    return {
        "n": r.n,
        "worst_force_rel": r.worst_force_rel,
        "worst_force_theta1_deg": math.degrees(r.worst_force_theta1),
        "worst_position_m": r.worst_position_m,
        "worst_position_theta1_deg": math.degrees(r.worst_position_theta1),
        "worst_reaction_rel": r.worst_reaction_rel,
        "force_scale": r.force_scale,
        "elapsed_s": {"mlg": r.elapsed_mlg_s, "exudyn": r.elapsed_exudyn_s},
        "goals": {"force_rel": FORCE_GOAL, "position_m": POSITION_GOAL, "met": meets_goals(r)},
        "ok": r.ok,
        "message": r.message,
        "drag_left_out": r.drag_left_out,
        "constraints": {"bodies": count.bodies, "coordinates": count.coordinates,
                        "joint_constraints": count.joint_constraints, "dof": int(count.dof_numerical),
                        "redundant": int(count.redundant_numerical), "dof_with_actuator": int(count.dof_with_actuator),
                        "redundant_with_actuator": int(count.redundant_with_actuator)},  # fmt: skip
        "points": [{"theta1_deg": math.degrees(q.theta1), "force_mlg": q.force_mlg, "force_exudyn": q.force_exudyn,
                    "force_rel": q.force_rel, "position_m": q.position_m, "reaction_rel": q.reaction_rel}
                   for q in r.points],  # fmt: skip
    }


def meets_goals(r) -> bool:
    return bool(r.ok and r.worst_force_rel <= FORCE_GOAL and r.worst_position_m <= POSITION_GOAL)


def validity_dict(v) -> dict:
    return {
        "range_deg": [math.degrees(v.theta_start), math.degrees(v.theta_end)],
        "runs": [{"T_s": r.T, "max_rel": r.max_rel, "theta1_deg_at_max": math.degrees(r.theta1_at_max),
                  "force_dynamic_at_max": float(r.force_dynamic[r.index_at_max]),
                  "force_quasi_static_at_max": float(r.force_quasi_static[r.index_at_max]),
                  "max_rel_T2_s2": r.max_rel * r.T**2, "peak_force": r.peak_force, "elapsed_s": r.elapsed_s,
                  "ok": r.ok, "message": r.message} for r in v.runs],  # fmt: skip
        "coefficient_s2": v.coefficient,
        "thresholds": [{"max_rel": x, "T_min_s": t} for x, t in v.thresholds],
        "elapsed_s": v.elapsed_s,
        "ok": v.ok,
        "message": v.message,
    }


def _times(text: str) -> tuple:
    from mlg_solver.gears.params import ParameterError

    try:
        return tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ParameterError("times", f"a comma-separated list of seconds, e.g. 1,2,5,10,20; got {text!r}") from None


def cmd_crosscheck(args) -> int:
    from mlg_solver.crosscheck import ExudynMissing
    from mlg_solver.gears.params import ParameterError

    try:
        params = params_from_args(args)
        if args.dynamic:
            return _dynamic(args, params)
        return _static(args, params)
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    except ExudynMissing as exc:
        print(f"mlg: {exc}", file=sys.stderr)
        return EXIT_FAIL


def _static(args, params) -> int:
    from mlg_solver.crosscheck.model import ExudynGear, degrees_of_freedom
    from mlg_solver.crosscheck.static import static_check

    r = static_check(params, args.n)
    count = degrees_of_freedom(ExudynGear(params))
    d = static_dict(r, count)
    text = (
        f"cross-check against Exudyn at {r.n} strut angles over [0, 89] deg ({params.n_stays} stay(s); "
        f"{count.coordinates} coordinates, {count.joint_constraints} joint constraints, {d['constraints']['dof']} dof, "
        f"{d['constraints']['redundant']} redundant; drag left out): {r.message}\n"
        f"  worst actuator force difference {r.worst_force_rel:.3g} of {r.force_scale / 1e3:.4g} kN "
        f"(goal {FORCE_GOAL:g}) at Theta1 = {math.degrees(r.worst_force_theta1):.4g} deg\n"
        f"  worst joint position difference {r.worst_position_m:.3g} m (goal {POSITION_GOAL:g} m) at Theta1 = "
        f"{math.degrees(r.worst_position_theta1):.4g} deg\n"
        f"  worst strut reaction difference at B and E {r.worst_reaction_rel:.3g} of the gear's weight\n"
        f"  elapsed: mlg {r.elapsed_mlg_s:.3f} s, Exudyn {r.elapsed_exudyn_s:.3f} s"
    )
    _emit(d, args.json, text)
    if not meets_goals(r):
        print(f"mlg: the cross-check missed its goals: {r.message}", file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK


def _dynamic(args, params) -> int:
    from mlg_solver.crosscheck.dynamic import validity

    v = validity(params, _times(args.times), **({} if args.steps is None else {"steps": args.steps}))
    d = validity_dict(v)
    lines = [f"retraction {math.degrees(v.theta_start):g} -> {math.degrees(v.theta_end):g} deg in Exudyn, "
             f"actuator length driven along mlg's branch (smooth start and stop); difference to the quasi-static "
             f"force over its peak: {v.message}"]  # fmt: skip
    for r in v.runs:
        lines.append(f"  T = {r.T:6.3g} s: max {100 * r.max_rel:8.3f} % at Theta1 = "
                     f"{math.degrees(r.theta1_at_max):7.3f} deg  (x T^2 = {r.max_rel * r.T**2:.5g} s^2)")  # fmt: skip
    lines += [f"  under {100 * x:g} % for T > {t:.3g} s" for x, t in v.thresholds]
    if args.figure:
        from mlg_solver.figures.validity import validity_figure

        validity_figure(v, args.figure)
        d["figure"] = args.figure
        lines.append(f"  figure: {args.figure}")
    _emit(d, args.json, "\n".join(lines))
    return EXIT_OK if v.ok else EXIT_FAIL


def register(sub):
    cp = sub.add_parser(
        "crosscheck",
        help="the gear in Exudyn (independent multibody model): static comparison, or --dynamic validity of the "
        "quasi-static force",
    )  # fmt: skip
    add_gear_options(cp)
    cp.add_argument("--n", type=int, default=50, help="static: strut angles over [0, 89] deg (default 50)")
    cp.add_argument("--dynamic", action="store_true", help="simulate the retraction in time instead")
    cp.add_argument("--times", default="1,2,5,10,20", help="--dynamic: retraction times [s] (default 1,2,5,10,20)")
    cp.add_argument("--steps", type=int, help="--dynamic: integration steps per retraction (default 4000)")
    cp.add_argument("--figure", metavar="PNG", help="--dynamic: save the force-against-Theta1 figure")
    cp.add_argument("--json", action="store_true")
    cp.set_defaults(func=cmd_crosscheck)

