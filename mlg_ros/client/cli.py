"""``mlg call solve`` / ``sweep`` / ``design``: call the ROS 2 nodes from the shell, print JSON.

Registered through the ``mlg.commands`` entry point ``call`` (pyproject.toml); rclpy and the message types are imported only when a ``call`` command runs, so the
other ``mlg`` commands never load ROS. The gear options are those of ``mlg solve`` (degrees at
this edge, SI otherwise); they are sent as overrides of the node's defaults, except with
``--gear FILE``: then the resolved gear (the file with the options applied, as ``gear_to_toml``
writes it) is sent as the request's ``gear_toml``, so gears with several sidestays work.

Output: one JSON object, the response (``solve``) or the result (``sweep``) as in the message
definitions (SI units, radians; NaN as null), plus ``status`` for sweeps. ``design`` (sweep_node's
design action) prints the keys of ``mlg design --json`` where they overlap (``optimum``,
``baseline`` with psi_d and Theta1 in degrees, ``constraints``, ``iterations``, ``elapsed_s``,
``n_evaluations``, ``success``, ``message``), then the action's own (``sizing`` bore and rod,
``branch``, ``n_points``, ``bag_path``, ``parameters``, ``interrupted``, ``status``); with ``--gear
FILE`` the file's text is sent, so its ``[[case]]`` tables are the load cases. A sweep's result holds
the summaries and folds; ``--points N`` asks for the first N points too (every point is on the
node's topic and in its bag). Exit status: 0 success; 1 the solve failed / the sweep did not
succeed, was rejected, or was aborted because the node shut down (``interrupted`` true; message in
the JSON); 2 bad arguments; 3 the node was not reachable, did not answer in time, or went away
during a sweep without sending its result.
"""

from __future__ import annotations

import json
import math
import sys

from mlg_solver.cli.main import (
    EXIT_BAD_INPUT, EXIT_FAIL, EXIT_OK, add_gear_options, add_range_options, add_solve_point_options, json_clean,
    params_from_args, solve_mode,
)  # fmt: skip

EXIT_UNAVAILABLE = 3
KINDS = {"branch": "branch", "family-psi-d": "family_psi_d", "family-b": "family_b", "fold-curve": "fold_curve"}


def _error(message: str, code: int) -> int:
    print(f"mlg call: {message}", file=sys.stderr)
    return code


def _print(obj) -> None:
    print(json.dumps(json_clean(obj), allow_nan=False))


def cmd_call_solve(args) -> int:
    from mlg_solver.gears.params import ParameterError

    try:
        if args.theta1 is None:
            raise ParameterError("theta1", "--theta1 DEG is required (the initial guess with --force)")
        params = params_from_args(args)
        if not math.isfinite(args.theta1):
            raise ParameterError("theta1", f"must be finite, got {args.theta1!r}")
    except ParameterError as exc:
        return _error(str(exc), EXIT_BAD_INPUT)
    mode = solve_mode(args)

    from mlg_ros.messages import convert
    from mlg_ros.client.client import NodeUnavailable, RosClient

    request = convert.solve_request(params, math.radians(args.theta1), mode, args.force or 0.0,
                                    send_gear=bool(getattr(args, "gear", None)))  # fmt: skip
    request.other_roots = bool(args.other_roots)
    try:
        with RosClient("mlg_call_solve") as client:
            response = client.solve(request, args.service, args.timeout)
    except NodeUnavailable as exc:
        return _error(str(exc), EXIT_UNAVAILABLE)
    out = convert.message_to_dict(response)
    out["theta1_deg"] = math.degrees(response.state.theta1)
    _print(out)
    return EXIT_OK if response.success else EXIT_FAIL


