"""``mlg explore``: a grid or Latin hypercube of designs x load cases, one table row each.

Serial by default; ``--workers N`` (N >= 2) runs a Dask LocalCluster of N single-threaded
processes on 127.0.0.1; ``--scheduler ADDR`` sends the work to a running Dask scheduler
(``tls://`` with ``--tls-ca-file/--tls-cert/--tls-key``, or Dask's ``distributed.comm.tls.*``
configuration). Rows already in ``--out`` are skipped (a resumed run computes only the rest).
"""

from __future__ import annotations

import functools
import math
import sys

from mlg_solver.cli.continuation import add_unlock_options
from mlg_solver.cli.main import (
    EXIT_FAIL, EXIT_OK, _bad_input, _emit, add_gear_options, add_range_options, params_from_args,
)  # fmt: skip


def _security(args):
    """A distributed.security.Security from the --tls-* options, or None (Dask's configuration)."""
    tls = {"tls_ca_file": args.tls_ca_file, "tls_client_cert": args.tls_cert, "tls_client_key": args.tls_key}
    if not any(tls.values()):
        return None
    from distributed.security import Security

    return Security(require_encryption=True, **{k: v for k, v in tls.items() if v})


def _runner(args):
    from mlg_solver.analysis.explore import dask_results, serial_results
    from mlg_solver.gears.params import ParameterError

    if args.workers < 1:
        raise ParameterError("workers", f"must be >= 1, got {args.workers}")
    if args.scheduler is not None:
        return functools.partial(dask_results, scheduler=args.scheduler, security=_security(args))
    if _security(args) is not None:
        raise ParameterError("tls", "--tls-ca-file/--tls-cert/--tls-key are for a --scheduler tls://HOST:PORT")
    if args.workers == 1:
        return serial_results
    return functools.partial(dask_results, workers=args.workers)


def cmd_explore(args) -> int:
    from mlg_solver.analysis.explore import DEFAULT_CHUNK, DesignSpace, RunOptions, explore, parse_case, parse_vary
    from mlg_solver.gears.gearfile import read_gear_file
    from mlg_solver.gears.params import ParameterError

    try:
        base = params_from_args(args)
        ranges = tuple(parse_vary(v) for v in args.vary)
        method = "lhs" if args.lhs is not None else "grid"
        space = DesignSpace(ranges, method, args.lhs or 0, args.seed)
        cases = [*(read_gear_file(args.gear).cases if args.gear else ()), *(parse_case(c) for c in args.case)]
        opts = RunOptions(math.radians(args.from_deg), math.radians(args.to_deg),
                          "start" if args.unlock_from_start else "fixed")  # fmt: skip
        runner = _runner(args)
        bar = _progress(args)
        try:
            chunk = DEFAULT_CHUNK if args.chunk is None else args.chunk
            summary = explore(base, space, cases, args.out, runner, opts, chunk=chunk,
                              on_rows=None if bar is None else functools.partial(_advance, bar))  # fmt: skip
        finally:
            if bar is not None:
                bar.close()
    except ParameterError as exc:
        return _bad_input(exc, args.json)
    d = {
        "out": summary.out, "designs": summary.n_designs, "cases": summary.n_cases, "rows": summary.n_rows,
        "skipped": summary.n_skipped, "computed": summary.n_computed, "branches": summary.n_branches,
        "status": summary.status_counts, "elapsed_s": summary.elapsed_s,
    }  # fmt: skip
    text = (
        f"{summary.n_designs} designs x {summary.n_cases} cases -> {summary.out}: {summary.n_computed} rows computed "
        f"on {summary.n_branches} branches, {summary.n_skipped} already there, {summary.elapsed_s:.2f} s; "
        + ", ".join(f"{k} {v}" for k, v in sorted(summary.status_counts.items()))
    )
    _emit(d, args.json, text)
    return EXIT_OK if summary.status_counts.get("ok", 0) else EXIT_FAIL


def _advance(bar, n, todo):
    bar.total = todo
    bar.update(n)


def _progress(args):
    """A tqdm bar on stderr when it is a terminal and not --quiet (shown once a run takes 0.5 s), else None."""
    if args.quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(unit="row", file=sys.stderr, desc="mlg explore", dynamic_ncols=True, delay=0.5)  # runs > 0.5 s


def register(sub):
    ep = sub.add_parser(
        "explore",
        help="designs (grid or Latin hypercube) x load cases: one branch per hardpoint set, metrics table "
        "(Parquet or CSV); serial, local processes or a Dask cluster; resumable",
    )  # fmt: skip
    add_gear_options(ep)
    add_unlock_options(ep)
    ep.add_argument("--vary", action="append", default=[], metavar="NAME=LO:HI[:N]", required=True,
                    help="a varied parameter (names of `mlg params`; hardpoint coordinates A_X, A_Y, A_Z, B_x, B_s, "
                    "B_p, E_x, E_s, E_p, stayN. prefix for stay N; SI, *_deg in degrees); N points with --grid")  # fmt: skip
    g = ep.add_mutually_exclusive_group()
    g.add_argument("--grid", action="store_true", help="every combination of the ranges' N points (the default)")
    g.add_argument("--lhs", type=int, metavar="N", help="a Latin hypercube of N designs instead")
    ep.add_argument("--seed", type=int, default=0, help="seed of the Latin hypercube (default 0)")
    ep.add_argument("--case", action="append", default=[], metavar="NAME:KEY=VALUE,...",
                    help="a load case (repeatable), after the --gear file's [[case]] tables, with their keys: "
                    "load_factor (gravity x n), flow_speed [m/s], flow_angle_deg, moment [N m], unlock_force [N], "
                    "direction; none at all: one case, the gear's own loads")  # fmt: skip
    ep.add_argument("--out", required=True, metavar="FILE", help="the table: FILE.parquet or FILE.csv")
    ep.add_argument("--workers", type=int, default=1,
                    help="1: serial in this process (default); N >= 2: a Dask LocalCluster of N processes on 127.0.0.1")  # fmt: skip
    ep.add_argument("--scheduler", metavar="ADDR", help="a running Dask scheduler, tcp://HOST:PORT or tls://HOST:PORT")
    ep.add_argument("--tls-ca-file", metavar="PEM", help="CA certificate(s) for a tls:// scheduler")
    ep.add_argument("--tls-cert", metavar="PEM", help="this client's certificate (tls://)")
    ep.add_argument("--tls-key", metavar="PEM", help="this client's private key (tls://)")
    ep.add_argument("--chunk", type=int, default=None, help="branches per task (default 32, about 0.4 s of work)")
    add_range_options(ep)
    ep.add_argument("--quiet", action="store_true", help="no progress bar")
    ep.add_argument("--json", action="store_true")
    ep.set_defaults(func=cmd_explore)
