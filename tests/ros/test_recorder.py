"""The MCAP recorder: rosbag2 / Foxglove conventions, two independent readers, crash safety."""

from __future__ import annotations

import json
import math
import time

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")
pytest.importorskip("mcap_ros2")
pytest.importorskip("rosbags")

from _ros_helpers import mcap_ros2_messages, rosbags_messages, same_point, stream_recover, wait_for  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from mlg_msgs.msg import BranchPoint, BranchSummary, Fold  # noqa: E402
from mlg_ros.nodes import compute  # noqa: E402
from mlg_ros.messages import convert  # noqa: E402
from mlg_ros.bags.recorder import (  # noqa: E402
    BagRecorder, TopicSpec, full_definition, msg_dependencies, package_share, type_hash,
)  # fmt: skip

TOPICS = [
    TopicSpec("/mlg_sweep/branch_points", BranchPoint, QoSProfile(depth=1000)),
    TopicSpec("/mlg_sweep/folds", Fold, QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)),
    TopicSpec("/mlg_sweep/summary", BranchSummary, QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)),
]


@pytest.fixture(scope="module")
def branch_messages():
    """A short branch as messages: points, folds, summary."""
    events = []
    compute.run_sweep(compute.SweepSpec("branch", theta1_from=1.56, theta1_to=1.2), events.append)
    t = 1_800_000_000_000_000_000
    out = []
    for k, e in enumerate(events):
        if isinstance(e, compute.SweepPoint):
            out.append((TOPICS[0].name, convert.branch_point_msg(e, "run-1", t + k)))
        elif isinstance(e, compute.SweepFold):
            out.append((TOPICS[1].name, convert.fold_msg(e, "run-1")))
        elif isinstance(e, compute.SweepBranchEnd):
            out.append((TOPICS[2].name, convert.summary_msg(e, "run-1")))
    assert sum(1 for topic, _ in out if topic == TOPICS[0].name) > 10
    return out


def test_schema_text_is_rosbag2s_full_definition():
    text = full_definition("mlg_msgs/msg/BranchPoint")
    share = package_share("mlg_msgs")
    assert text.startswith((share / "msg" / "BranchPoint.msg").read_text())
    sep = "\n" + "=" * 80 + "\n"
    parts = text.split(sep)
    heads = [p.splitlines()[0] for p in parts[1:]]
    assert heads == ["MSG: builtin_interfaces/Time", "MSG: mlg_msgs/GearState", "MSG: geometry_msgs/Point",
                     "MSG: geometry_msgs/Vector3"]  # fmt: skip
    assert parts[2].split("\n", 1)[1] == (share / "msg" / "GearState.msg").read_text()
    assert msg_dependencies("uint8 KIND_A=1  # x\nfloat64[] v\nFold[<=3] f\ngeometry_msgs/Point p # c\n", "p") == [
        "geometry_msgs/Point", "p/Fold"]  # fmt: skip
    description = json.loads((share / "msg" / "BranchPoint.json").read_text())
    assert type_hash("mlg_msgs/msg/BranchPoint") == next(
        h["hash_string"] for h in description["type_hashes"] if h["type_name"] == "mlg_msgs/msg/BranchPoint")
    assert type_hash("mlg_msgs/msg/Fold").startswith("RIHS01_")


