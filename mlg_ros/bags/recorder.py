"""Record ROS 2 messages to a bag that rosbag2, rosbags and Foxglove read: a run directory
holding one MCAP file and ``metadata.yaml`` (:mod:`mlg_ros.bags.layout`, docs/bags.md).

The MCAP file follows what rosbag2's MCAP storage plugin (Jazzy) writes:

* header profile ``ros2``; one schema per message type, encoding ``ros2msg``, whose data is the
  full definition text: the type's .msg, then for each dependency (depth first, sorted, each
  once) a line of 80 ``=``, a line ``MSG: pkg/Type`` and that type's .msg (the texts installed in
  ``<prefix>/share/<pkg>/msg``);
* channels with message encoding ``cdr`` and the metadata ``offered_qos_profiles`` (rosbag2's
  YAML list of QoS profiles) and ``topic_type_hash`` (RIHS01, from
  ``<prefix>/share/<pkg>/msg/<Type>.json``);
* metadata records written at open: ``rosbag2`` with ``ROS_DISTRO`` (as rosbag2 does),
  ``mlg_run`` (the run's parameters) and ``rosbag2_custom_data`` (the custom data, so that a
  recording cut short keeps it); at close ``rosbag2`` with ``serialized_metadata``, the bag
  metadata (version 9), then the summary with its Statistics record and the footer.

Messages are serialized with ``rclpy.serialization.serialize_message`` (CDR). Crash safety: a
thread closes the current chunk and hands the file to the OS every ``flush_period / 2`` seconds
while messages are pending (and a chunk is closed whenever it exceeds ``chunk_size`` bytes), so a
process killed with SIGKILL leaves a file without footer that holds every message written more
than ``flush_period`` (0.5 s) before the kill; ``mlg bag recover`` (:mod:`mlg_ros.bags.recover`)
rewrites it into a complete bag. :meth:`BagRecorder.close` (also on exceptions, as a context
manager) writes the summary, the footer and ``metadata.yaml``.
"""

from __future__ import annotations

import json
import os
import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from mlg_ros.bags.contents import compression_name
from mlg_ros.bags.layout import (
    CUSTOM_DATA_RECORD, ROS_DISTRO, ROSBAG2_RECORD, SERIALIZED_METADATA, TopicRecord, dump_yaml, rosbag2_metadata,
    run_files, write_metadata,
)  # fmt: skip

PRIMITIVE_TYPES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
# rosbag2 writes a duration of 0 ("use the default", i.e. infinite) as the largest rmw duration.
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


# --- message definitions ----------------------------------------------------------------------
def package_share(package: str) -> Path:
    """``<prefix>/share/<package>``: from the ament index if AMENT_PREFIX_PATH names the prefix,
    else from the location of the package's Python module (the layout of the ROS wheels)."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            return Path(get_package_share_directory(package))
        except (PackageNotFoundError, LookupError, OSError, ValueError):
            pass
    except ImportError:
        pass
    module = __import__(package)
    start = Path(module.__file__).resolve().parent
    for parent in start.parents:
        candidate = parent / "share" / package
        if (candidate / "package.xml").is_file():
            return candidate
    raise LookupError(f"cannot find share/{package} (no ament index entry, none above {start})")


def _split_type(type_name: str) -> tuple[str, str]:
    """("pkg", "Type") of "pkg/msg/Type" or "pkg/Type"."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f"not a message type name: {type_name!r} (want pkg/msg/Type)")


_FIELD_RE = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_]*(?:/[A-Za-z][A-Za-z0-9_]*)?)(?:<=\d+)?(?:\[[^\]]*\])?\s+\S")


def msg_dependencies(text: str, package: str) -> list[str]:
    """Sorted non-primitive field types ("pkg/Type") used by a .msg text."""
    deps = set()
    for line in text.splitlines():
        code = line.split("#", 1)[0]
        m = _FIELD_RE.match(code)
        if not m:
            continue
        t = m.group(1)
        if t in PRIMITIVE_TYPES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


def msg_text(type_name: str) -> str:
    package, name = _split_type(type_name)
    return (package_share(package) / "msg" / f"{name}.msg").read_text()


