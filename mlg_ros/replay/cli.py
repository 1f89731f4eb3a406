"""`mlg replay BAG`: the offline replay of a recorded sweep in rerun (registered through the mlg.commands entry points).

Imports neither rclpy nor rerun at registration: rerun is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import os
import sys

from mlg_solver.cli.main import EXIT_BAD_INPUT, EXIT_FAIL, EXIT_OK


def cmd_replay(args) -> int:
    from mlg_ros.bags.layout import BagPathError, resolve_bag

    try:
        files = [os.fspath(resolve_bag(bag).mcap) for bag in args.bag]  # a run directory or its .mcap
    except BagPathError as exc:
        print(f"mlg: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.port is not None and not 0 <= args.port <= 65535:
        print(f"mlg: error: port: must be in [0, 65535], got {args.port}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        import rerun  # noqa: F401
    except ImportError:
        print("mlg: error: rerun-sdk is not installed (scripts/bootstrap.sh --with-rerun)", file=sys.stderr)
        return EXIT_BAD_INPUT
    from mlg_ros.bags.reader import is_mcap
    from mlg_ros.replay.viewer import replay

    for bag in files:
        if not is_mcap(bag):
            print(f"mlg: error: bag: not an MCAP file: {bag}", file=sys.stderr)
            return EXIT_BAD_INPUT

    save = args.save
    if not (save or args.spawn or args.serve):
        save = os.path.splitext(files[0])[0] + ".rrd"  # in the (first) bag's run directory
    bags = files if len(files) > 1 else files[0]
    try:
        replay(bags, save=save, spawn=args.spawn, serve=args.serve, port=args.port, wait=args.serve_seconds)
    except RuntimeError as exc:  # the spawned viewer never listened (no display here, say)
        if not args.spawn:
            raise
        print(f"mlg: error: the rerun viewer did not start or could not be reached ({exc}); on a machine "
              "without a display save the recording instead: --save FILE.rrd", file=sys.stderr)  # fmt: skip
        return EXIT_FAIL
    return EXIT_OK


def register(sub):
    rp = sub.add_parser(
        "replay",
        help="show a recorded sweep (MCAP) in rerun: the 3D gear over the retraction, force curves, folds",
        description="Read a sweep recording (MCAP, mlg_msgs) without ROS and log it to rerun. With none of "
        "--save/--spawn/--serve, saves the (first) bag's .mcap path with the suffix .rrd (bags/<run_id>/<run_id>.rrd). "
        "A file cut short is shown up to the cut. "
        "Several bags: their force curves and series in one recording, each branch labelled by its bag's file "
        "stem (e.g. a one-stay and a two-stay run of the same strut); the 3D gear is the first bag's.",
    )  # fmt: skip
    rp.add_argument("bag", nargs="+", help="bag(s) written by the sweep recorder: the run directory (bags/<run_id>) "
                    "or its .mcap file")  # fmt: skip
    rp.add_argument("--save", metavar="OUT.rrd", help="write a rerun recording file (open with: rerun OUT.rrd)")
    g = rp.add_mutually_exclusive_group()
    g.add_argument("--spawn", action="store_true", help="start a rerun viewer (bound to 127.0.0.1) and stream to it")
    g.add_argument("--serve", action="store_true", help="host a gRPC server on 127.0.0.1 for a viewer to connect to")
    rp.add_argument("--port", type=int, help="viewer / server port (default 9876)")
    rp.add_argument("--serve-seconds", type=float, help=argparse.SUPPRESS)  # tests: stop serving after N s
    rp.set_defaults(func=cmd_replay)


