"""The bag of one run as rosbag2 lays it out: a directory with the MCAP file and ``metadata.yaml``.

::

    <bag_directory>/<run_id>/            the bag (what ``bag_path`` names, what readers open)
        <run_id>.mcap                    the messages (profile ros2, cdr, ros2msg schemas)
        metadata.yaml                    rosbag2's bag metadata (version 9), written at close

``metadata.yaml`` holds ``rosbag2_bagfile_information``: the message count, start and duration,
every topic with its type, QoS profiles, type hash and message count, the file list and the custom
data; the MCAP file holds the same mapping (without the top key) in its ``rosbag2`` metadata
record, as rosbag2's MCAP plugin writes it. Both are written with PyYAML. rosbag2 numbers the
files of a split bag ``<name>_0.mcap``, ``<name>_1.mcap``; a run here is never split and its one
file is named after the run.

Imports neither rclpy nor mcap: the reader, the recorder and ``mlg bag`` share it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import yaml

METADATA_FILE = "metadata.yaml"
METADATA_KEY = "rosbag2_bagfile_information"
ROSBAG2_METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
# MCAP metadata records: rosbag2's (ROS_DISTRO at open, serialized_metadata at close) and the
# custom data, written at open so that a recording cut short still has it.
ROSBAG2_RECORD = "rosbag2"
SERIALIZED_METADATA = "serialized_metadata"
CUSTOM_DATA_RECORD = "rosbag2_custom_data"


class BagPathError(OSError):
    """A path that names no bag: missing, or a directory without exactly one MCAP file."""


@dataclass(frozen=True)
class BagFiles:
    """Where a bag's files are: its run directory and its MCAP file."""

    directory: Path
    mcap: Path

    @property
    def metadata_yaml(self) -> Path:
        return self.directory / METADATA_FILE


def run_files(directory) -> BagFiles:
    """The files of a run directory the recorder writes: ``<directory>/<directory name>.mcap``."""
    directory = Path(directory)
    return BagFiles(directory, directory / f"{directory.name}.mcap")


def resolve_bag(path) -> BagFiles:
    """The bag named by ``path``: a run directory (its ``metadata.yaml`` names the file; without
    one, the directory's only ``.mcap``) or an MCAP file (its directory is the one it is in).
    Raises BagPathError when the path names no bag."""
    p = Path(path)
    if p.is_file():
        return BagFiles(p.parent, p)
    if not p.is_dir():
        raise BagPathError(f"bag: no such file or directory: {p}")
    if (p / METADATA_FILE).is_file():
        names = read_metadata(p).get("relative_file_paths") or []
        if len(names) != 1:
            raise BagPathError(f"bag: {p / METADATA_FILE} lists {len(names)} files in relative_file_paths; "
                               "mlg reads bags of exactly one file")  # fmt: skip
        mcap = p / Path(names[0]).name
        if not mcap.is_file():
            raise BagPathError(f"bag: {p / METADATA_FILE} names {names[0]!r}, which is not in {p}")
        return BagFiles(p, mcap)
    found = sorted(f for f in p.glob("*.mcap") if f.is_file())
    if len(found) != 1:
        listed = ", ".join(f.name for f in found) or "none"
        raise BagPathError(f"bag: {p} is a directory without {METADATA_FILE} and must hold exactly one .mcap "
                           f"file (found: {listed})")  # fmt: skip
    return BagFiles(p, found[0])


@dataclass(frozen=True)
class TopicRecord:
    """One topic as the bag metadata lists it."""

    name: str
    type: str  # pkg/msg/Type
    type_hash: str  # RIHS01_...
    qos_profiles: tuple  # of dicts, rosbag2's (version 9) QoS profile mapping
    message_count: int


def rosbag2_metadata(topics: list[TopicRecord], file_name: str, start_ns: int | None, end_ns: int | None,
                     custom_data: dict[str, str], chunk_compression: str) -> dict:  # fmt: skip
    """The bag metadata (rosbag2 version 9, the mapping under ``rosbag2_bagfile_information``)
    of one file whose messages have log times in [start_ns, end_ns] (None: no message)."""
    start = int(start_ns or 0)
    duration = int(end_ns - start_ns) if start_ns is not None and end_ns is not None else 0
    count = int(sum(t.message_count for t in topics))
    return {
        "version": ROSBAG2_METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": [dict(q) for q in t.qos_profiles],
                    "type_description_hash": t.type_hash,
                },
                "message_count": int(t.message_count),
            }
            for t in topics
        ],
        # chunk compression is inside the MCAP file (as rosbag2's storage config does it);
        # rosbag2's own compression modes (file, message) are not used
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": dict(custom_data, mcap_chunk_compression=chunk_compression or "none"),
        "ros_distro": ROS_DISTRO,
    }


def dump_yaml(data) -> str:
    """Block-style YAML in the order given (PyYAML)."""
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False, allow_unicode=True)


def write_metadata(directory, metadata: dict) -> Path:
    """Write ``<directory>/metadata.yaml`` (replacing it atomically, flushed to disk)."""
    target = Path(directory) / METADATA_FILE
    tmp = target.with_name(f".{METADATA_FILE}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(dump_yaml({METADATA_KEY: metadata}))
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, target)
    return target


def read_metadata(directory) -> dict:
    """The mapping under ``rosbag2_bagfile_information`` of ``<directory>/metadata.yaml``.
    Raises BagPathError when the file is not rosbag2 metadata."""
    path = Path(directory) / METADATA_FILE
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise BagPathError(f"bag: {path} is not YAML: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get(METADATA_KEY), dict):
        raise BagPathError(f"bag: {path} has no '{METADATA_KEY}' mapping")
    return data[METADATA_KEY]