def _sweep_spec(args):
    from mlg_ros.nodes.compute import SweepSpec, Unlock

    kind = KINDS[args.kind]
    conv = math.radians if kind in ("family_psi_d",) or (kind == "fold_curve" and args.fold_parameter == "psi_d") \
        else float  # fmt: skip
    p = {}
    for name in ("param_from", "param_to", "param_step"):
        v = getattr(args, name)
        p[name] = math.nan if v is None else conv(v)
    return SweepSpec(
        kind=kind, params=params_from_args(args), theta1_from=math.radians(args.from_deg),
        theta1_to=math.radians(args.to_deg), unlock=Unlock.FROM_START_POINT if args.unlock_from_start else Unlock.FIXED,
        parameter_from=p["param_from"], parameter_to=p["param_to"], parameter_step=p["param_step"],
        fold_parameter=args.fold_parameter, fold_kind=args.fold_kind,
    )  # fmt: skip


def _send_goal(args, client_name: str, method: str, goal, progress, rejected_why: str):
    """Send ``goal`` with ``RosClient.<method>`` (feedback on stderr with ``--feedback``; cancelled
    once ``progress(feedback) >= --cancel-after``): (status, result), or the exit status to return."""
    from mlg_ros.messages import convert
    from mlg_ros.client.client import NodeUnavailable, RosClient

    def on_feedback(fb):
        if args.feedback:
            print(json.dumps(json_clean(convert.message_to_dict(fb))), file=sys.stderr, flush=True)

    def cancel_when(fb):
        return args.cancel_after is not None and progress(fb) >= args.cancel_after

    try:
        with RosClient(client_name) as client:
            accepted, status, result = getattr(client, method)(goal, args.action, timeout=args.timeout,
                                                               on_feedback=on_feedback, cancel_when=cancel_when)  # fmt: skip
    except NodeUnavailable as exc:
        return _error(str(exc), EXIT_UNAVAILABLE)
    if not accepted:
        _print({"accepted": False, "status": status, "success": False,
                "message": f"goal rejected ({rejected_why}, or the node is shutting down; the node's log says which)"})
        return EXIT_FAIL
    return status, result


def cmd_call_sweep(args) -> int:
    from mlg_solver.gears.params import ParameterError

    try:
        spec = _sweep_spec(args)
    except ParameterError as exc:
        return _error(str(exc), EXIT_BAD_INPUT)

    from mlg_ros.messages import convert

    goal = convert.sweep_goal(spec, send_gear=bool(getattr(args, "gear", None)))
    goal.result_points = args.points
    sent = _send_goal(args, "mlg_call_sweep", "sweep", goal, lambda fb: fb.points_done,
                      "too many goals running, more than goal.max_points points")  # fmt: skip
    if isinstance(sent, int):
        return sent
    status, result = sent
    out = {"accepted": True, "status": status, **convert.message_to_dict(result)}
    if args.no_points:
        out.pop("points")
    _print(out)
    return EXIT_OK if result.success and status == "succeeded" else EXIT_FAIL


def cmd_call_design(args) -> int:
    from mlg_solver.cli.design import spec_from_args
    from mlg_solver.gears.gearfile import read_gear_file
    from mlg_solver.gears.params import ParameterError

    try:
        params = params_from_args(args)
        gear = read_gear_file(args.gear) if args.gear else None
        spec = spec_from_args(args)
    except ParameterError as exc:
        return _error(str(exc), EXIT_BAD_INPUT)

    from mlg_ros.messages import convert
    from mlg_ros.nodes.compute import DesignRequest

    text = ""
    if gear is not None:
        with open(args.gear, encoding="utf-8") as fh:
            text = fh.read()
    goal = convert.design_goal(DesignRequest(params, spec, multistart=args.multistart),
                               gear.params if gear is not None else None, gear_toml=text)  # fmt: skip

    sent = _send_goal(args, "mlg_call_design", "design", goal, lambda fb: fb.iteration,
                      "too many goals running, more than design.max_variables variables")  # fmt: skip
    if isinstance(sent, int):
        return sent
    status, result = sent
    raw = convert.message_to_dict(result)
    out = {
        "accepted": True, "status": status, "success": result.success, "message": result.message,
        "optimum": convert.design_point_dict(result.optimum), "baseline": convert.design_point_dict(result.baseline),
        "constraints": raw["constraints"], "iterations": result.iterations, "elapsed_s": result.elapsed_s,
        "n_evaluations": result.n_evaluations,
        "variables": {"optimum": dict(zip(result.optimum.variable_names, result.optimum.variable_values)),
                      "baseline": dict(zip(result.baseline.variable_names, result.baseline.variable_values))},
        "enveloping_case": {"optimum": result.optimum.case_name, "baseline": result.baseline.case_name},
        "sizing": {"bore": result.bore, "rod": result.rod},
        "branch": raw["branch"], "n_points": result.n_points, "bag_path": result.bag_path,
        "parameters": raw["parameters"], "interrupted": result.interrupted,
    }  # fmt: skip
    _print(out)
    return EXIT_OK if result.success and status == "succeeded" else EXIT_FAIL


