"""The bag of a run as rosbag2 lays it out: one directory with the .mcap and metadata.yaml (PyYAML,
rosbag2 version 9) whose counts and times are those of the messages in the file (counted here with
mcap's indexed reader), the Statistics record, rosbags' AnyReader on the directory and on the file,
the path rules of the readers, `mlg bag info` and `mlg bag recover` on complete bags."""

from __future__ import annotations

import json
import shutil

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")
pytest.importorskip("rosbags")

from mcap.reader import make_reader  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402

from mlg_msgs.msg import BranchPoint, BranchSummary, Fold  # noqa: E402
from mlg_ros.bags.layout import BagPathError, resolve_bag  # noqa: E402
from mlg_ros.bags.reader import read_bag  # noqa: E402
from mlg_ros.bags.recorder import BagRecorder, TopicSpec  # noqa: E402
from mlg_solver.cli.main import main as mlg  # noqa: E402
from mlg_solver.gears.gearfile import gear_to_toml  # noqa: E402
from mlg_solver.gears.params import GearParams  # noqa: E402

TOPICS = [
    TopicSpec("/mlg_sweep/branch_points", BranchPoint, QoSProfile(depth=1000)),
    TopicSpec("/mlg_sweep/folds", Fold, QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)),
    TopicSpec("/mlg_sweep/summary", BranchSummary, QoSProfile(depth=100)),
]
T0 = 1_800_000_000_000_000_000
N_POINTS, N_FOLDS = 150, 3


def _record(directory, chunk_size=4096):
    """A run of N_POINTS points, N_FOLDS folds and one summary at uneven times (t0 + k^2 us)."""
    gear = GearParams().replace(L1=3.1, m_wheel=450.0)
    meta = {"run_id": "run-7", "kind": "branch", "gear_toml": gear_to_toml(gear)}
    with BagRecorder(directory, TOPICS, meta, custom_data={"mlg_run_id": "run-7"}, chunk_size=chunk_size) as rec:
        for k in range(N_POINTS):
            rec.write(TOPICS[0].name, BranchPoint(run_id="run-7", index=k, theta1=1.5 - 0.01 * k), T0 + k * k * 1000)
            if k % 50 == 49:
                rec.write(TOPICS[1].name, Fold(run_id="run-7", kind=1, index_lo=k), T0 + k * k * 1000 + 1)
        rec.write(TOPICS[2].name, BranchSummary(run_id="run-7", n_points=N_POINTS), T0 + N_POINTS**2 * 1000)
    return rec


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    return _record(tmp_path_factory.mktemp("layout") / "run-7")


def _counted_by_mcap(path) -> tuple[dict, int, int]:
    """Messages per topic and the first / last log time, by mcap's indexed reader."""
    counts, times = {}, []
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.append(message.log_time)
    return counts, min(times), max(times)


def test_one_directory_per_run_with_rosbag2_metadata(bag):
    assert sorted(p.name for p in bag.path.iterdir()) == ["metadata.yaml", "run-7.mcap"]
    assert bag.mcap_path == bag.path / "run-7.mcap"
    doc = yaml.safe_load((bag.path / "metadata.yaml").read_text())
    assert list(doc) == ["rosbag2_bagfile_information"]
    info = doc["rosbag2_bagfile_information"]
    counts, first, last = _counted_by_mcap(bag.mcap_path)
    assert counts == {TOPICS[0].name: N_POINTS, TOPICS[1].name: N_FOLDS, TOPICS[2].name: 1}
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["message_count"] == sum(counts.values())
    assert info["starting_time"]["nanoseconds_since_epoch"] == first == T0
    assert info["duration"]["nanoseconds"] == last - first == N_POINTS**2 * 1000
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]} == counts
    types = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"] for t in info["topics_with_message_count"]}
    assert types[TOPICS[1].name] == "mlg_msgs/msg/Fold"
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in info["topics_with_message_count"]}  # fmt: skip
    assert qos[TOPICS[1].name][0]["durability"] == "transient_local" and qos[TOPICS[0].name][0]["depth"] == 1000
    assert info["relative_file_paths"] == ["run-7.mcap"]
    assert info["files"] == [{"path": "run-7.mcap", "starting_time": {"nanoseconds_since_epoch": first},
                              "duration": {"nanoseconds": last - first}, "message_count": sum(counts.values())}]  # fmt: skip
    assert info["custom_data"] == {"mlg_run_id": "run-7", "mcap_chunk_compression": "zstd"}
    # the MCAP file carries the same mapping (rosbag2's `rosbag2` record) and the Statistics record
    with open(bag.mcap_path, "rb") as f:
        reader = make_reader(f)
        stats = reader.get_summary().statistics
        channels = reader.get_summary().channels
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert stats.message_count == sum(counts.values()) and stats.chunk_count > 1
    assert (stats.message_start_time, stats.message_end_time) == (first, last)
    assert {channels[c].topic: n for c, n in stats.channel_message_counts.items()} == counts
    assert yaml.safe_load(records["rosbag2"]["serialized_metadata"]) == info