def test_round_trip_with_two_independent_readers(tmp_path, branch_messages):
    bag = tmp_path / "run"
    path = bag / "run.mcap"
    with BagRecorder(bag, TOPICS, {"run_id": "run-1", "gear.l1": "2.9"}, custom_data={"k": "v"}) as rec:
        for k, (topic, msg) in enumerate(branch_messages):
            rec.write(topic, msg, 1_800_000_000_000_000_000 + k)
    written = {topic: [m for t, m in branch_messages if t == topic] for topic in (s.name for s in TOPICS)}

    # mcap's indexed reader: header, schemas, channels, metadata records
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.id: s for s in summary.schemas.values()}
        assert {s.name for s in schemas.values()} == {"mlg_msgs/msg/BranchPoint", "mlg_msgs/msg/Fold",
                                                      "mlg_msgs/msg/BranchSummary"}  # fmt: skip
        assert all(s.encoding == "ros2msg" for s in schemas.values())
        for s in schemas.values():
            assert s.data.decode() == full_definition(s.name)
        for ch in summary.channels.values():
            spec = next(t for t in TOPICS if t.name == ch.topic)
            assert ch.message_encoding == "cdr"
            assert ch.metadata["topic_type_hash"] == type_hash(schemas[ch.schema_id].name)
            qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            assert len(qos) == 1 and qos[0]["depth"] == spec.qos.depth
            assert qos[0]["durability"] == ("transient_local" if "folds" in ch.topic else "volatile")
            assert qos[0]["reliability"] == "reliable" and qos[0]["history"] == "keep_last"
            assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
        assert summary.statistics.message_count == len(branch_messages)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert metadata["mlg_run"] == {"run_id": "run-1", "gear.l1": "2.9"}
    bag = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap" and bag["ros_distro"] == "jazzy"
    assert bag["message_count"] == len(branch_messages) and bag["relative_file_paths"] == ["run.mcap"]
    assert bag["starting_time"]["nanoseconds_since_epoch"] == 1_800_000_000_000_000_000
    assert bag["duration"]["nanoseconds"] == len(branch_messages) - 1
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in bag["topics_with_message_count"]}
    assert counts == {topic: len(msgs) for topic, msgs in written.items()}
    for t in bag["topics_with_message_count"]:
        assert t["topic_metadata"]["serialization_format"] == "cdr"
        assert t["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
        assert t["topic_metadata"]["offered_qos_profiles"][0]["history"] == "keep_last"
    assert bag["custom_data"]["k"] == "v"

    # reader 1: mcap-ros2-support decodes with the schema text
    decoded = mcap_ros2_messages(path)
    assert [t for t, _, _ in decoded] == [t for t, _ in branch_messages]
    points = [m for t, m, _ in decoded if t == TOPICS[0].name]
    assert all(same_point(a, b) for a, b in zip(points, written[TOPICS[0].name], strict=True))
    folds = [m for t, m, _ in decoded if t == TOPICS[1].name]
    assert [(f.kind, f.theta1, f.index_lo) for f in folds] == [
        (f.kind, f.theta1, f.index_lo) for f in written[TOPICS[1].name]]  # fmt: skip
    # reader 2: rosbags builds its own types from the schemas
    decoded2 = rosbags_messages(path)
    points2 = [m for t, m, _ in decoded2 if t == TOPICS[0].name]
    assert all(same_point(a, b) for a, b in zip(points2, written[TOPICS[0].name], strict=True))
    summary2 = [m for t, m, _ in decoded2 if t == TOPICS[2].name][0]
    ref = written[TOPICS[2].name][0]
    assert (summary2.peak_force, summary2.n_points) == (ref.peak_force, ref.n_points)
    assert summary2.stop_reason == ref.stop_reason
    assert [ts for _, _, ts in decoded2] == [1_800_000_000_000_000_000 + k for k in range(len(branch_messages))]


def test_periodic_flush_bounds_what_a_crash_loses(tmp_path, branch_messages):
    points = [m for t, m in branch_messages if t == TOPICS[0].name]
    rec = BagRecorder(tmp_path / "crash", TOPICS, {"run_id": "crash"}, flush_period=0.2, chunk_size=1 << 20)
    path = rec.mcap_path
    try:
        t_write = time.monotonic()
        for msg in points[:5]:
            rec.write(TOPICS[0].name, msg)
        # nothing is closed yet and the chunk is far from full: only the flusher thread can
        # make the points readable from the file as it is (what a SIGKILL would leave)
        wait_for(lambda: len(stream_recover(path.read_bytes())[0]) == 5, 5.0, "the periodic flush")
        assert time.monotonic() - t_write < 2.0
        messages, metadata, error = stream_recover(path.read_bytes())
        assert error is not None  # no footer: the stream ends inside the file
        assert [m.name for m in metadata] == ["rosbag2", "mlg_run", "rosbag2_custom_data"]
        assert all(topic == TOPICS[0].name for topic, _ in messages)
        from rclpy.serialization import deserialize_message

        back = [deserialize_message(data, BranchPoint) for _, data in messages]
        assert all(same_point(a, b) for a, b in zip(back, points[:5], strict=True))
    finally:
        rec.close()
    with open(path, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == 5


def test_exception_inside_leaves_a_closed_valid_file(tmp_path, branch_messages):
    with pytest.raises(RuntimeError, match="boom"):
        with BagRecorder(tmp_path / "error", TOPICS, {"run_id": "err"}) as rec:
            for topic, msg in branch_messages[:7]:
                rec.write(topic, msg)
            raise RuntimeError("boom")
    assert rec.closed
    path = rec.mcap_path
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count == 7
        assert {m.name for m in reader.iter_metadata()} == {"mlg_run", "rosbag2", "rosbag2_custom_data"}
    with pytest.raises(ValueError, match="closed"):
        rec.write(TOPICS[0].name, branch_messages[0][1])
    with pytest.raises(FileExistsError):  # a run never overwrites another run's bag
        BagRecorder(tmp_path / "error", TOPICS, {})
    assert math.isfinite(path.stat().st_size)
