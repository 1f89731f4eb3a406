"""``mlg call solve`` / ``mlg call sweep``: call the ROS 2 nodes from the shell, print JSON.

Registered through the ``mlg.commands`` entry point ``call`` (pyproject.toml); rclpy and the message types are imported only when a ``call`` command runs, so the
other ``mlg`` commands never load ROS. The gear options are those of ``mlg solve`` (degrees at
this edge, SI otherwise); they are sent as overrides of the node's defaults, except with
``--gear FILE``: then the resolved gear (the file with the options applied, as ``gear_to_toml``
writes it) is sent as the request's ``gear_toml``, so gears with several sidestays work.

Output: one JSON object, the response (``solve``) or the result (``sweep``) as in the message
definitions (SI units, radians; NaN as null), plus ``status`` for sweeps. A sweep's result holds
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
    EXIT_BAD_INPUT, EXIT_FAIL, EXIT_OK, add_gear_options, add_solve_point_options, json_clean, params_from_args,
    solve_mode,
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


def cmd_call_sweep(args) -> int:
    from mlg_solver.gears.params import ParameterError

    try:
        spec = _sweep_spec(args)
    except ParameterError as exc:
        return _error(str(exc), EXIT_BAD_INPUT)

    from mlg_ros.messages import convert
    from mlg_ros.client.client import NodeUnavailable, RosClient

    goal = convert.sweep_goal(spec, send_gear=bool(getattr(args, "gear", None)))
    goal.result_points = args.points

    def on_feedback(fb):
        if args.feedback:
            print(json.dumps(json_clean(convert.message_to_dict(fb))), file=sys.stderr, flush=True)

    def cancel_when(fb):
        return args.cancel_after is not None and fb.points_done >= args.cancel_after

    try:
        with RosClient("mlg_call_sweep") as client:
            accepted, status, result = client.sweep(goal, args.action, timeout=args.timeout,
                                                    on_feedback=on_feedback, cancel_when=cancel_when)  # fmt: skip
    except NodeUnavailable as exc:
        return _error(str(exc), EXIT_UNAVAILABLE)
    if not accepted:
        _print({"accepted": False, "status": status, "success": False,
                "message": "goal rejected (too many sweeps running, more than goal.max_points points, or the node "
                           "is shutting down; the node's log says which)"})  # fmt: skip
        return EXIT_FAIL
    out = {"accepted": True, "status": status, **convert.message_to_dict(result)}
    if args.no_points:
        out.pop("points")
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
    wp.add_argument("--from", dest="from_deg", type=float, default=89.5, help="start angle [deg] (default 89.5)")
    wp.add_argument("--to", dest="to_deg", type=float, default=0.0, help="end angle [deg] (default 0)")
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


