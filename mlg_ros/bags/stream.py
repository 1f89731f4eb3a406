"""Every record of an MCAP file in file order, in one pass and never seeking, up to the last
complete one: what the reader, ``mlg bag info`` and ``mlg bag recover`` see of a file that may be
cut short (a recording killed before its summary and footer, maybe inside a chunk).

Uses ``mcap.stream_reader.StreamReader`` (the reader under ``mcap.reader.NonSeekingReader``),
which yields the messages of a chunk once the whole chunk is read: no index or summary is needed.
"""

from __future__ import annotations

import os


class RecordStream:
    """Iterate over the records of the open binary file ``fh``; afterwards ``complete`` says
    whether the footer was read and ``problem`` why the records ended early ('' when complete)."""

    def __init__(self, fh):
        self._fh = fh
        self.complete = False
        self.problem = ""

    def __iter__(self):
        from mcap.exceptions import EndOfFile, InvalidMagic
        from mcap.records import Footer
        from mcap.stream_reader import StreamReader

        try:
            for record in StreamReader(self._fh, skip_magic=False).records:
                if isinstance(record, Footer):
                    self.complete = True
                yield record
        except Exception as exc:  # noqa: BLE001 - a cut file ends in McapError, struct.error, zstd errors, ...
            size = os.fstat(self._fh.fileno()).st_size
            if isinstance(exc, InvalidMagic):
                self.problem = f"not an MCAP file ({exc})"
            elif isinstance(exc, EndOfFile):
                self.problem = (f"the {size}-byte file ends without its summary and footer (the recording did not "
                                "finish); read up to its last complete record")  # fmt: skip
            else:
                why = f"{type(exc).__name__}{f': {exc}' if str(exc) else ''}"
                self.problem = f"reading stopped {size - self._fh.tell()} bytes before the end of the {size}-byte file ({why})"  # fmt: skip
        if self.complete:
            self.problem = ""
        elif not self.problem:
            self.problem = "the file has no footer (the recording did not finish)"
