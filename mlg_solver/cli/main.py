"""``mlg``: the command-line tool. Pure numerics only (no rclpy, no rerun) on the solver paths.

Exit status: 0 on success, 1 when the solver fails or the point is singular (reason on stderr and
in ``message``), 2 on bad arguments or parameters (including a geometry that cannot assemble).
Units at this edge: degrees for angles (flags and ``*_deg`` names), SI for everything else.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's default is exit 2 as well; keep the message clear
        self.print_usage(sys.stderr)
        print(f"mlg: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def add_range_options(ap: argparse.ArgumentParser) -> None:
    """--from / --to: the retraction's start and end angles [deg] (``from_deg``, ``to_deg``)."""
    ap.add_argument("--from", dest="from_deg", type=float, default=89.5, help="start angle [deg] (default 89.5)")
    ap.add_argument("--to", dest="to_deg", type=float, default=0.0, help="end angle [deg] (default 0)")


def add_gear_options(ap: argparse.ArgumentParser) -> None:
    """Gear and actuator options shared by every solver subcommand."""
    ap.add_argument(
        "--gear", metavar="FILE",
        help="gear file (TOML, e.g. gears/dual_sidestay.toml; see `mlg gear show FILE`) to start from instead of "
        "the paper's gear; the options below override it",
    )  # fmt: skip
    ap.add_argument("--a", type=float, help="actuator: vertical offset of the airframe attachment [m] (default 0.29)")
    ap.add_argument("--b", type=float, help="actuator: moment arm along the strut [m] (default 0.29)")
    ap.add_argument("--psi-d", type=float, help="actuator: deployed angle to the strut [deg], (0, 90) (default 6)")
    ap.add_argument("--unlock-force", type=float, help="unlock actuator force of stay 1 [N] (default 0)")
    ap.add_argument("--moment", type=float, help="pure moment on the strut about X [N m], > 0 aids retraction")
    ap.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE",
        help="override a parameter (SI; *_deg in degrees; A=X,Y,Z; B=x,s,p; E=x,s,p; stayN.NAME for stay N, a bare "
        "stay name is stay 1); see `mlg params`",
    )  # fmt: skip
    ap.add_argument(
        "--other-lock-knee", action="store_true", help="stay 1's lockstay knee D on the other side of line CE"
    )


def add_solve_point_options(ap: argparse.ArgumentParser) -> None:
    """--theta1 and the mode flags (--force | --start-point) of `mlg solve` and `mlg call solve`."""
    ap.add_argument("--theta1", type=float, help="strut angle [deg], 90 deployed, 0 retracted")
    add_gear_options(ap)
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--force", type=float, help="F_act given [N], Theta1 free: the root nearest --theta1")
    g.add_argument("--start-point", action="store_true", help="F_act = M = 0, F_unlock free (paper Sec. 2.4)")
    ap.add_argument("--other-roots", action="store_true", help="with --force: also list the other roots")


def solve_mode(args) -> str:
    """The solve mode chosen by the flags of :func:`add_solve_point_options`."""
    return "force" if args.force is not None else ("start_point" if args.start_point else "theta")


def params_from_args(args):
    """GearParams from the shared options (``--gear`` file, then the overrides); raises ParameterError
    on bad values, a bad gear file included."""
    from mlg_solver.gears.gearfile import load_gear
    from mlg_solver.gears.params import GearParams, ParameterError, apply_overrides

    overrides: dict = {}
    for item in args.set:
        if "=" not in item:
            raise ParameterError(item, "--set takes NAME=VALUE")
        k, v = item.split("=", 1)
        overrides[k.strip()] = v.strip()
    if args.a is not None:
        overrides["a"] = args.a
    if args.b is not None:
        overrides["b"] = args.b
    if args.psi_d is not None:
        overrides["psi_d_deg"] = args.psi_d
    if args.unlock_force is not None:
        overrides["unlock_force"] = args.unlock_force
    if args.moment is not None:
        overrides["moment"] = args.moment
    if args.other_lock_knee:
        overrides["other_lock_knee"] = "true"
    gear = getattr(args, "gear", None)
    return apply_overrides(load_gear(gear) if gear else GearParams(), overrides)


