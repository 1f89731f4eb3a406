"""Sample recordings for the replay's screenshots (``make screenshots``) and its tests: a sweep
(:class:`mlg_ros.nodes.compute.SweepSpec`) run in this process and written to MCAP by the real
recorder (:class:`mlg_ros.bags.recorder.BagRecorder`) as the sweep node writes it (the three topics,
branch ids ``run_id`` or ``run_id/k`` for family members, the ``mlg_run`` metadata record), without
a ROS graph: rclpy is needed for the message types only.
"""

from __future__ import annotations

import json
from pathlib import Path

TOPICS = ("/mlg_sweep/branch_points", "/mlg_sweep/folds", "/mlg_sweep/summary")
START_NS = 1_765_700_000_000_000_000  # stamp of the first message; one message per millisecond


def record_sweep(spec, path, chunk_size: int = 16384, run_id: str = "20261214T000000.000000Z_sample") -> Path:
    """Run ``spec`` and record it into the run directory ``path`` (``path/<name>.mcap`` and its
    metadata.yaml, closed: summary and footer); returns the .mcap file's path. Raises RuntimeError
    with the solver's message when the sweep does not succeed."""
    from mlg_msgs.msg import BranchPoint, BranchSummary, Fold
    from rclpy.qos import QoSProfile

    from mlg_ros.bags.recorder import BagRecorder, TopicSpec
    from mlg_ros.messages import convert
    from mlg_ros.nodes import compute

    topics = [TopicSpec(TOPICS[0], BranchPoint, QoSProfile(depth=1000)),
              TopicSpec(TOPICS[1], Fold, QoSProfile(depth=100)),
              TopicSpec(TOPICS[2], BranchSummary, QoSProfile(depth=100))]  # fmt: skip
    params = convert.message_to_dict(convert.gear_parameters_msg(spec.params))
    meta = {"run_id": run_id, "kind": spec.kind.value, "parameter_name": spec.parameter_name,
            "fold_kind": spec.fold_kind if spec.kind is compute.SweepKind.FOLD_CURVE else "",
            "parameters_json": json.dumps(params)}  # fmt: skip
    multi = spec.kind in (compute.SweepKind.FAMILY_PSI_D, compute.SweepKind.FAMILY_B)
    clock = [START_NS]
    with BagRecorder(path, topics, meta, chunk_size=chunk_size) as rec:

        def emit(event):
            clock[0] += 1_000_000
            bid = f"{run_id}/{getattr(event, 'branch', 0)}" if multi else run_id
            if isinstance(event, compute.SweepPoint):
                rec.write(TOPICS[0], convert.branch_point_msg(event, bid, clock[0]), clock[0])
            elif isinstance(event, compute.SweepFold):
                rec.write(TOPICS[1], convert.fold_msg(event, bid), clock[0])
            elif isinstance(event, compute.SweepBranchEnd):
                rec.write(TOPICS[2], convert.summary_msg(event, bid), clock[0])

        outcome = compute.run_sweep(spec, emit)
    if not outcome.success:
        raise RuntimeError(f"sweep {spec.kind.value} failed: {outcome.message}")
    return Path(rec.mcap_path)
