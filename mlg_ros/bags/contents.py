"""What an MCAP file holds, counted in one pass: header, schemas, channels, metadata records,
message counts per channel and the log-time range (``scan_bag``). Tolerates a file cut short
(:class:`mlg_ros.bags.stream.RecordStream`). Used by ``mlg bag info`` and ``mlg bag recover``;
imports no rclpy."""

from __future__ import annotations

from dataclasses import dataclass, field

import yaml

from mlg_ros.bags.layout import CUSTOM_DATA_RECORD, ROSBAG2_RECORD, SERIALIZED_METADATA, TopicRecord
from mlg_ros.bags.stream import RecordStream


@dataclass
class BagContents:
    """The records seen so far (first occurrence of each schema / channel id, in file order)."""

    profile: str = ""
    library: str = ""
    has_header: bool = False
    schemas: dict = field(default_factory=dict)  # id -> mcap.records.Schema
    channels: dict = field(default_factory=dict)  # id -> mcap.records.Channel
    metadata: list = field(default_factory=list)  # mcap.records.Metadata, in file order
    counts: dict = field(default_factory=dict)  # channel id -> messages
    start_ns: int | None = None  # smallest message log time
    end_ns: int | None = None  # largest message log time
    complete: bool = False  # the footer was read
    problem: str = ""  # why the records ended early ('' when complete)

    def add(self, record) -> None:
        from mcap.records import Channel, Header, Message, Metadata, Schema

        if isinstance(record, Message):
            t = record.log_time
            self.counts[record.channel_id] = self.counts.get(record.channel_id, 0) + 1
            self.start_ns = t if self.start_ns is None else min(self.start_ns, t)
            self.end_ns = t if self.end_ns is None else max(self.end_ns, t)
        elif isinstance(record, Header):
            self.profile, self.library, self.has_header = record.profile, record.library, True
        elif isinstance(record, Schema):
            self.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            self.channels.setdefault(record.id, record)
        elif isinstance(record, Metadata):
            self.metadata.append(record)

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def record(self, name: str, key: str | None = None) -> dict | None:
        """The last metadata record called ``name`` (with ``key`` among its keys, if given)."""
        for m in reversed(self.metadata):
            if m.name == name and (key is None or key in m.metadata):
                return dict(m.metadata)
        return None

    @property
    def custom_data(self) -> dict:
        """rosbag2's custom data: the record written at open, else the closed bag's metadata."""
        found = self.record(CUSTOM_DATA_RECORD)
        if found is not None:
            return found
        serialized = self.record(ROSBAG2_RECORD, SERIALIZED_METADATA)
        if serialized is not None:
            data = (yaml.safe_load(serialized[SERIALIZED_METADATA]) or {}).get("custom_data") or {}
            return {str(k): str(v) for k, v in data.items() if k != "mcap_chunk_compression"}
        return {}

    def topics(self) -> list[TopicRecord]:
        """Every channel as the bag metadata lists it, in channel order."""
        out = []
        for cid, ch in self.channels.items():
            schema = self.schemas.get(ch.schema_id)
            try:
                qos = yaml.safe_load(ch.metadata.get("offered_qos_profiles", "")) or []
            except yaml.YAMLError:  # a channel from another writer: its QoS are not listed
                qos = []
            out.append(TopicRecord(ch.topic, schema.name if schema else "", ch.metadata.get("topic_type_hash", ""),
                                   tuple(qos), self.counts.get(cid, 0)))  # fmt: skip
        return out


def compression_name(compression) -> str:
    """The chunk compression of an ``mcap.writer.CompressionType`` as MCAP names it ('' for none)."""
    return "" if compression.name == "NONE" else compression.name.lower()


def scan_bag(mcap_path, on_record=None) -> BagContents:
    """Read ``mcap_path`` in one pass; ``on_record(record, contents)`` is called for each record
    after it was counted."""
    contents = BagContents()
    with open(mcap_path, "rb") as fh:
        stream = RecordStream(fh)
        for record in stream:
            contents.add(record)
            if on_record is not None:
                on_record(record, contents)
    contents.complete, contents.problem = stream.complete, stream.problem
    return contents