def json_clean(obj):
    """Replace NaN and infinities by None (strict JSON), recursively."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v) for v in obj]
    return obj


def _emit(obj, as_json: bool, text: str):
    if as_json:
        print(json.dumps(json_clean(obj), allow_nan=False))
    else:
        print(text)


def _bad_input(exc, as_json):
    field = getattr(exc, "field", None)
    msg = str(exc)
    print(f"mlg: error: {msg}", file=sys.stderr)
    if as_json:
        print(json.dumps({"converged": False, "error": "bad_input", "field": field, "message": msg}))
    return EXIT_BAD_INPUT


def equilibrium_dict(eq) -> dict:
    """JSON-ready dict of an Equilibrium (the `mlg solve --json` contract)."""
    stays = [{"joints": {k: [float(x) for x in v] for k, v in js.items()}} for js in eq.stay_joints()]
    states = eq.states()
    return {
        "converged": bool(eq.converged),
        "mode": eq.mode,
        "reason": eq.reason.value,
        "theta1_deg": math.degrees(eq.theta1),
        "actuator_force": eq.actuator_force,
        "actuator_length": eq.actuator_length,
        "unlock_force": eq.unlock_force,
        "residual_norm": eq.residual_norm,
        "iterations": eq.iterations,
        "joints": stays[0]["joints"],
        "stays": stays,
        "state_names": list(states),
        "states": states,
        "message": eq.message,
        "warnings": list(eq.warnings),
        "other_theta1_deg": [math.degrees(t) for t in eq.other_theta1],
        "units": {"forces": "N", "lengths": "m", "angles in states": "rad", "theta1_deg": "deg"},
    }


def cmd_solve(args) -> int:
    from mlg_solver.analysis.equilibrium import solve
    from mlg_solver.gears.params import ParameterError

    try:
        if args.theta1 is None:
            raise ParameterError("theta1", "--theta1 DEG is required (the initial guess with --force)")
        params = params_from_args(args)
        mode = solve_mode(args)
        eq = solve(params, math.radians(args.theta1), mode=mode, actuator_force=args.force,
                   other_roots=args.other_roots)  # fmt: skip
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    d = equilibrium_dict(eq)
    text = (
        f"mode {eq.mode}: {'converged' if eq.converged else 'FAILED'} ({eq.message})\n"
        f"  Theta1          {d['theta1_deg']:12.6f} deg\n"
        f"  actuator force  {eq.actuator_force / 1e3:12.4f} kN\n"
        f"  actuator length {eq.actuator_length:12.6f} m\n"
        f"  unlock force    {eq.unlock_force / 1e3:12.4f} kN\n"
        f"  residual norm   {eq.residual_norm:12.3e} (scaled), {eq.iterations} Newton iterations\n"
        + "".join(f"  {k:<2} " + " ".join(f"{x:10.5f}" for x in v) + " m\n" for k, v in d["joints"].items())
    ).rstrip()
    _emit(d, args.json, text)
    if not eq.converged:
        print(f"mlg: {eq.reason.value}: {eq.message}", file=sys.stderr)
        return EXIT_FAIL
    return EXIT_OK


def cmd_params(args) -> int:
    from mlg_solver.gears.layout import MODES, VARIABLE_UNITS
    from mlg_solver.gears.params import describe_parameters

    rows = [dict(name=n, unit=u, default=d, description=doc) for n, u, d, doc in describe_parameters()]
    modes = {
        name: {"description": m.description, "fixed": list(m.fixed), "states": list(m.unknowns())}
        for name, m in MODES.items()
    }
    if args.json:
        print(json.dumps({"parameters": rows, "modes": modes, "state_units": VARIABLE_UNITS}))
        return EXIT_OK
    w = max(len(r["name"]) for r in rows)
    print("Parameters (set with --set NAME=VALUE; SI units, *_deg in degrees):")
    for r in rows:
        print(f"  {r['name']:<{w}}  [{r['unit']}]  default {r['default']}  - {r['description']}")
    for name, m in modes.items():
        print(f"\nMode {name}: {m['description']}; fixed: {', '.join(m['fixed'])}")
        print("  states, in order: " + ", ".join(f"{s} [{VARIABLE_UNITS[s]}]" for s in m["states"]))
    return EXIT_OK


def cmd_gear_show(args) -> int:
    from mlg_solver.gears.gearfile import gear_to_toml, read_gear_file, resolved_table, toml_value
    from mlg_solver.gears.params import ParameterError

    try:
        gear = read_gear_file(args.file)
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    if args.toml:
        print(gear_to_toml(gear.params, f"the resolved gear of {gear.source}"), end="")
        return EXIT_OK
    rows = resolved_table(gear)
    for r in rows:
        r["text"] = toml_value(r["value"])
    n_file = sum(r["from"] == "file" for r in rows)
    w = [max(len(r[k]) for r in rows) for k in ("key", "text", "unit")]
    text = "\n".join(
        [f"gear {gear.source}: {gear.params.n_stays} sidestay(s); {n_file} values from the file, "
         f"{len(rows) - n_file} defaults (SI units, *_deg in degrees; --set names in the last column)"]
        + [f"  {r['key']:<{w[0]}}  {r['text']:<{w[1]}}  {r['unit']:<{w[2]}}  {r['from']:<7}  {r['name']}" for r in rows]
    )  # fmt: skip
    _emit({"source": gear.source, "n_stays": gear.params.n_stays,
           "parameters": [{k: v for k, v in r.items() if k != "text"} for r in rows]}, args.json, text)  # fmt: skip
    return EXIT_OK


def cmd_scan(args) -> int:
    from mlg_solver.analysis.metrics import scan
    from mlg_solver.gears.params import ParameterError

    try:
        params = params_from_args(args)
        if not 0 <= args.to_deg < args.from_deg < 90:
            raise ParameterError("from/to", f"need 0 <= --to < --from < 90 deg, got {args.from_deg}, {args.to_deg}")
        if not 3 <= args.n <= 1_000_000:
            raise ParameterError("n", f"must be in [3, 1e6], got {args.n}")
        theta, F, L, extrema, met = scan(
            params, math.radians(args.from_deg), math.radians(args.to_deg), args.n,
            "start" if args.unlock_from_start else "fixed",
        )  # fmt: skip
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    out = {
        "method": "dense scan in Theta1 (closed form, residual-checked), extrema by golden section",
        "unlock_mode": "start" if args.unlock_from_start else "fixed",
        "extrema": [{"kind": k, "theta1_deg": math.degrees(t), "actuator_force": f} for k, t, f in extrema],
        "metrics": met.as_dict(),
        "n_points": int(len(theta)),
    }
    if args.points:
        out["points"] = [
            {"theta1_deg": math.degrees(t), "actuator_force": f, "actuator_length": l} for t, f, l in zip(theta, F, L)
        ]
    m = met
    text = (
        f"retraction {args.from_deg:g} -> {args.to_deg:g} deg, F_unlock = {m.unlock_force:.6g} N ({out['unlock_mode']})\n"
        f"  peak force {m.peak_force / 1e3:.3f} kN ({m.peak_kind}) at Theta1 = {math.degrees(m.peak_theta1):.3f} deg\n"
        f"  efficiency {100 * m.efficiency:.2f} %, stroke {m.stroke:.4f} m, work {m.work / 1e3:.3f} kJ\n"
        + "".join(f"  local {k} {f / 1e3:.3f} kN at {math.degrees(t):.4f} deg\n" for k, t, f in extrema)
    ).rstrip()
    _emit(out, args.json, text)
    return EXIT_OK


def cmd_kinematics(args) -> int:
    import numpy as np

    from mlg_solver.gears.kinematics import P, check_assembly, kinematics
    from mlg_solver.gears.params import ParameterError

    try:
        params = params_from_args(args)
        if not (-90 <= args.to_deg <= 90 and -90 <= args.from_deg <= 90 and 2 <= args.n <= 100_000):
            raise ParameterError("from/to/n", "angles must be in [-90, 90] deg and n in [2, 100000]")
        theta = np.radians(np.linspace(args.from_deg, args.to_deg, args.n))
        p = P.of(params)
        for t in (theta[0], theta[-1]):
            check_assembly(np.array(t), p)
        k = kinematics(theta, p)
        if not np.all(k.assembles):
            check_assembly(theta[~k.assembles][0], p)
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    unwrap = {i: np.unwrap(v) for i, v in k.angles.items()}
    out = {
        "theta1_deg": np.degrees(theta).tolist(),
        "joints": {name: np.asarray(v).tolist() for name, v in k.joints.items()},
        "link_angles_deg": {f"theta{i}": np.degrees(v).tolist() for i, v in unwrap.items()},
        "sidestay_normal": k.frame.n.tolist(),
        "units": {"joints": "m (global X, Y, Z)", "angles": "deg"},
    }
    lines = [f"{'Theta1':>7} " + " ".join(f"{j + ' [m]':>26}" for j in "BCDE")]
    for i in range(len(theta)):
        lines.append(f"{np.degrees(theta[i]):7.2f} " + " ".join(
            "(" + ",".join(f"{x:7.3f}" for x in k.joints[j][i]) + ")" for j in "BCDE"))  # fmt: skip
    _emit(out, args.json, "\n".join(lines))
    return EXIT_OK


ENTRY_POINT_GROUP = "mlg.commands"  # each entry point is a register(subparsers) function


CORE_COMMANDS = ("solve", "params", "scan", "kinematics", "gear")


def build_parser(extensions: bool = True) -> argparse.ArgumentParser:
    """The parser; ``extensions=False`` leaves out the entry-point subcommands (scanning the
    installed distributions for them costs tens of milliseconds at start-up)."""
    ap = _Parser(prog="mlg", description="Quasi-static analysis of an aircraft main landing gear mechanism.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sp = sub.add_parser("solve", help="one equilibrium: Theta1 given (default), F_act given, or start point")
    add_solve_point_options(sp)
    sp.add_argument("--json", action="store_true", help="print one JSON object")
    sp.set_defaults(func=cmd_solve)
    pp = sub.add_parser("params", help="list every parameter (unit, default) and the state order of each mode")
    pp.add_argument("--json", action="store_true")
    pp.set_defaults(func=cmd_params)
    gp = sub.add_parser("gear", help="gear files (TOML): show the resolved gear of a file")
    gsub = gp.add_subparsers(dest="gear_command", required=True, parser_class=_Parser)
    gs = gsub.add_parser(
        "show", help="every value of a gear file's gear, with unit, and whether it came from the file or is a default"
    )
    gs.add_argument("file", metavar="FILE", help="gear file (TOML), e.g. gears/paper.toml")
    fmt = gs.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print one JSON object: source, n_stays, parameters")
    fmt.add_argument("--toml", action="store_true", help="print the resolved gear as a complete gear file")
    gs.set_defaults(func=cmd_gear_show)
    sc = sub.add_parser("scan", help="dense scan of the retraction in Theta1: force curve, extrema, metrics")
    add_gear_options(sc)
    add_range_options(sc)
    sc.add_argument("--n", type=int, default=2001, help="number of angles (default 2001)")
    sc.add_argument("--unlock-from-start", action="store_true", help="hold F_unlock at its start-point value")
    sc.add_argument("--points", action="store_true", help="include every point in the JSON")
    sc.add_argument("--json", action="store_true")
    sc.set_defaults(func=cmd_scan)
    kp = sub.add_parser("kinematics", help="joint positions over the retraction (paper Fig. 3)")
    add_gear_options(kp)
    kp.add_argument("--from", dest="from_deg", type=float, default=90.0)
    kp.add_argument("--to", dest="to_deg", type=float, default=0.0)
    kp.add_argument("--n", type=int, default=10)
    kp.add_argument("--json", action="store_true")
    kp.set_defaults(func=cmd_kinematics)
    for register in _registered_commands() if extensions else ():
        register(sub)
    return ap


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    core = bool(argv) and argv[0] in CORE_COMMANDS
    args = build_parser(extensions=not core).parse_args(argv)
    try:
        return int(args.func(args))
    except BrokenPipeError:  # the reader went away (`mlg ... | head`): exit quietly
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # no second error when Python flushes stdout
        return EXIT_OK


def _registered_commands():
    """The ``register(subparsers)`` functions of the subcommands other modules contribute through
    the ``mlg.commands`` entry points (pyproject.toml), as ros2cli registers its verbs. A
    command whose module is not installed (an optional part missing) is skipped; any other import
    error inside an installed command is raised."""
    from importlib.metadata import entry_points

    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        try:
            yield ep.load()
        except ImportError as exc:
            module = ep.value.split(":")[0]
            parents = {".".join(module.split(".")[: i + 1]) for i in range(module.count(".") + 1)}
            if exc.name not in parents:  # the command's own module (or a package above) is absent
                raise


if __name__ == "__main__":
    sys.exit(main())
