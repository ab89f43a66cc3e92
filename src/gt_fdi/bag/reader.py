"""Reader for ROS 2 MCAP bags: bare ``.mcap`` files or rosbag2 bag directories.

Opening a bag scans every record once and validates it: MCAP magic, record framing, chunk
decompression, chunk CRCs, footer and summary CRC, statistics against the data actually
present, every channel's schema (present, ``ros2msg``/``ros2idl``) and message encoding
(``cdr``). In strict mode (default) any problem raises one :class:`BagReadError` naming the
file, the byte offset or topic, and the reason, before any message is returned. With
``allow_partial=True`` the reader keeps every intact chunk and message (so a file cut short
by a crash reads up to its last complete chunk) and lists what it skipped in
:attr:`BagReader.problems`.

Nothing here depends on project metadata: files written by ``ros2 bag record -s mcap`` read
the same way.
"""

from __future__ import annotations

import heapq
import mmap
import os
import re
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field, replace
from operator import itemgetter
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

from gt_fdi.bag import _mcap as m
from gt_fdi.bag.errors import BagReadError
from gt_fdi.bag.qos import parse_qos_yaml

__all__ = ["BagMessage", "BagProblem", "BagReader", "TopicInfo"]

_SCHEMA_ENCODINGS = ("ros2msg", "ros2idl")
_MAX_TIME = 2**64


class BagMessage(NamedTuple):
    """One recorded message: CDR bytes plus what is needed to publish it again."""

    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int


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


@dataclass
class _Chunk:
    order: int
    offset: int  # of the Chunk record
    data_at: int
    data_len: int
    compression: str
    size: int
    start: int
    end: int
    messages: int


@dataclass
class _Channel:
    id: int
    schema_id: int
    topic: str
    encoding: str
    metadata: dict[str, str]
    offset: int


@dataclass
class _Schema:
    id: int
    name: str
    encoding: str
    data: bytes
    offset: int


@dataclass
class _Scan:
    profile: str | None = None
    library: str | None = None
    schemas: dict[int, _Schema] = field(default_factory=dict)
    channels: dict[int, _Channel] = field(default_factory=dict)
    chunks: list[_Chunk] = field(default_factory=list)
    loose: list[tuple[int, int]] = field(default_factory=list)  # (log time, record offset)
    counts: dict[int, int] = field(default_factory=dict)  # channel id -> messages
    stats_count: int | None = None
    chunk_index_count: int = 0
    footer: bool = False
    rosbag2_metadata: str | None = None


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


