"""``mlg bag recover``: rewrite a bag cut short (a recording killed before it was closed) into a
complete one, with its summary (Statistics record included), footer and ``metadata.yaml``.

Every record up to the last complete one is copied in file order (header, schemas, channels,
metadata records, every message of every complete chunk, attachments) into a new MCAP file next
to the old one; the new file is checked with mcap's indexed reader and then replaces the old one
(``os.replace``: at every moment one of the two is in place). A ``rosbag2`` metadata record with
the bag metadata of what was recovered, and an ``mlg_recover`` record saying what was done, are
added. A bag that is already complete is not rewritten; its ``metadata.yaml`` is written if
missing. Imports no rclpy.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from datetime import datetime, timezone

from mcap.writer import CompressionType, Writer

from mlg_ros.bags.contents import BagContents, compression_name, scan_bag
from mlg_ros.bags.layout import (
    METADATA_FILE, ROSBAG2_RECORD, SERIALIZED_METADATA, BagFiles, BagPathError, dump_yaml, resolve_bag,
    rosbag2_metadata, write_metadata,
)  # fmt: skip

RECOVER_RECORD = "mlg_recover"


@dataclass(frozen=True)
class RecoverResult:
    bag: BagFiles
    rewritten: bool  # the MCAP file was cut short and has been replaced by a complete one
    metadata_written: bool  # metadata.yaml was (re)written
    problem: str  # why the original file ended early ('' when it was complete)
    messages: int  # messages in the bag now
    original_bytes: int
    bytes: int  # size of the MCAP file now

    @property
    def summary(self) -> str:
        if self.rewritten:
            return (f"recovered {self.messages} message(s) of {self.bag.mcap} ({self.original_bytes} -> {self.bytes} "
                    f"bytes), wrote {self.bag.metadata_yaml}\n  the original: {self.problem}")  # fmt: skip
        if self.metadata_written:
            return f"{self.bag.mcap} was complete ({self.messages} message(s)); wrote {self.bag.metadata_yaml}"
        return f"{self.bag.mcap} is complete ({self.messages} message(s)) and has its {METADATA_FILE}: nothing to do"


def _check_run_directory(bag: BagFiles) -> None:
    others = sorted(f.name for f in bag.directory.glob("*.mcap") if f != bag.mcap)
    if others:
        raise BagPathError(f"bag: {bag.mcap} shares its directory with {', '.join(others)}; a bag is a directory "
                           f"holding one .mcap file (move it into a directory of its own)")  # fmt: skip


def _metadata_of(contents: BagContents, file_name: str, compression: str) -> dict:
    return rosbag2_metadata(contents.topics(), file_name, contents.start_ns, contents.end_ns, contents.custom_data,
                            compression)  # fmt: skip


class _Copier:
    """Writes every record the scan sees into ``writer``, with the new schema / channel ids."""

    def __init__(self, writer: Writer):
        self.writer = writer
        self.schema_ids: dict = {}
        self.channel_ids: dict = {}
        self.started = False

    def __call__(self, record, contents: BagContents) -> None:
        from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema

        w = self.writer
        if isinstance(record, Header) and not self.started:
            w.start(profile=record.profile, library=record.library)
            self.started = True
        elif not self.started:
            return
        elif isinstance(record, Schema) and record.id not in self.schema_ids:
            self.schema_ids[record.id] = w.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel) and record.id not in self.channel_ids:
            self.channel_ids[record.id] = w.register_channel(record.topic, record.message_encoding,
                                                             self.schema_ids.get(record.schema_id, 0),
                                                             dict(record.metadata))  # fmt: skip
        elif isinstance(record, Message) and record.channel_id in self.channel_ids:
            w.add_message(self.channel_ids[record.channel_id], log_time=record.log_time, data=record.data,
                          publish_time=record.publish_time, sequence=record.sequence)  # fmt: skip
        elif isinstance(record, Metadata):
            if not (record.name == ROSBAG2_RECORD and SERIALIZED_METADATA in record.metadata):  # rewritten at the end
                w.add_metadata(record.name, dict(record.metadata))
        elif isinstance(record, Attachment):
            w.add_attachment(record.create_time, record.log_time, record.name, record.media_type, record.data)


def recover_bag(path, *, compression: CompressionType = CompressionType.ZSTD,
                chunk_size: int = 1 << 20) -> RecoverResult:  # fmt: skip
    """Make the bag at ``path`` (run directory or MCAP file) complete. Raises BagPathError when
    the path names no bag, the file is not in a directory of its own or holds no MCAP header."""
    bag = resolve_bag(path)
    _check_run_directory(bag)
    original_bytes = bag.mcap.stat().st_size
    if _is_complete(bag.mcap):
        contents = scan_bag(bag.mcap)
        written = not bag.metadata_yaml.is_file()
        if written:
            write_metadata(bag.directory, _metadata_of(contents, bag.mcap.name, _compression_of(bag.mcap)))
        return RecoverResult(bag, False, written, "", contents.message_count, original_bytes, original_bytes)
    tmp = bag.directory / f".{bag.mcap.name}.recover.tmp"
    try:
        with open(tmp, "wb") as out:
            copier = _Copier(Writer(out, chunk_size=chunk_size, compression=compression))
            contents = scan_bag(bag.mcap, copier)
            if not copier.started:
                raise BagPathError(f"bag: {bag.mcap} holds no MCAP header, nothing to recover ({contents.problem})")
            metadata = _metadata_of(contents, bag.mcap.name, compression_name(compression))
            w = copier.writer
            w.add_metadata(RECOVER_RECORD, {"recovered_utc": datetime.now(timezone.utc).isoformat(),
                                            "original_bytes": str(original_bytes),
                                            "original_problem": contents.problem,
                                            "messages": str(contents.message_count)})  # fmt: skip
            w.add_metadata(ROSBAG2_RECORD, {SERIALIZED_METADATA: dump_yaml(metadata)})
            w.finish()
            out.flush()
            os.fsync(out.fileno())
        check = _message_count(tmp)
        if check != contents.message_count:
            raise RuntimeError(f"the rewritten {bag.mcap} holds {check} messages, not {contents.message_count}")
        os.replace(tmp, bag.mcap)
    finally:
        tmp.unlink(missing_ok=True)
    write_metadata(bag.directory, metadata)
    return RecoverResult(bag, True, True, contents.problem, contents.message_count, original_bytes,
                         bag.mcap.stat().st_size)  # fmt: skip


def _is_complete(mcap_path) -> bool:
    """The file ends in a valid footer and summary (mcap's indexed reader reads them)."""
    from mcap.reader import make_reader

    try:
        with open(mcap_path, "rb") as fh:
            return make_reader(fh).get_summary() is not None
    except Exception:  # noqa: BLE001 - any malformed tail means: not complete
        return False


def _message_count(mcap_path) -> int:
    """Messages in a complete file, from its Statistics record (mcap's indexed reader)."""
    from mcap.reader import make_reader

    with open(mcap_path, "rb") as fh:
        return make_reader(fh).get_summary().statistics.message_count


def _compression_of(mcap_path) -> str:
    """The chunk compression of a complete file ('' when its chunks are not compressed)."""
    from mcap.reader import make_reader

    with open(mcap_path, "rb") as fh:
        kinds = {c.compression for c in make_reader(fh).get_summary().chunk_indexes}
    return kinds.pop() if len(kinds) == 1 else ",".join(sorted(kinds))