@pytest.mark.parametrize("which", ["directory", "file"])
def test_rosbags_anyreader_opens_the_directory_and_the_file(bag, which):
    from rosbags.highlevel import AnyReader

    path = bag.path if which == "directory" else bag.mcap_path
    counts, first, last = _counted_by_mcap(bag.mcap_path)
    with AnyReader([path]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        assert reader.message_count == sum(counts.values()) and reader.start_time == first
        rows = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    points = [m for topic, _, m in rows if topic == TOPICS[0].name]
    assert [p.index for p in points] == list(range(N_POINTS))
    assert [t for topic, t, _ in rows if topic == TOPICS[0].name] == [T0 + k * k * 1000 for k in range(N_POINTS)]
    assert [m.n_points for topic, _, m in rows if topic == TOPICS[2].name] == [N_POINTS]


def test_readers_take_the_directory_or_the_file(bag, tmp_path):
    by_dir, by_file = read_bag(bag.path), read_bag(bag.mcap_path)
    assert by_dir.complete and by_dir.path == by_file.path == str(bag.mcap_path)
    assert by_dir.topics == by_file.topics == {TOPICS[0].name: ("mlg_msgs/msg/BranchPoint", N_POINTS),
                                               TOPICS[1].name: ("mlg_msgs/msg/Fold", N_FOLDS),
                                               TOPICS[2].name: ("mlg_msgs/msg/BranchSummary", 1)}  # fmt: skip
    assert list(by_dir.branches[0].index) == list(range(N_POINTS))
    # a directory without metadata.yaml: its only .mcap; with two, or none: an error naming what it found
    loose = tmp_path / "loose"
    loose.mkdir()
    shutil.copy(bag.mcap_path, loose / "a.mcap")
    assert resolve_bag(loose).mcap == loose / "a.mcap"
    shutil.copy(bag.mcap_path, loose / "b.mcap")
    with pytest.raises(BagPathError, match=r"exactly one \.mcap file \(found: a\.mcap, b\.mcap\)"):
        read_bag(loose)
    with pytest.raises(BagPathError, match="no such file or directory"):
        read_bag(tmp_path / "missing")
    # metadata.yaml names the file
    listed = tmp_path / "listed"
    shutil.copytree(bag.path, listed)
    (listed / "run-7.mcap").rename(listed / "other.mcap")
    with pytest.raises(BagPathError, match="names 'run-7.mcap'"):
        resolve_bag(listed)


def test_recorder_refuses_a_file_path_and_an_existing_run(bag, tmp_path):
    with pytest.raises(ValueError, match=r"path: the bag is the run directory"):
        BagRecorder(tmp_path / "run.mcap", TOPICS)
    with pytest.raises(FileExistsError):
        BagRecorder(bag.path, TOPICS)
    assert not (tmp_path / "run.mcap").exists()


def test_mlg_bag_info(bag, capsys):
    assert mlg(["bag", "info", str(bag.path)]) == 0
    out = capsys.readouterr().out
    assert "state:         complete" in out and "metadata.yaml: agrees with the file" in out
    assert f"{TOPICS[0].name}      {N_POINTS}  mlg_msgs/msg/BranchPoint" in out
    assert "run:           run-7 (branch)" in out and "1 stay(s), L1 = 3.1 m" in out and "m_wheel = 450 kg" in out
    assert mlg(["bag", "info", str(bag.mcap_path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    counts, first, last = _counted_by_mcap(bag.mcap_path)
    assert {t["name"]: t["messages"] for t in info["topics"]} == counts
    assert info["messages"] == sum(counts.values()) and info["duration_s"] == pytest.approx((last - first) * 1e-9)
    assert mlg(["bag", "info", str(bag.path / "nothing")]) == 2
    assert "no such file or directory" in capsys.readouterr().err


def test_recover_leaves_a_complete_bag_alone_and_rewrites_its_metadata(bag, tmp_path, capsys):
    copy = tmp_path / "run-7"
    shutil.copytree(bag.path, copy)
    original = (copy / "run-7.mcap").read_bytes()
    written = yaml.safe_load((copy / "metadata.yaml").read_text())
    assert mlg(["bag", "recover", str(copy)]) == 0
    assert "nothing to do" in capsys.readouterr().out
    (copy / "metadata.yaml").unlink()
    assert mlg(["bag", "recover", str(copy / "run-7.mcap")]) == 0
    assert "was complete" in capsys.readouterr().out
    # the metadata rebuilt from the file's records equals what the recorder wrote from its counters
    assert yaml.safe_load((copy / "metadata.yaml").read_text()) == written
    assert (copy / "run-7.mcap").read_bytes() == original
    # a file that shares its directory with another bag's file is not a run directory
    shutil.copy(copy / "run-7.mcap", copy / "second.mcap")
    assert mlg(["bag", "recover", str(copy / "second.mcap")]) == 2
    assert "shares its directory with run-7.mcap" in capsys.readouterr().err


def test_mlg_replay_takes_the_run_directory(bag, tmp_path, capsys):
    pytest.importorskip("rerun")
    out = tmp_path / "run.rrd"
    assert mlg(["replay", str(bag.path), "--save", str(out)]) == 0
    assert out.stat().st_size > 1000
    empty = tmp_path / "empty"
    empty.mkdir()
    assert mlg(["replay", str(empty)]) == 2
    assert "must hold exactly one .mcap file (found: none)" in capsys.readouterr().err
