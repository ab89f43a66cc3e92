"""One MCAP file of a ROS 2 bag, walked and validated record by record (see :mod:`.reader`).

Records are decoded by the ``mcap`` package's record classes over bounded buffers; this module
frames them, bounds every read and decompression by the file, and collects what it could not
use as :class:`BagProblem`.
"""

from __future__ import annotations

import io
import mmap
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from operator import itemgetter
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema, Statistics

from gt_fdi.bag.errors import BagReadError
from gt_fdi.bag.qos import parse_qos_yaml

__all__ = ["MAX_CHUNK_BYTES", "BagProblem", "McapFile", "TopicInfo"]

MAGIC = b"\x89MCAP0\r\n"
#: Largest uncompressed chunk accepted (rosbag2 and this project write about 1 MiB).
MAX_CHUNK_BYTES = 1 << 30
_SCHEMA_ENCODINGS = ("ros2msg", "ros2idl")
_HEAD = struct.Struct("<BQ")
_FOOTER_LEN = 9 + 20
_PARSED = {Opcode.HEADER: Header, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel,
           Opcode.CHUNK: Chunk, Opcode.STATISTICS: Statistics, Opcode.METADATA: Metadata,
           Opcode.FOOTER: Footer}


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic (one MCAP channel, or the same topic across the files of a bag)."""

    name: str
    type_name: str
    definition: str
    definition_encoding: str
    message_count: int
    qos_profiles_yaml: str
    type_description_hash: str = ""
    serialization_format: str = "cdr"

    @property
    def qos_profiles(self) -> list[dict[str, Any]]:
        """Offered QoS profiles parsed from :attr:`qos_profiles_yaml` (``[]`` if unreadable)."""
        try:
            return parse_qos_yaml(self.qos_profiles_yaml)
        except ValueError:
            return []


@dataclass(frozen=True)
class BagProblem:
    """Something the reader could not use: where it is and why."""

    file: Path
    offset: int | None
    reason: str
    topic: str | None = None

    def __str__(self) -> str:
        where = f" at byte {self.offset}" if self.offset is not None else ""
        what = f" (topic {self.topic!r})" if self.topic else ""
        return f"{self.file}{where}{what}: {self.reason}"


class _Malformed(ValueError):
    """A record's content does not decode (reason only; the caller adds file and offset)."""


class _Exact(io.BytesIO):
    """Record content that refuses reads past its end (the library would return less)."""

    def __init__(self, content: bytes | memoryview) -> None:
        super().__init__(content)
        self.size = len(content)

    def read(self, n: int | None = -1) -> bytes:
        left = self.size - self.tell()
        if n is not None and n > left:
            raise _Malformed(f"content ends early (a field needs {n} bytes, {left} left)")
        return super().read(n)


def _decode(op: int, content: bytes | memoryview) -> Any:
    """The mcap record object for ``content`` (only the record types this reader uses)."""
    stream = ReadDataStream(_Exact(content))
    try:
        if op == Opcode.MESSAGE:
            if len(content) < 22:
                raise _Malformed("message record shorter than its fixed fields")
            return Message.read(stream, len(content))
        record = _PARSED[op].read(stream)
    except UnicodeDecodeError as err:
        raise _Malformed(f"string is not UTF-8: {err.reason}") from None
    if op == Opcode.CHUNK and stream.count != len(content):
        raise _Malformed("chunk data length does not match the record length")
    return record


def _decompress(chunk: Chunk) -> bytes:
    size, codec, data = chunk.uncompressed_size, chunk.compression, chunk.data
    if size > MAX_CHUNK_BYTES:
        raise _Malformed(f"chunk declares {size} uncompressed bytes (limit {MAX_CHUNK_BYTES})")
    try:
        if codec == "":
            raw = data
        elif codec == "zstd":
            import zstandard

            framed = zstandard.frame_content_size(data)
            if framed > size:
                raise _Malformed(f"zstd frame holds {framed} bytes, chunk header says {size}")
            if framed < 0:  # size not in the frame: decompress incrementally
                raw = zstandard.ZstdDecompressor().decompressobj().decompress(data)
            else:
                raw = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif codec == "lz4":
            import lz4.frame

            framed = lz4.frame.get_frame_info(data).get("content_size") or 0
            if framed > size:
                raise _Malformed(f"lz4 frame holds {framed} bytes, chunk header says {size}")
            raw = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
        else:
            raise _Malformed(f"unsupported chunk compression {codec!r}")
    except ImportError as err:
        raise _Malformed(f"cannot decompress {codec!r} chunk: {err}") from None
    except _Malformed:
        raise
    except Exception as err:  # noqa: BLE001 - any codec error means a corrupt chunk
        raise _Malformed(f"chunk cannot be decompressed ({codec}): {err}") from None
    if len(raw) != size:
        raise _Malformed(f"chunk decompresses to {len(raw)} bytes, header says {size}")
    if chunk.uncompressed_crc and zlib.crc32(raw) != chunk.uncompressed_crc:
        raise _Malformed(f"chunk CRC mismatch (stored 0x{chunk.uncompressed_crc:08x}, data "
                         f"0x{zlib.crc32(raw):08x}): the chunk is corrupt")
    return raw


