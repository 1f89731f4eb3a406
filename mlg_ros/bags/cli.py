"""``mlg bag info BAG`` and ``mlg bag recover BAG...`` (registered through the mlg.commands entry
points). BAG: a run directory (``bags/<run_id>``) or its ``.mcap`` file. Imports no rclpy.

Exit status: 0 done; 1 ``info`` of a bag cut short (run ``mlg bag recover``) or a recovery that
failed; 2 a path that names no bag.
"""

from __future__ import annotations

import json
import math
import sys
from datetime import datetime, timezone

from mlg_solver.cli.main import EXIT_BAD_INPUT, EXIT_FAIL, EXIT_OK


def bag_info(path) -> dict:
    """What ``mlg bag info`` prints, as a dict: files, state, topics, counts, times, run, gear."""
    from mlg_ros.bags.contents import scan_bag
    from mlg_ros.bags.layout import read_metadata, resolve_bag

    bag = resolve_bag(path)
    seen = scan_bag(bag.mcap)
    topics = [{"name": t.name, "type": t.type, "messages": t.message_count} for t in seen.topics()]
    yaml_state = "missing"
    if bag.metadata_yaml.is_file():
        meta = read_metadata(bag.directory)
        listed = {t["topic_metadata"]["name"]: t["message_count"] for t in meta.get("topics_with_message_count", [])}
        counted = {t["name"]: t["messages"] for t in topics}
        agrees = meta.get("message_count") == seen.message_count and listed == counted
        yaml_state = "agrees with the file" if agrees else "DISAGREES with the file (run `mlg bag recover`)"
    run = seen.record("mlg_run") or {}
    return {
        "directory": str(bag.directory),
        "mcap": str(bag.mcap),
        "bytes": bag.mcap.stat().st_size,
        "complete": seen.complete,
        "problem": seen.problem,
        "metadata_yaml": yaml_state,
        "profile": seen.profile,
        "library": seen.library,
        "messages": seen.message_count,
        "start_ns": seen.start_ns,
        "duration_s": (seen.end_ns - seen.start_ns) * 1e-9 if seen.start_ns is not None else 0.0,
        "topics": topics,
        "run_id": run.get("run_id", ""),
        "kind": run.get("kind", ""),
        "gear": _gear_line(run.get("gear_toml")),
        "custom_data": seen.custom_data,
    }


def _gear_line(gear_toml: str | None) -> str:
    if not gear_toml:
        return "not recorded (no gear_toml in the mlg_run record)"
    from mlg_solver.gears.gearfile import gear_from_toml_text

    try:
        g = gear_from_toml_text(gear_toml, "the recorded gear_toml")
    except Exception as exc:  # noqa: BLE001 - a bad record is reported, not raised
        return f"unreadable gear_toml ({type(exc).__name__}: {exc})"
    act = g.actuator
    return (f"{g.n_stays} stay(s), L1 = {g.L1:g} m, m1 = {g.m1:g} kg, m_wheel = {g.m_wheel:g} kg; actuator "
            f"a = {act.a:g} m, b = {act.b:g} m, psi_d = {math.degrees(act.psi_d):.6g} deg")  # fmt: skip


def _print_info(info: dict) -> None:
    state = "complete"
    if not info["complete"]:
        state = f"INCOMPLETE: {info['problem']} (run `mlg bag recover {info['directory']}`)"
    start = "-"
    if info["start_ns"] is not None:
        start = datetime.fromtimestamp(info["start_ns"] * 1e-9, timezone.utc).isoformat(timespec="milliseconds")
    print(f"bag:           {info['directory']}")
    print(f"file:          {info['mcap']} ({info['bytes']} bytes, profile {info['profile'] or '-'}, "
          f"{info['library'] or '-'})")  # fmt: skip
    print(f"state:         {state}")
    print(f"metadata.yaml: {info['metadata_yaml']}")
    print(f"messages:      {info['messages']} from {start} over {info['duration_s']:.3f} s")
    if info["run_id"] or info["kind"]:
        print(f"run:           {info['run_id']} ({info['kind']})")
    print(f"gear:          {info['gear']}")
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    print("topics:")
    for t in info["topics"]:
        print(f"  {t['name']:<{width}}  {t['messages']:>7}  {t['type']}")


def cmd_info(args) -> int:
    from mlg_ros.bags.layout import BagPathError

    try:
        info = bag_info(args.bag)
    except BagPathError as exc:
        print(f"mlg: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        _print_info(info)
    return EXIT_OK if info["complete"] else EXIT_FAIL


def cmd_recover(args) -> int:
    from mlg_ros.bags.layout import BagPathError
    from mlg_ros.bags.recover import recover_bag

    status = EXIT_OK
    for bag in args.bag:
        try:
            print(recover_bag(bag).summary)
        except BagPathError as exc:
            print(f"mlg: error: {exc}", file=sys.stderr)
            status = max(status, EXIT_BAD_INPUT)
        except (OSError, RuntimeError) as exc:
            print(f"mlg: error: recovering {bag} failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            status = max(status, EXIT_FAIL)
    return status


def register(sub):
    bp = sub.add_parser(
        "bag",
        help="inspect or repair a recorded bag (a run directory with its .mcap and metadata.yaml)",
        description="Bags as the sweep node records them: bags/<run_id>/ holding <run_id>.mcap and rosbag2's "
        "metadata.yaml (docs/bags.md). BAG is the run directory or its .mcap file.",
    )  # fmt: skip
    verbs = bp.add_subparsers(dest="bag_command", metavar="{info,recover}", required=True)
    ip = verbs.add_parser("info", help="topics, message counts, duration, the run and its gear; complete or not",
                          description="Exit status 1 when the bag is cut short (run `mlg bag recover BAG`).")  # fmt: skip
    ip.add_argument("bag", metavar="BAG", help="run directory (bags/<run_id>) or its .mcap file")
    ip.add_argument("--json", action="store_true", help="print the information as JSON")
    ip.set_defaults(func=cmd_info)
    rp = verbs.add_parser(
        "recover", help="rewrite a bag cut short (e.g. after SIGKILL) into a complete one, with metadata.yaml",
        description="Copies every record up to the last complete one into a new, complete MCAP file (summary, "
        "Statistics, footer) that replaces the old one, and writes metadata.yaml. A complete bag is left as it is "
        "(its metadata.yaml is written if missing).",
    )  # fmt: skip
    rp.add_argument("bag", metavar="BAG", nargs="+", help="run directory (bags/<run_id>) or its .mcap file")
    rp.set_defaults(func=cmd_recover)
