"""Minimal MCAP record encoding/decoding (spec v0), shared by the writer and the reader.

Only what ROS 2 bags need; written against the MCAP specification so that the writer and
the reader can be cross-checked against the independent ``mcap`` package in the tests.
"""

from __future__ import annotations

import struct
from collections.abc import Mapping

MAGIC = b"\x89MCAP0\r\n"

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_ATTACHMENT = 0x09
OP_ATTACHMENT_INDEX = 0x0A
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

OP_NAMES = {
    OP_HEADER: "Header", OP_FOOTER: "Footer", OP_SCHEMA: "Schema", OP_CHANNEL: "Channel",
    OP_MESSAGE: "Message", OP_CHUNK: "Chunk", OP_MESSAGE_INDEX: "MessageIndex",
    OP_CHUNK_INDEX: "ChunkIndex", OP_ATTACHMENT: "Attachment",
    OP_ATTACHMENT_INDEX: "AttachmentIndex", OP_STATISTICS: "Statistics",
    OP_METADATA: "Metadata", OP_METADATA_INDEX: "MetadataIndex",
    OP_SUMMARY_OFFSET: "SummaryOffset", OP_DATA_END: "DataEnd",
}

REC_HEAD = struct.Struct("<BQ")  # opcode, content length
MSG_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel id, sequence, log, publish time
MSG_FIELDS = struct.Struct("<HIQQ")
CHUNK_FIXED = struct.Struct("<QQQI")  # start, end, uncompressed size, uncompressed crc
FOOTER_LEN = 9 + 8 + 8 + 4  # the footer record
U16, U32, U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


class FormatError(ValueError):
    """Malformed record content (reason only; callers add file and offset)."""


def record(opcode: int, content: bytes) -> bytes:
    """One framed record."""
    return REC_HEAD.pack(opcode, len(content)) + content


def s(text: str) -> bytes:
    """MCAP string: u32 length + UTF-8 bytes."""
    raw = text.encode("utf-8")
    return U32.pack(len(raw)) + raw


def b(data: bytes) -> bytes:
    """MCAP u32-prefixed byte array."""
    return U32.pack(len(data)) + data


def str_map(entries: Mapping[str, str]) -> bytes:
    """MCAP Map<string, string>."""
    body = b"".join(s(k) + s(v) for k, v in entries.items())
    return U32.pack(len(body)) + body


def header(profile: str, library: str) -> bytes:
    return record(OP_HEADER, s(profile) + s(library))


def schema(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return record(OP_SCHEMA, U16.pack(schema_id) + s(name) + s(encoding) + b(data))


def channel(
    channel_id: int, schema_id: int, topic: str, encoding: str, metadata: Mapping[str, str]
) -> bytes:
    return record(
        OP_CHANNEL,
        U16.pack(channel_id) + U16.pack(schema_id) + s(topic) + s(encoding) + str_map(metadata),
    )


def chunk(
    start: int, end: int, uncompressed_size: int, crc: int, compression: str, data: bytes
) -> bytes:
    content = (
        CHUNK_FIXED.pack(start, end, uncompressed_size, crc)
        + s(compression)
        + U64.pack(len(data))
        + data
    )
    return record(OP_CHUNK, content)


def message_index(channel_id: int, entries: list[tuple[int, int]]) -> bytes:
    body = b"".join(struct.pack("<QQ", t, o) for t, o in entries)
    return record(OP_MESSAGE_INDEX, U16.pack(channel_id) + U32.pack(len(body)) + body)


def chunk_index(
    start: int, end: int, chunk_offset: int, chunk_length: int, index_offsets: dict[int, int],
    index_length: int, compression: str, compressed_size: int, uncompressed_size: int,
) -> bytes:
    offsets = b"".join(struct.pack("<HQ", c, o) for c, o in index_offsets.items())
    content = (
        struct.pack("<QQQQ", start, end, chunk_offset, chunk_length)
        + U32.pack(len(offsets)) + offsets
        + U64.pack(index_length)
        + s(compression)
        + struct.pack("<QQ", compressed_size, uncompressed_size)
    )
    return record(OP_CHUNK_INDEX, content)


def statistics(
    message_count: int, schema_count: int, channel_count: int, metadata_count: int,
    chunk_count: int, start: int, end: int, channel_counts: dict[int, int],
) -> bytes:
    counts = b"".join(struct.pack("<HQ", c, n) for c, n in channel_counts.items())
    content = (
        struct.pack("<QHIIII", message_count, schema_count, channel_count, 0, metadata_count,
                    chunk_count)
        + struct.pack("<QQ", start, end)
        + U32.pack(len(counts)) + counts
    )
    return record(OP_STATISTICS, content)


def metadata(name: str, entries: Mapping[str, str]) -> bytes:
    return record(OP_METADATA, s(name) + str_map(entries))


def metadata_index(offset: int, length: int, name: str) -> bytes:
    return record(OP_METADATA_INDEX, struct.pack("<QQ", offset, length) + s(name))


def summary_offset(opcode: int, start: int, length: int) -> bytes:
    return record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, start, length))


def data_end(crc: int = 0) -> bytes:
    return record(OP_DATA_END, U32.pack(crc))


def footer_prefix(summary_start: int, summary_offset_start: int) -> bytes:
    """Footer record without its CRC field (the CRC covers these bytes)."""
    return REC_HEAD.pack(OP_FOOTER, 20) + struct.pack("<QQ", summary_start, summary_offset_start)


# ---------------------------------------------------------------------------------- reading


class Cursor:
    """Bounds-checked little-endian reader over one record's content."""

    __slots__ = ("buf", "pos", "end")

    def __init__(self, buf: bytes | memoryview, start: int, end: int) -> None:
        self.buf, self.pos, self.end = buf, start, end

    def _take(self, n: int) -> int:
        pos = self.pos
        if pos + n > self.end:
            raise FormatError(f"record content ends early (needs {n} more bytes at +{pos})")
        self.pos = pos + n
        return pos

    def u8(self) -> int:
        return self.buf[self._take(1)]

    def u16(self) -> int:
        return U16.unpack_from(self.buf, self._take(2))[0]

    def u32(self) -> int:
        return U32.unpack_from(self.buf, self._take(4))[0]

    def u64(self) -> int:
        return U64.unpack_from(self.buf, self._take(8))[0]

    def raw(self, n: int) -> bytes:
        pos = self._take(n)
        return bytes(self.buf[pos : pos + n])

    def string(self) -> str:
        try:
            return self.raw(self.u32()).decode("utf-8")
        except UnicodeDecodeError as err:
            raise FormatError(f"string is not UTF-8: {err}") from None

    def bytes_(self) -> bytes:
        return self.raw(self.u32())

    def str_map(self) -> dict[str, str]:
        size = self.u32()
        stop = self.pos + size
        if stop > self.end:
            raise FormatError("map length runs past the record")
        out: dict[str, str] = {}
        while self.pos < stop:
            key = self.string()
            out[key] = self.string()
        if self.pos != stop:
            raise FormatError("map entries do not fill the declared map length")
        return out

    def int_map(self, key: struct.Struct, value: struct.Struct) -> dict[int, int]:
        size = self.u32()
        stop = self.pos + size
        step = key.size + value.size
        if stop > self.end or size % step:
            raise FormatError("integer map has an invalid length")
        out: dict[int, int] = {}
        while self.pos < stop:
            k = key.unpack_from(self.buf, self._take(key.size))[0]
            out[k] = value.unpack_from(self.buf, self._take(value.size))[0]
        return out