def _name(op: int) -> str:
    try:
        return Opcode(op).name.title().replace("_", "")
    except ValueError:
        return f"opcode 0x{op:02x}"


def _frames(buf: Any, pos: int, limit: int) -> Iterator[tuple[int, int, int, int]]:
    """(offset, opcode, content start, content end) of each record in ``buf[pos:limit]``;
    raises :class:`_Malformed` (with the offset in ``args[1]``) where framing breaks."""
    while pos < limit:
        if limit - pos < 9:
            raise _Malformed(f"{limit - pos} trailing bytes cannot hold a record header", pos)
        op, length = _HEAD.unpack_from(buf, pos)
        if op == 0:
            raise _Malformed("invalid record opcode 0x00: the data is corrupt here; nothing "
                             "after this offset can be read", pos)
        stop = pos + 9 + length
        if stop > limit:
            raise _Malformed(f"{_name(op)} record of {length} bytes runs past the end "
                             f"({limit})", pos)
        yield pos, op, pos + 9, stop
        pos = stop


@dataclass
class _Chunk:
    order: int
    offset: int
    start: int
    end: int
    messages: int
    length: int  #: bytes of the record's content (after its opcode and length)


@dataclass
class _Scan:
    profile: str | None = None
    library: str | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    defined_at: dict[tuple[int, int], int] = field(default_factory=dict)
    chunks: list[_Chunk] = field(default_factory=list)
    loose: list[Message] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages
    stats_count: int | None = None
    chunk_index_count: int = 0
    rosbag2_metadata: str | None = None