def register(sub):
    cp = sub.add_parser("call", help="call the ROS 2 nodes (solver_node, sweep_node) and print JSON")
    csub = cp.add_subparsers(dest="call_command", required=True, parser_class=type(cp))

    sp = csub.add_parser("solve", help="one equilibrium through solver_node's solve_equilibrium service")
    add_solve_point_options(sp)
    sp.add_argument("--service", default="solve_equilibrium", help="service name (default solve_equilibrium)")
    sp.add_argument("--timeout", type=float, default=10.0, help="seconds for discovery and the answer (default 10)")
    sp.add_argument("--json", action="store_true", help="accepted for symmetry with `mlg solve`: output is always JSON")
    sp.set_defaults(func=cmd_call_solve)

    wp = csub.add_parser("sweep", help="a branch, family or fold curve through sweep_node's sweep action")
    wp.add_argument("--kind", choices=tuple(KINDS), default="branch")
    add_range_options(wp)
    wp.add_argument("--unlock-from-start", action="store_true", help="hold F_unlock at its start-point value")
    wp.add_argument("--param-from", type=float, help="family / fold-curve start (psi_d in deg, b in m)")
    wp.add_argument("--param-to", type=float, help="family / fold-curve end (psi_d in deg, b in m)")
    wp.add_argument("--param-step", type=float, help="family spacing (psi_d in deg, b in m)")
    wp.add_argument("--fold-parameter", choices=("psi_d", "b"), default="psi_d", help="fold curve in (psi_d|b, F_act)")
    wp.add_argument("--fold-kind", choices=("maximum", "minimum"), default="maximum")
    add_gear_options(wp)
    wp.add_argument("--action", default="sweep", help="action name (default sweep)")
    wp.add_argument("--timeout", type=float, default=600.0, help="seconds to wait for the result (default 600)")
    wp.add_argument("--feedback", action="store_true", help="print each feedback message (JSON) on stderr")
    wp.add_argument("--cancel-after", type=int, metavar="N", help="cancel the goal once N points are done")
    wp.add_argument("--points", type=int, default=0, metavar="N",
                    help="the result carries the first N points (at most 10000; default 0: summaries and folds)")
    wp.add_argument("--no-points", action="store_true", help="leave the points list out of the output (n_points stays)")
    wp.add_argument("--json", action="store_true", help="accepted for symmetry: output is always JSON")
    wp.set_defaults(func=cmd_call_sweep)

    from mlg_solver.cli.design import add_design_problem_options

    dp = csub.add_parser("design", help="actuator placement by optimisation through sweep_node's design action "
                         "(the problem of `mlg design`; the optimum's branch published and recorded)")  # fmt: skip
    add_design_problem_options(dp)
    dp.add_argument("--multistart", action="store_true",
                    help="also start from the best cells of a coarse grid (as `mlg design` does; slower)")
    dp.add_argument("--action", default="design", help="action name (default design)")
    dp.add_argument("--timeout", type=float, default=600.0, help="seconds to wait for the result (default 600)")
    dp.add_argument("--feedback", action="store_true", help="print each feedback message (JSON) on stderr")
    dp.add_argument("--cancel-after", type=int, metavar="N", help="cancel the goal after N iterations")
    dp.add_argument("--json", action="store_true", help="accepted for symmetry: output is always JSON")
    dp.set_defaults(func=cmd_call_design, c_bounds=None)


