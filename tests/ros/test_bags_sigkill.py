"""A recording killed with SIGKILL keeps every message written more than flush_period (0.5 s) before
the kill, and `mlg bag recover` makes it a complete bag that mcap's indexed reader and rosbags open;
a file cut anywhere (inside a chunk too) recovers exactly the messages of its complete chunks."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import pytest
import yaml

pytest.importorskip("rclpy")
pytest.importorskip("mlg_msgs")
pytest.importorskip("rosbags")

from mcap.reader import make_reader  # noqa: E402

from mlg_ros.bags.reader import read_bag  # noqa: E402
from mlg_solver.cli.main import main as mlg  # noqa: E402

FLUSH_PERIOD = 0.5  # the recorder's default, the sweep node's recorder.flush_period default
RECORDER = textwrap.dedent("""
    import sys, time
    from rclpy.qos import QoSProfile
    from mlg_msgs.msg import BranchPoint
    from mlg_ros.bags.recorder import BagRecorder, TopicSpec

    rec = BagRecorder(sys.argv[1], [TopicSpec("/points", BranchPoint, QoSProfile(depth=10))], {"run_id": "kill"},
                      custom_data={"mlg_run_id": "kill"}, chunk_size=1 << 24)  # chunks close on time only
    print("ready", flush=True)
    k = 0
    while True:
        t = time.time_ns()
        rec.write("/points", BranchPoint(run_id="kill", index=k), t)
        sys.stdout.write(f"{k} {t}\\n")
        sys.stdout.flush()
        k += 1
        time.sleep(0.002)
""")


def _rosbags_rows(path) -> list:
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        return [(t, reader.deserialize(raw, c.msgtype).index) for c, t, raw in reader.messages()]


def _mcap_rows(path) -> list:
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.log_time, msg.index) for _, _, m, msg in reader.iter_decoded_messages()]


def test_sigkill_loses_at_most_the_last_flush_period_and_recover_completes_the_bag(tmp_path, capsys):
    bag = tmp_path / "bags" / "kill"
    proc = subprocess.Popen([sys.executable, "-c", RECORDER, str(bag)], stdout=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))  # fmt: skip
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(3 * FLUSH_PERIOD)
        t_kill = time.time_ns()
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
        lines = proc.stdout.read().splitlines()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    written = [tuple(map(int, ln.split())) for ln in lines if len(ln.split()) == 2]  # (index, time) written
    due = [(t, k) for k, t in written if t < t_kill - FLUSH_PERIOD * 1e9]
    assert len(due) > 100

    mcap = bag / "kill.mcap"
    assert not (bag / "metadata.yaml").exists()  # written at close: the killed run has none yet
    cut = read_bag(bag)
    assert not cut.complete and "without its summary and footer" in cut.problem
    from rosbags.highlevel import AnyReaderError

    with pytest.raises(AnyReaderError, match="magic is invalid"):  # rosbags needs the footer
        _rosbags_rows(mcap)
    with pytest.raises(FileNotFoundError, match="metadata"):  # and the directory its metadata.yaml
        _rosbags_rows(bag)

    assert mlg(["bag", "recover", str(bag)]) == 0
    assert "recovered" in capsys.readouterr().out
    rows = _mcap_rows(mcap)
    times = {k: t for k, t in written}
    # a prefix of what was written, with the times it was written at, holding everything that was due
    assert [k for _, k in rows] == list(range(len(rows)))
    assert all(times.get(k, t) == t for t, k in rows)
    assert set(due) <= set(rows), f"lost {len(set(due) - set(rows))} messages written > 0.5 s before SIGKILL"
    assert len(rows) <= len(written) + 1  # the one being printed when killed may be in the file
    assert _rosbags_rows(bag) == _rosbags_rows(mcap) == rows
    with open(mcap, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count == len(rows)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(rows) and info["starting_time"]["nanoseconds_since_epoch"] == rows[0][0]
    assert info["duration"]["nanoseconds"] == rows[-1][0] - rows[0][0]
    assert info["custom_data"]["mlg_run_id"] == "kill"  # written at open, so the killed run kept it
    assert read_bag(bag).complete


@pytest.fixture(scope="module")
def complete_bag(tmp_path_factory):
    """A closed bag of 400 points in many small chunks, and (log time, index) of every point."""
    from rclpy.qos import QoSProfile

    from mlg_msgs.msg import BranchPoint
    from mlg_ros.bags.recorder import BagRecorder, TopicSpec

    spec = TopicSpec("/points", BranchPoint, QoSProfile(depth=10))
    with BagRecorder(tmp_path_factory.mktemp("cut") / "whole", [spec], {"run_id": "whole"}, chunk_size=2048) as rec:
        for k in range(400):
            rec.write("/points", BranchPoint(run_id="whole", index=k, theta1=0.001 * k), 1_000_000 + 10 * k)
    return rec.mcap_path


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.77, 0.999])
def test_a_file_cut_anywhere_recovers_the_messages_of_its_complete_chunks(complete_bag, tmp_path, fraction):
    with open(complete_bag, "rb") as f:
        summary = make_reader(f).get_summary()
    data_end = max(c.chunk_start_offset + c.chunk_length + c.message_index_length for c in summary.chunk_indexes)
    size = int(data_end * fraction)  # a cut in the data section (chunks and their message indexes)
    # expected: from the chunk index of the whole file, the messages of every chunk that ends before the cut
    whole = [c for c in summary.chunk_indexes if c.chunk_start_offset + c.chunk_length <= size]
    last_time = max((c.message_end_time for c in whole), default=None)
    expected = [(1_000_000 + 10 * k, k) for k in range(400) if last_time and 1_000_000 + 10 * k <= last_time]
    assert len(expected) > 0 and len(summary.chunk_indexes) > 8
    bag = tmp_path / "cut"
    bag.mkdir()
    (bag / "cut.mcap").write_bytes(complete_bag.read_bytes()[:size])
    assert mlg(["bag", "recover", str(bag / "cut.mcap")]) == 0
    assert _mcap_rows(bag / "cut.mcap") == expected == _rosbags_rows(bag)
    shutil.rmtree(bag)