class McapFile:
    """One validated MCAP file."""

    def __init__(self, path: Path, allow_partial: bool) -> None:
        self.path = path
        self.problems: list[BagProblem] = []
        self.bad_channels: set[int] = set()
        self._fh = None
        self._buf: mmap.mmap | bytes = b""
        try:
            self._fh = open(path, "rb")  # noqa: SIM115 - kept open for the mmap
            if os.fstat(self._fh.fileno()).st_size == 0:
                raise BagReadError(f"{path}: not an MCAP file: the file is empty")
            self._buf = mmap.mmap(self._fh.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as err:
            self.close()
            raise BagReadError(f"{path}: cannot open: {err.strerror or err}") from err
        except BagReadError:
            self.close()
            raise
        if self._buf[:8] != MAGIC:
            head = bytes(self._buf[:8])
            self.close()
            raise BagReadError(
                f"{path}: not an MCAP file (first bytes {head!r}, expected the MCAP magic)")
        self.scan = _Scan()
        self._walk()
        self._check_channels()
        if self.problems and not allow_partial:
            more = len(self.problems) - 1
            hint = f" (+{more} more problem(s))" if more else ""
            readable = sum(n for cid, n in self.scan.counts.items()
                           if cid not in self.bad_channels)
            first = self.problems[0]
            self.close()
            raise BagReadError(f"{first}{hint}; {readable} intact message(s) are readable "
                               "with allow_partial=True")

    # -------------------------------------------------------------- scanning

    def _problem(self, offset: int | None, reason: str, topic: str | None = None) -> None:
        self.problems.append(BagProblem(self.path, offset, reason, topic))

    def _walk(self) -> None:
        scan, size = self.scan, len(self._buf)
        footer = self._footer()
        if footer is None:
            self._records(8, size, data=True)
            self._problem(size, "file ends without a footer: it is truncated (the writer was "
                                "killed or is still recording)")
            return
        footer_at, summary_start = footer
        self._records(8, summary_start or footer_at, data=True)
        if summary_start:
            self._records(summary_start, footer_at, data=False)
        if self.problems:
            return  # counts below would only echo the damage already reported
        held = sum(scan.counts.values())
        if scan.stats_count is not None and scan.stats_count != held:
            self._problem(summary_start, f"summary statistics list {scan.stats_count} "
                                         f"messages but the file holds {held}")
        if scan.chunk_index_count and scan.chunk_index_count != len(scan.chunks):
            self._problem(summary_start, f"summary indexes {scan.chunk_index_count} chunks "
                                         f"but the file holds {len(scan.chunks)}")

    def _footer(self) -> tuple[int, int] | None:
        """(footer offset, summary start) of a valid footer, else None."""
        buf = self._buf
        at = len(buf) - 8 - _FOOTER_LEN
        if at < 8 or buf[-8:] != MAGIC or buf[at] != Opcode.FOOTER:
            return None
        if _HEAD.unpack_from(buf, at)[1] != 20:
            return None
        footer = _decode(Opcode.FOOTER, buf[at + 9 : at + _FOOTER_LEN])
        start = footer.summary_start
        if start and not 8 <= start <= at:
            self._problem(at, f"footer points to a summary at byte {start}, outside the file")
            return at, 0
        if footer.summary_crc:
            actual = zlib.crc32(buf[start or at : at + 9 + 16])
            if actual != footer.summary_crc:
                self._problem(start or at, f"summary CRC mismatch (stored "
                                           f"0x{footer.summary_crc:08x}, data 0x{actual:08x}): "
                                           "the summary is corrupt")
                return at, 0  # do not trust the summary; the data section is still scanned
        return at, start

    def _records(self, pos: int, limit: int, data: bool) -> None:
        """Walk the records in ``[pos, limit)``; ``data``: the data section (vs summary)."""
        scan = self.scan
        frames = _frames(self._buf, pos, limit)
        while True:
            try:
                at, op, body, stop = next(frames)
            except StopIteration:
                return
            except _Malformed as err:
                end = "file" if limit == len(self._buf) else "section"
                self._problem(err.args[1], f"{err.args[0]}: the {end} is truncated or corrupt")
                return
            try:
                if op == Opcode.CHUNK and data:
                    self._chunk(at, _decode(op, self._buf[body:stop]), stop - body)
                elif op == Opcode.MESSAGE and data:
                    msg = _decode(op, self._buf[body:stop])
                    scan.loose.append(msg)
                    scan.counts[msg.channel_id] = scan.counts.get(msg.channel_id, 0) + 1
                elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
                    self._definition(at, _decode(op, self._buf[body:stop]))
                elif op == Opcode.HEADER:
                    if at != 8:
                        raise _Malformed("a second Header record")
                    header = _decode(op, self._buf[body:stop])
                    scan.profile, scan.library = header.profile, header.library
                elif op == Opcode.FOOTER:
                    raise _Malformed("footer before the end of the file")
                elif op == Opcode.STATISTICS and not data:
                    scan.stats_count = _decode(op, self._buf[body:stop]).message_count
                elif op == Opcode.CHUNK_INDEX and not data:
                    scan.chunk_index_count += 1
                elif op == Opcode.METADATA:
                    meta = _decode(op, self._buf[body:stop])
                    if meta.name == "rosbag2":
                        scan.rosbag2_metadata = meta.metadata.get("serialized_metadata")
            except _Malformed as err:
                self._problem(at, f"malformed {_name(op)} record: {err.args[0]}")

    def _definition(self, at: int, new: Schema | Channel) -> None:
        table: dict[int, Any] = (self.scan.schemas if isinstance(new, Schema)
                                 else self.scan.channels)
        kind = type(new).__name__.lower()
        old = table.get(new.id)
        if old is None:
            table[new.id] = new
            self.scan.defined_at[(isinstance(new, Schema), new.id)] = at
        elif old != new:
            first = self.scan.defined_at[(isinstance(new, Schema), new.id)]
            raise _Malformed(f"{kind} id {new.id} redefined with different content (first "
                             f"defined at byte {first})")

    def _chunk(self, at: int, chunk: Chunk, length: int) -> None:
        counts: dict[int, int] = {}
        for msg in self._chunk_records(chunk, at):
            counts[msg.channel_id] = counts.get(msg.channel_id, 0) + 1
        for cid, k in counts.items():
            self.scan.counts[cid] = self.scan.counts.get(cid, 0) + k
        self.scan.chunks.append(_Chunk(len(self.scan.chunks), at, chunk.message_start_time,
                                       chunk.message_end_time, sum(counts.values()), length))

    def _chunk_records(self, chunk: Chunk, at: int | None) -> list[Message]:
        """The messages of a chunk; on the first pass (``at`` given) also its definitions."""
        raw = _decompress(chunk)
        out = []
        try:
            for _, op, body, stop in _frames(raw, 0, len(raw)):
                if op == Opcode.MESSAGE:
                    out.append(_decode(op, raw[body:stop]))
                elif at is not None and op in (Opcode.SCHEMA, Opcode.CHANNEL):
                    self._definition(at, _decode(op, raw[body:stop]))
        except _Malformed as err:
            where = f" at chunk offset +{err.args[1]}" if len(err.args) > 1 else ""
            raise _Malformed(f"{err.args[0]}{where}") from None
        return out

    def _check_channels(self) -> None:
        scan = self.scan
        for cid, count in sorted(scan.counts.items()):
            if cid not in scan.channels:
                self.bad_channels.add(cid)
                self._problem(None, f"{count} message(s) on channel id {cid}, which is never "
                                    "defined")
        for ch in scan.channels.values():
            schema = scan.schemas.get(ch.schema_id)
            reason = None
            if ch.schema_id == 0:
                reason = "channel has no schema, so its ROS type is unknown"
            elif schema is None:
                reason = f"channel refers to schema id {ch.schema_id}, which is not in the file"
            elif schema.encoding not in _SCHEMA_ENCODINGS:
                reason = (f"schema {schema.name!r} has encoding {schema.encoding!r}, expected "
                          "'ros2msg' or 'ros2idl'")
            elif ch.message_encoding != "cdr":
                reason = f"message encoding is {ch.message_encoding!r}, expected 'cdr'"
            if reason:
                self.bad_channels.add(ch.id)
                self._problem(scan.defined_at.get((False, ch.id)), reason, ch.topic)

    # -------------------------------------------------------------- access

    def topics(self) -> list[TopicInfo]:
        out = []
        for ch in self.scan.channels.values():
            if ch.id in self.bad_channels:
                continue
            schema = self.scan.schemas[ch.schema_id]
            out.append(TopicInfo(
                name=ch.topic, type_name=schema.name,
                definition=schema.data.decode("utf-8", errors="replace"),
                definition_encoding=schema.encoding,
                message_count=self.scan.counts.get(ch.id, 0),
                qos_profiles_yaml=ch.metadata.get("offered_qos_profiles", ""),
                type_description_hash=ch.metadata.get("topic_type_hash", ""),
                serialization_format=ch.message_encoding,
            ))
        return out

    def channel_ids(self, topics: set[str] | None) -> set[int]:
        return {cid for cid, ch in self.scan.channels.items()
                if cid not in self.bad_channels and (topics is None or ch.topic in topics)}

    def records(self, cids: set[int], start: int, end: int) -> Iterator[Message]:
        """Messages in log-time order, file order on ties; chunks that overlap in time are
        decoded together, one such cluster at a time."""
        items: list[tuple[int, int, _Chunk | None]] = [
            (c.start, c.end, c) for c in self.scan.chunks if c.end >= start and c.start < end]
        if self.scan.loose:
            times = [m.log_time for m in self.scan.loose]
            items.append((min(times), max(times), None))
        items.sort(key=itemgetter(0))
        groups: list[list[_Chunk | None]] = []
        hi = -1
        for lo, top, c in items:
            if groups and lo <= hi:
                groups[-1].append(c)
            else:
                groups.append([c])
            hi = max(hi, top)
        for group in groups:
            group.sort(key=lambda c: -1 if c is None else c.order)
            recs = [m for c in group for m in (self.scan.loose if c is None else self._read(c))
                    if m.channel_id in cids and start <= m.log_time < end]
            recs.sort(key=lambda m: m.log_time)  # stable: file order kept on equal times
            yield from recs

    def _read(self, c: _Chunk) -> list[Message]:
        """The messages of chunk ``c``, read again from the file as it is now. Not through the
        mapping of the scan: reading a mapped page past the end of a file cut short since it
        was opened ends the process (SIGBUS); read here, it is a :class:`BagReadError`."""
        self._fh.seek(c.offset + 9)
        content = self._fh.read(c.length)
        changed = f"{self.path}: the file changed after it was opened"
        if len(content) != c.length:
            raise BagReadError(f"{changed}: the chunk at offset {c.offset} ends after "
                               f"{len(content)} of its {c.length} bytes (cut short)")
        try:
            return self._chunk_records(_decode(Opcode.CHUNK, content), None)
        except _Malformed as err:
            raise BagReadError(f"{changed}: the chunk at offset {c.offset}: {err.args[0]}") \
                from None

    def close(self) -> None:
        if isinstance(self._buf, mmap.mmap):
            self._buf.close()
        self._buf = b""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