class _McapFile:
    """One validated MCAP file."""

    def __init__(self, path: Path, allow_partial: bool) -> None:
        self.path = path
        self.problems: list[BagProblem] = []
        self._fh = None
        self._buf: mmap.mmap | bytes = b""
        try:
            self._fh = open(path, "rb")  # noqa: SIM115 - kept open for the mmap
            size = os.fstat(self._fh.fileno()).st_size
            if size == 0:
                raise BagReadError(f"{path}: not an MCAP file: the file is empty")
            self._buf = mmap.mmap(self._fh.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as err:
            self.close()
            raise BagReadError(f"{path}: cannot open: {err.strerror or err}") from err
        except BagReadError:
            self.close()
            raise
        buf = self._buf
        if buf[:8] != m.MAGIC:
            head = bytes(buf[:8])
            self.close()
            raise BagReadError(
                f"{path}: not an MCAP file (first bytes {head!r}, expected the MCAP magic)"
            )
        self.scan = _Scan()
        self._truncated = False
        self._walk()
        self._check_channels()
        if self.problems and not allow_partial:
            first = self.problems[0]
            more = len(self.problems) - 1
            hint = f" (+{more} more problem(s))" if more else ""
            readable = sum(n for cid, n in self.scan.counts.items()
                           if cid not in self.bad_channels)
            self.close()
            raise BagReadError(
                f"{first}{hint}; {readable} intact message(s) are readable with "
                "allow_partial=True"
            )

    # -------------------------------------------------------------- scanning

    def _problem(self, offset: int | None, reason: str, topic: str | None = None) -> None:
        self.problems.append(BagProblem(self.path, offset, reason, topic))

    def _walk(self) -> None:
        buf, scan = self._buf, self.scan
        size = len(buf)
        footer = self._footer()
        if footer is None:
            self._records(8, size, data=True)
            return
        footer_at, summary_start = footer
        if summary_start:
            self._records(8, summary_start, data=True)
            self._records(summary_start, footer_at, data=False)
        else:
            self._records(8, footer_at, data=True)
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
        """(footer offset, summary start) of a valid footer, else None (problem recorded)."""
        buf = self._buf
        size = len(buf)
        at = size - 8 - m.FOOTER_LEN
        if at < 8 or bytes(buf[size - 8 :]) != m.MAGIC or buf[at] != m.OP_FOOTER:
            self._truncated = True
            return None
        summary_start, _, crc = struct.unpack_from("<QQI", buf, at + 9)
        if m.U64.unpack_from(buf, at + 1)[0] != 20:
            self._problem(at, "footer record has the wrong length: the end of the file is damaged")
            return None
        if summary_start and not 8 <= summary_start <= at:
            self._problem(at, f"footer points to a summary at byte {summary_start}, outside "
                              "the file")
            return None
        if crc:
            actual = zlib.crc32(buf[summary_start or at : at + 9 + 16])
            if actual != crc:
                self._problem(summary_start or at, f"summary CRC mismatch (stored 0x{crc:08x}, "
                                                   f"data 0x{actual:08x}): the summary is corrupt")
                return at, 0  # do not trust the summary; the data section is still scanned
        self.scan.footer = True
        return at, summary_start

    def _records(self, pos: int, limit: int, data: bool) -> None:
        """Walk the records in ``[pos, limit)``; ``data``: the data section (vs summary)."""
        buf, scan = self._buf, self.scan
        size = len(buf)
        while pos < limit:
            if limit - pos < 9:
                self._problem(pos, f"file ends inside a record header ({limit - pos} trailing "
                                   "bytes): the file is truncated")
                return
            op, length = m.REC_HEAD.unpack_from(buf, pos)
            body, stop = pos + 9, pos + 9 + length
            name = m.OP_NAMES.get(op, f"opcode 0x{op:02x}")
            if op == 0:
                self._problem(pos, "invalid record opcode 0x00: the file is corrupt here; "
                                   "nothing after this offset can be read")
                return
            if stop > limit:
                what = ("the file is truncated" if limit == size else
                        "the file is corrupt (record overlaps the summary)")
                self._problem(pos, f"{name} record of {length} bytes runs past the end of the "
                                   f"{'file' if limit == size else 'section'} ({limit} bytes): "
                                   f"{what}")
                return
            try:
                if op == m.OP_CHUNK:
                    self._chunk(pos, body, stop)
                elif op == m.OP_MESSAGE:
                    if length < 22:
                        raise m.FormatError("message record shorter than its fixed fields")
                    cid, _, log_time, _ = m.MSG_FIELDS.unpack_from(buf, body)
                    scan.loose.append((log_time, pos))
                    scan.counts[cid] = scan.counts.get(cid, 0) + 1
                elif op in (m.OP_SCHEMA, m.OP_CHANNEL):
                    self._definition(op, buf, pos, body, stop)
                elif op == m.OP_HEADER:
                    if pos != 8:
                        raise m.FormatError("a second Header record")
                    cur = m.Cursor(buf, body, stop)
                    scan.profile, scan.library = cur.string(), cur.string()
                elif op == m.OP_FOOTER:
                    raise m.FormatError("footer before the end of the file")
                elif op == m.OP_STATISTICS:
                    scan.stats_count = m.U64.unpack_from(buf, body)[0] if length >= 8 else None
                elif op == m.OP_CHUNK_INDEX and not data:
                    scan.chunk_index_count += 1
                elif op == m.OP_METADATA:
                    cur = m.Cursor(buf, body, stop)
                    if cur.string() == "rosbag2":
                        scan.rosbag2_metadata = cur.str_map().get("serialized_metadata")
            except m.FormatError as err:
                self._problem(pos, f"malformed {name} record: {err}")
            pos = stop
        if self._truncated and data:
            self._problem(limit, "file ends without a footer: it is truncated (the writer was "
                                 "killed or is still recording)")

    def _definition(self, op: int, buf: Any, pos: int, body: int, stop: int) -> None:
        cur = m.Cursor(buf, body, stop)
        if op == m.OP_SCHEMA:
            sid = cur.u16()
            new: Any = _Schema(sid, cur.string(), cur.string(), cur.bytes_(), pos)
            table: dict[int, Any] = self.scan.schemas
            same = ("name", "encoding", "data")
        else:
            cid = cur.u16()
            schema_id = cur.u16()
            new = _Channel(cid, schema_id, cur.string(), cur.string(), cur.str_map(), pos)
            table = self.scan.channels
            same = ("schema_id", "topic", "encoding", "metadata")
        old = table.get(new.id)
        if old is None:
            table[new.id] = new
        elif any(getattr(old, k) != getattr(new, k) for k in same):
            kind = "schema" if op == m.OP_SCHEMA else "channel"
            raise m.FormatError(f"{kind} id {new.id} redefined with different content "
                                f"(first defined at byte {old.offset})")

    def _chunk(self, pos: int, body: int, stop: int) -> None:
        buf = self._buf
        cur = m.Cursor(buf, body, stop)
        start, end = cur.u64(), cur.u64()
        size, crc = cur.u64(), cur.u32()
        compression = cur.string()
        data_len = cur.u64()
        data_at = cur.pos
        if data_at + data_len != stop:
            raise m.FormatError("chunk data length does not match the record length")
        try:
            raw = _decompress(compression, buf[data_at:stop], size)
        except ImportError as err:
            raise m.FormatError(f"cannot decompress {compression!r} chunk: {err}") from None
        except Exception as err:  # noqa: BLE001 - any codec error means a corrupt chunk
            raise m.FormatError(f"chunk cannot be decompressed ({compression}): {err}") from None
        if len(raw) != size:
            raise m.FormatError(f"chunk decompresses to {len(raw)} bytes, header says {size}")
        if crc:
            actual = zlib.crc32(raw)
            if actual != crc:
                raise m.FormatError(f"chunk CRC mismatch (stored 0x{crc:08x}, data 0x{actual:08x})"
                                    ": the chunk is corrupt")
        counts: dict[int, int] = {}
        p, n = 0, len(raw)
        unpack = m.REC_HEAD.unpack_from
        while p < n:
            if n - p < 9:
                raise m.FormatError(f"chunk content ends inside a record at +{p}")
            op, length = unpack(raw, p)
            q = p + 9 + length
            if q > n:
                raise m.FormatError(f"record at chunk offset +{p} runs past the chunk end")
            if op == m.OP_MESSAGE:
                if length < 22:
                    raise m.FormatError(f"message at chunk offset +{p} is too short")
                cid = m.U16.unpack_from(raw, p + 9)[0]
                counts[cid] = counts.get(cid, 0) + 1
            elif op in (m.OP_SCHEMA, m.OP_CHANNEL):
                self._definition(op, raw, p, p + 9, q)
            p = q
        for cid, k in counts.items():
            self.scan.counts[cid] = self.scan.counts.get(cid, 0) + k
        self.scan.chunks.append(
            _Chunk(len(self.scan.chunks), pos, data_at, data_len, compression, size, start, end,
                   sum(counts.values()))
        )

    def _check_channels(self) -> None:
        scan = self.scan
        self.bad_channels: set[int] = set()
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
            elif ch.encoding != "cdr":
                reason = f"message encoding is {ch.encoding!r}, expected 'cdr'"
            if reason:
                self.bad_channels.add(ch.id)
                self._problem(ch.offset, reason, ch.topic)

    # -------------------------------------------------------------- access

    def topics(self) -> list[TopicInfo]:
        out = []
        for ch in self.scan.channels.values():
            if ch.id in self.bad_channels:
                continue
            schema = self.scan.schemas[ch.schema_id]
            out.append(TopicInfo(
                name=ch.topic,
                type_name=schema.name,
                definition=schema.data.decode("utf-8", errors="replace"),
                definition_encoding=schema.encoding,
                message_count=self.scan.counts.get(ch.id, 0),
                qos_profiles_yaml=ch.metadata.get("offered_qos_profiles", ""),
                type_description_hash=ch.metadata.get("topic_type_hash", ""),
                serialization_format=ch.encoding,
            ))
        return out

    def channel_ids(self, topics: set[str] | None) -> set[int]:
        return {
            cid for cid, ch in self.scan.channels.items()
            if cid not in self.bad_channels and (topics is None or ch.topic in topics)
        }

    def records(self, cids: set[int], start: int, end: int) -> Iterator[tuple]:
        """(log, pub, seq, channel id, data) tuples in log-time order, file order on ties."""
        groups: list[list[Any]] = []  # clusters of time-overlapping chunks
        items: list[tuple[int, int, Any]] = [
            (c.start, c.end, c) for c in self.scan.chunks if c.end >= start and c.start < end
        ]
        if self.scan.loose:
            times = [t for t, _ in self.scan.loose]
            items.append((min(times), max(times), None))
        items.sort(key=itemgetter(0))
        hi = -1
        for lo, top, c in items:
            if groups and lo <= hi:
                groups[-1].append(c)
            else:
                groups.append([c])
            hi = max(hi, top)
        for group in groups:
            recs: list[tuple] = []
            group.sort(key=lambda c: -1 if c is None else c.order)
            for c in group:
                if c is None:
                    recs.extend(self._loose(cids, start, end))
                else:
                    recs.extend(self._chunk_records(c, cids, start, end))
            recs.sort(key=itemgetter(0))  # stable: file order kept on equal times
            yield from recs

    def _chunk_records(self, c: _Chunk, cids: set[int], start: int, end: int) -> list[tuple]:
        raw = _decompress(c.compression, self._buf[c.data_at : c.data_at + c.data_len], c.size)
        out = []
        append = out.append
        unpack = m.MSG_HEAD.unpack_from
        head = m.REC_HEAD.unpack_from
        p, n = 0, len(raw)
        while p < n:
            op, length = head(raw, p)
            if op == 5:
                _, _, cid, seq, log, pub = unpack(raw, p)
                if cid in cids and start <= log < end:
                    append((log, pub, seq, cid, raw[p + 31 : p + 9 + length]))
            p += 9 + length
        return out

    def _loose(self, cids: set[int], start: int, end: int) -> list[tuple]:
        buf = self._buf
        out = []
        for log, pos in self.scan.loose:
            _, length, cid, seq, _, pub = m.MSG_HEAD.unpack_from(buf, pos)
            if cid in cids and start <= log < end:
                out.append((log, pub, seq, cid, bytes(buf[pos + 31 : pos + 9 + length])))
        return out

    def close(self) -> None:
        if isinstance(self._buf, mmap.mmap):
            self._buf.close()
        self._buf = b""
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def _bag_files(path: Path) -> tuple[list[Path], list[BagProblem]]:
    """The ``.mcap`` files of a rosbag2 directory, from ``metadata.yaml`` or by name."""
    meta = path / "metadata.yaml"
    problems: list[BagProblem] = []
    if meta.is_file():
        import yaml

        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            storage = info.get("storage_identifier", "mcap")
            names = list(info["relative_file_paths"])
        except (OSError, yaml.YAMLError, KeyError, TypeError) as err:
            raise BagReadError(f"{meta}: not a readable rosbag2 metadata file: {err}") from None
        if storage != "mcap":
            raise BagReadError(f"{meta}: storage {storage!r} is not supported (only mcap)")
        if info.get("compression_mode"):
            raise BagReadError(f"{meta}: rosbag2 {info['compression_mode']!r} compression is "
                               "not supported")
        files = []
        for name in names:
            f = path / name if (path / name).exists() else path / Path(name).name
            if f.is_file():
                files.append(f)
            else:
                problems.append(BagProblem(f, None, "listed in metadata.yaml but missing"))
        return files, problems

    def index(p: Path) -> tuple[int, str]:
        match = re.search(r"_(\d+)\.mcap$", p.name)
        return (int(match.group(1)) if match else -1, p.name)

    files = sorted(path.glob("*.mcap"), key=index)
    if not files:
        raise BagReadError(f"{path}: directory holds no metadata.yaml and no .mcap file")
    return files, problems


class BagReader:
    """Read a ROS 2 MCAP bag (``.mcap`` file or rosbag2 directory); see the module doc.

    Use as a context manager or call :meth:`close`.
    """

    def __init__(self, path: str | os.PathLike[str], *, allow_partial: bool = False) -> None:
        self.path = Path(path)
        self.allow_partial = allow_partial
        self.problems: list[BagProblem] = []
        if self.path.is_dir():
            files, self.problems = _bag_files(self.path)
            if self.problems and not allow_partial:
                raise BagReadError(str(self.problems[0]))
        elif self.path.exists():
            files = [self.path]
        else:
            raise BagReadError(f"{self.path}: no such bag file or directory")
        self._files: list[_McapFile] = []
        try:
            for f in files:
                mf = _McapFile(f, allow_partial)
                self._files.append(mf)
                self.problems.extend(mf.problems)
        except BaseException:
            self.close()
            raise
        self._topics = self._merge_topics()

    def _merge_topics(self) -> dict[str, TopicInfo]:
        merged: dict[str, TopicInfo] = {}
        for mf in self._files:
            for t in mf.topics():
                old = merged.get(t.name)
                if old is None:
                    merged[t.name] = t
                elif old.type_name != t.type_name:
                    raise BagReadError(f"{mf.path}: topic {t.name!r} has type {t.type_name} "
                                       f"here but {old.type_name} in an earlier file")
                else:
                    merged[t.name] = replace(old, message_count=old.message_count
                                             + t.message_count)
        return merged

    # -------------------------------------------------------------- metadata

    @property
    def files(self) -> list[Path]:
        """The ``.mcap`` files read, in order."""
        return [f.path for f in self._files]

    @property
    def profile(self) -> str | None:
        """MCAP profile of the first file (``ros2`` for ROS 2 bags)."""
        return self._files[0].scan.profile if self._files else None

    @property
    def library(self) -> str | None:
        """Writer library string of the first file."""
        return self._files[0].scan.library if self._files else None

    @property
    def topics(self) -> list[TopicInfo]:
        """Readable topics, in channel order."""
        return list(self._topics.values())

    def topic(self, name: str) -> TopicInfo:
        """The topic called ``name`` (``KeyError`` if absent)."""
        return self._topics[name]

    @property
    def message_count(self) -> int:
        """Readable messages (excludes anything skipped in partial mode)."""
        return sum(t.message_count for t in self._topics.values())

    def time_range_ns(self) -> tuple[int, int] | None:
        """(first, last) log time over the readable chunks, or None when empty."""
        lo, hi = None, None
        for mf in self._files:
            for c in mf.scan.chunks:
                if c.messages:
                    lo = c.start if lo is None else min(lo, c.start)
                    hi = c.end if hi is None else max(hi, c.end)
            for t, _ in mf.scan.loose:
                lo = t if lo is None else min(lo, t)
                hi = t if hi is None else max(hi, t)
        return None if lo is None else (lo, hi)

    # -------------------------------------------------------------- messages

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages in log-time order (file order on equal times).

        ``topics``: only these topic names (unknown names raise ``ValueError``);
        ``start_ns`` inclusive, ``end_ns`` exclusive log-time bounds.
        """
        wanted = None if topics is None else set(topics)
        if wanted is not None:
            missing = wanted - set(self._topics)
            if missing:
                raise ValueError(f"no readable topic {', '.join(sorted(missing))} in "
                                 f"{self.path} (has: {', '.join(self._topics) or 'none'})")
        lo = 0 if start_ns is None else max(0, start_ns)
        hi = _MAX_TIME if end_ns is None else end_ns
        if hi <= lo:
            return
        streams = []
        for mf in self._files:
            channels = mf.scan.channels
            cids = mf.channel_ids(wanted)
            names = {cid: (channels[cid].topic, mf.scan.schemas[channels[cid].schema_id].name)
                     for cid in cids}
            streams.append(self._stream(mf, cids, names, lo, hi))
        source = streams[0] if len(streams) == 1 else heapq.merge(*streams,
                                                                   key=itemgetter(3))
        yield from source

    @staticmethod
    def _stream(mf: _McapFile, cids: set[int], names: dict[int, tuple[str, str]], lo: int,
                hi: int) -> Iterator[BagMessage]:
        for log, pub, seq, cid, data in mf.records(cids, lo, hi):
            topic, type_name = names[cid]
            yield BagMessage(topic, type_name, data, log, pub, seq)

    # -------------------------------------------------------------- lifetime

    def close(self) -> None:
        """Release the files."""
        for mf in getattr(self, "_files", []):
            mf.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