def full_definition(type_name: str) -> str:
    """The ros2msg schema text of a type (root .msg + each dependency once, depth first)."""
    seen: set = set()

    def expand(t: str) -> str:
        package, _ = _split_type(t)
        text = msg_text(t)
        out = text
        for dep in msg_dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + "=" * 80 + "\n" + f"MSG: {dep}\n" + expand(dep)
        return out

    return expand(type_name)


def type_hash(type_name: str) -> str:
    """RIHS01 type hash of ``pkg/msg/Type`` from the installed type description."""
    package, name = _split_type(type_name)
    description = json.loads((package_share(package) / "msg" / f"{name}.json").read_text())
    full = f"{package}/msg/{name}"
    for entry in description["type_hashes"]:
        if entry["type_name"] == full:
            return entry["hash_string"]
    raise LookupError(f"no type hash for {full} in its type description")


def type_name_of(msg_class) -> str:
    """``pkg/msg/Type`` of a generated message class."""
    module = msg_class.__module__.split(".")  # pkg.msg._type
    return f"{module[0]}/msg/{msg_class.__name__}"


# --- QoS and metadata in rosbag2's YAML form ---------------------------------------------------
def _duration(d) -> dict:
    ns = d.nanoseconds
    return dict(_INFINITE) if ns == 0 else {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


_HISTORY = {HistoryPolicy.KEEP_LAST: "keep_last", HistoryPolicy.KEEP_ALL: "keep_all"}
_RELIABILITY = {ReliabilityPolicy.RELIABLE: "reliable", ReliabilityPolicy.BEST_EFFORT: "best_effort"}
_DURABILITY = {DurabilityPolicy.VOLATILE: "volatile", DurabilityPolicy.TRANSIENT_LOCAL: "transient_local"}
_LIVELINESS = {LivelinessPolicy.AUTOMATIC: "automatic", LivelinessPolicy.MANUAL_BY_TOPIC: "manual_by_topic"}


def qos_dict(qos: QoSProfile) -> dict:
    """One QoS profile as rosbag2 (metadata version 9) writes it."""
    return {
        "history": _HISTORY.get(qos.history, "system_default"),
        "depth": int(qos.depth),
        "reliability": _RELIABILITY.get(qos.reliability, "system_default"),
        "durability": _DURABILITY.get(qos.durability, "system_default"),
        "deadline": _duration(qos.deadline),
        "lifespan": _duration(qos.lifespan),
        "liveliness": _LIVELINESS.get(qos.liveliness, "system_default"),
        "liveliness_lease_duration": _duration(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles: list[QoSProfile]) -> str:
    """The channel metadata ``offered_qos_profiles``: the profiles as a YAML list (PyYAML)."""
    return dump_yaml([qos_dict(q) for q in profiles])


# --- the recorder -----------------------------------------------------------------------------
@dataclass(frozen=True)
class TopicSpec:
    name: str  # fully resolved topic name, e.g. /mlg_sweep/branch_points
    msg_class: type
    qos: QoSProfile


@dataclass
class _Channel:
    spec: TopicSpec
    type_name: str
    type_hash: str
    channel_id: int
    count: int = 0
    sequence: int = 0


class BagRecorder:
    """The bag of one run: the directory ``path`` (created; it must not exist) holding
    ``<path name>.mcap`` (``mcap_path``) and, once closed, ``metadata.yaml``. Thread-safe:
    ``write`` from any thread; a flusher thread runs inside.

    ``metadata``: the ``mlg_run`` record (str -> str). ``custom_data``: extra strings for the
    rosbag2 metadata's ``custom_data``. ``flush_period`` [s]: the longest a written message stays
    in memory only (what a SIGKILL may lose).
    """

    def __init__(
        self,
        path,
        topics: list[TopicSpec],
        metadata: dict[str, str] | None = None,
        *,
        custom_data: dict[str, str] | None = None,
        flush_period: float = 0.5,
        chunk_size: int = 64 * 1024,
        compression: CompressionType = CompressionType.ZSTD,
        library: str = "mlg_ros",
    ):
        if not flush_period > 0:
            raise ValueError(f"flush_period must be > 0 s, got {flush_period!r}")
        if not chunk_size > 0:
            raise ValueError(f"chunk_size must be > 0 bytes, got {chunk_size!r}")
        files = run_files(path)
        if files.directory.suffix == ".mcap":
            raise ValueError(f"path: the bag is the run directory that holds the .mcap file (e.g. bags/<run_id>), "
                             f"got {files.directory}")  # fmt: skip
        types = {}  # type name -> (full definition, type hash): looked up before anything is created
        for spec in topics:
            tname = type_name_of(spec.msg_class)
            if tname not in types:
                types[tname] = (full_definition(tname), type_hash(tname))
        self.path = files.directory
        self.mcap_path = files.mcap
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.mkdir()  # FileExistsError: never overwrite another run's bag
        self._lock = threading.Lock()
        self._stream = open(self.mcap_path, "xb")
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=compression)
        self._channels: dict[str, _Channel] = {}
        self._custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._start_ns = None
        self._end_ns = None
        self._closed = False
        self._dirty = False
        self._compression = compression
        self._writer.start(profile="ros2", library=library)
        self._writer.add_metadata(ROSBAG2_RECORD, {"ROS_DISTRO": ROS_DISTRO})
        self._writer.add_metadata("mlg_run", {str(k): str(v) for k, v in (metadata or {}).items()})
        self._writer.add_metadata(CUSTOM_DATA_RECORD, self._custom_data)
        schemas = {}
        for spec in topics:
            tname = type_name_of(spec.msg_class)
            definition, thash = types[tname]
            if tname not in schemas:
                schemas[tname] = self._writer.register_schema(tname, "ros2msg", definition.encode())
            channel_metadata = {"offered_qos_profiles": qos_yaml([spec.qos]), "topic_type_hash": thash}
            cid = self._writer.register_channel(spec.name, "cdr", schemas[tname], channel_metadata)
            self._channels[spec.name] = _Channel(spec, tname, thash, cid)
        self._writer.flush()
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_loop, args=(flush_period / 2,), name="mlg-bag-flush",
                                         daemon=True)  # fmt: skip
        self._flusher.start()

    # -- writing ---------------------------------------------------------------------------
    def write(self, topic: str, msg, time_ns: int | None = None) -> None:
        """Serialize and append ``msg`` on ``topic`` with log and publish time ``time_ns``
        (``msg`` may also be the CDR bytes of ``serialize_message``)."""
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        t = time.time_ns() if time_ns is None else int(time_ns)
        with self._lock:
            if self._closed:
                raise ValueError(f"bag {self.path} is closed")
            ch = self._channels[topic]
            self._writer.add_message(ch.channel_id, log_time=t, data=data, publish_time=t, sequence=ch.sequence)
            ch.sequence += 1
            ch.count += 1
            self._start_ns = t if self._start_ns is None else min(self._start_ns, t)
            self._end_ns = t if self._end_ns is None else max(self._end_ns, t)
            self._dirty = True

    def flush(self) -> None:
        """Close the current chunk and hand everything to the OS (survives a SIGKILL)."""
        with self._lock:
            if not self._closed and self._dirty:
                self._writer.flush()
                self._dirty = False

    def _flush_loop(self, tick):
        while not self._stop.wait(tick):
            self.flush()

    @property
    def message_counts(self) -> dict[str, int]:
        with self._lock:
            return {name: ch.count for name, ch in self._channels.items()}

    # -- closing ---------------------------------------------------------------------------
    def rosbag2_metadata(self) -> dict:
        """The bag metadata (rosbag2 metadata.yaml content, version 9) for the messages so far."""
        topics = [TopicRecord(ch.spec.name, ch.type_name, ch.type_hash, (qos_dict(ch.spec.qos),), ch.count)
                  for ch in self._channels.values()]  # fmt: skip
        return rosbag2_metadata(topics, self.mcap_path.name, self._start_ns, self._end_ns, self._custom_data,
                                compression_name(self._compression))  # fmt: skip

    def close(self) -> None:
        """Write the rosbag2 metadata record, the summary and the footer, then ``metadata.yaml``.
        Idempotent."""
        self._stop.set()
        if self._flusher.is_alive() and threading.current_thread() is not self._flusher:
            self._flusher.join(timeout=5.0)
        with self._lock:
            if self._closed:
                return
            self._closed = True
            metadata = self.rosbag2_metadata()
            try:
                self._writer.add_metadata(ROSBAG2_RECORD, {SERIALIZED_METADATA: dump_yaml(metadata)})
                self._writer.finish()
            finally:
                self._stream.flush()
                os.fsync(self._stream.fileno())
                self._stream.close()
            write_metadata(self.path, metadata)

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
