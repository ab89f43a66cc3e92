"""MCAP bag writer producing files as rosbag2's MCAP storage plugin (Jazzy) does.

Profile ``ros2``; one Schema per type (encoding ``ros2msg``, name ``pkg/msg/Type``, data the
full definition text); one Channel per topic (message encoding ``cdr``, metadata
``offered_qos_profiles`` and ``topic_type_hash``); chunked messages with per-chunk Message
Index records; at close a ``rosbag2`` Metadata record, then the summary (schemas, channels,
statistics, chunk indexes, metadata index, summary offsets) and the footer.

Crash safety: Schema and Channel records go straight to the file when a topic is added, and
each chunk is written (with its message indexes) in one piece as soon as it is full, older
than ``flush_interval_s`` or holds ``flush_every_messages``. A process killed at any moment
leaves a file whose complete chunks all read back (``BagReader(..., allow_partial=True)``).
On an ``OSError`` (disk full, quota, I/O error) the file is cut back to the end of the last
complete record, a summary is written if it still fits, and :class:`BagWriteError` is raised.
"""

from __future__ import annotations

import os
import threading
import time
import warnings
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from gt_fdi import __version__
from gt_fdi.bag import _mcap as m
from gt_fdi.bag.errors import BagWriteError
from gt_fdi.bag.msgdef import resolve_definition, split_type_name
from gt_fdi.bag.qos import render_qos_yaml
from gt_fdi.bag.rosbag2 import TopicRecord, bag_metadata, dump_metadata_yaml

__all__ = ["BagWriter", "available_compressions"]

LIBRARY = f"gt_fdi.bag/{__version__}"
_OPEN, _CLOSED, _FAILED = "open", "closed", "failed"
_MAX_U64 = 2**64 - 1


def available_compressions() -> tuple[str, ...]:
    """Chunk compressions usable here (``none`` always; ``zstd``/``lz4`` if installed)."""
    out = ["none"]
    try:
        import zstandard  # noqa: F401

        out.append("zstd")
    except ImportError:
        pass
    try:
        import lz4.frame  # noqa: F401

        out.append("lz4")
    except ImportError:
        pass
    return tuple(out)


def _compressor(name: str) -> tuple[str, Any]:
    """(MCAP compression string, callable) for a compression name; falls back to none."""
    name = (name or "none").lower()
    if name not in ("none", "zstd", "lz4"):
        raise ValueError(f"compression must be 'zstd', 'lz4' or 'none', not {name!r}")
    if name == "zstd":
        try:
            import zstandard
        except ImportError:
            warnings.warn("zstandard is not installed: writing uncompressed chunks", stacklevel=3)
            return "", None
        return "zstd", zstandard.ZstdCompressor(level=3).compress
    if name == "lz4":
        try:
            import lz4.frame
        except ImportError:
            warnings.warn("lz4 is not installed: writing uncompressed chunks", stacklevel=3)
            return "", None
        return "lz4", lz4.frame.compress
    return "", None


class _Topic:
    __slots__ = ("channel_id", "name", "type_name", "qos_yaml", "type_hash", "sequence")

    def __init__(self, channel_id: int, name: str, type_name: str, qos_yaml: str,
                 type_hash: str) -> None:
        self.channel_id = channel_id
        self.name = name
        self.type_name = type_name
        self.qos_yaml = qos_yaml
        self.type_hash = type_hash
        self.sequence = 0


class BagWriter:
    """Write CDR-serialised ROS 2 messages to an MCAP bag (optionally a rosbag2 directory).

    ``path``: the ``.mcap`` file, or with ``rosbag2_dir=True`` the bag directory, which
    receives ``<name>_0.mcap`` and, at close, ``metadata.yaml``. Existing outputs are only
    replaced with ``overwrite=True``. A chunk is written when it reaches ``chunk_size``
    bytes (uncompressed), when its first message is ``flush_interval_s`` seconds old (wall
    clock, checked at each write; call :meth:`flush` from a timer for idle topics) or when it
    holds ``flush_every_messages`` messages. ``fsync=True`` also syncs each chunk to disk.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_size: int = 1024 * 1024,
        compression: str = "zstd",
        flush_interval_s: float | None = 1.0,
        flush_every_messages: int | None = None,
        rosbag2_dir: bool = False,
        overwrite: bool = False,
        fsync: bool = False,
    ) -> None:
        if chunk_size <= 0:
            raise ValueError("chunk_size must be positive")
        if flush_interval_s is not None and flush_interval_s < 0:
            raise ValueError("flush_interval_s must be >= 0 or None")
        if flush_every_messages is not None and flush_every_messages <= 0:
            raise ValueError("flush_every_messages must be positive or None")
        self._compression, self._compress = _compressor(compression)
        self._chunk_size = int(chunk_size)
        self._interval = flush_interval_s
        self._every = flush_every_messages or 0
        self._fsync = fsync
        self._lock = threading.Lock()

        target = Path(path)
        self._dir: Path | None = None
        if rosbag2_dir:
            self._dir = target
            try:
                if target.exists() and any(target.iterdir()) and not overwrite:
                    raise BagWriteError(f"{target}: bag directory exists and is not empty")
                target.mkdir(parents=True, exist_ok=True)
            except BagWriteError:
                raise
            except OSError as err:
                raise BagWriteError(f"{target}: cannot create bag directory: {_why(err)}") from err
            self._path = target / f"{target.name}_0.mcap"
        else:
            self._path = target
        try:
            self._fh = open(self._path, "wb" if overwrite else "xb", buffering=0)  # noqa: SIM115
        except FileExistsError as err:
            raise BagWriteError(
                f"{self._path}: file exists (pass overwrite=True to replace it)"
            ) from err
        except OSError as err:
            raise BagWriteError(f"{self._path}: cannot create bag file: {_why(err)}") from err

        self._state = _OPEN
        self._good = 0  # end of the last complete write: the file is valid up to here
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, tuple[int, bytes]] = {}  # type -> (id, Schema record)
        self._channel_records: list[bytes] = []
        # Flushed statistics (what the file holds).
        self._count = 0
        self._channel_counts: dict[int, int] = {}
        self._start = _MAX_U64
        self._end = 0
        self._chunk_indexes: list[bytes] = []
        # Pending chunk.
        self._buf = bytearray()
        self._index: dict[int, list[tuple[int, int]]] = {}
        self._pending = 0
        self._pending_counts: dict[int, int] = {}
        self._cstart = _MAX_U64
        self._cend = 0
        self._opened = time.monotonic()
        self._emit(m.MAGIC + m.header("ros2", LIBRARY))

    # ------------------------------------------------------------------ public API

    @property
    def path(self) -> Path:
        """The ``.mcap`` file being written."""
        return self._path

    @property
    def bag_path(self) -> Path:
        """What to open with :class:`BagReader`: the directory or the ``.mcap`` file."""
        return self._dir if self._dir is not None else self._path

    @property
    def compression(self) -> str:
        """Chunk compression actually used (``zstd``, ``lz4`` or ``none``)."""
        return self._compression or "none"

    @property
    def message_count(self) -> int:
        """Messages accepted so far (flushed or pending)."""
        return self._count + self._pending

    @property
    def flushed_message_count(self) -> int:
        """Messages already in complete chunks on disk (survive a crash)."""
        return self._count

    @property
    def closed(self) -> bool:
        return self._state != _OPEN

    def add_topic(
        self,
        topic: str,
        type_name: str,
        definition_text: str | None = None,
        qos_profiles_yaml: str | Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
        *,
        type_description_hash: str = "",
        definition_encoding: str = "ros2msg",
    ) -> int:
        """Declare a topic before writing to it; returns its MCAP channel id.

        ``type_name`` like ``std_msgs/msg/String``; ``definition_text`` the full definition
        (see :func:`resolve_definition`, used when None). ``qos_profiles_yaml``: the
        ``offered_qos_profiles`` YAML text, or profile dict(s) rendered with
        :func:`render_qos_yaml`; None stores ``[]`` (offers unknown). Adding the same topic
        and type again returns the existing channel.
        """
        pkg, ns, short = split_type_name(type_name)
        type_name = f"{pkg}/{ns}/{short}"
        if qos_profiles_yaml is None:
            qos_yaml = "[]"
        elif isinstance(qos_profiles_yaml, str):
            qos_yaml = qos_profiles_yaml
        else:
            qos_yaml = render_qos_yaml(qos_profiles_yaml)
        with self._lock:
            self._check_open()
            known = self._topics.get(topic)
            if known is not None:
                if known.type_name != type_name:
                    raise ValueError(
                        f"topic {topic!r} already added with type {known.type_name}, "
                        f"not {type_name}"
                    )
                return known.channel_id
            if definition_text is None:
                definition_text = resolve_definition(type_name)
            data = definition_text.encode("utf-8")
            records = b""
            if type_name in self._schemas:
                schema_id, record = self._schemas[type_name]
                if record != m.schema(schema_id, type_name, definition_encoding, data):
                    raise ValueError(f"type {type_name} already added with another definition")
            else:
                schema_id = len(self._schemas) + 1
                record = m.schema(schema_id, type_name, definition_encoding, data)
                records += record
            channel_id = len(self._topics) + 1
            if channel_id > 0xFFFF:
                raise ValueError("too many topics for one MCAP file (65535)")
            chan = m.channel(
                channel_id, schema_id, topic, "cdr",
                {"offered_qos_profiles": qos_yaml, "topic_type_hash": type_description_hash},
            )
            self._emit(records + chan)
            self._schemas.setdefault(type_name, (schema_id, record))
            self._channel_records.append(chan)
            self._topics[topic] = _Topic(channel_id, topic, type_name, qos_yaml,
                                         type_description_hash)
            self._channel_counts[channel_id] = 0
            return channel_id

    def write(
        self,
        topic: str,
        cdr_bytes: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        *,
        sequence: int | None = None,
    ) -> None:
        """Append one serialised message (``log_time_ns``: receive time, ns since epoch).

        ``publish_time_ns`` defaults to the log time; ``sequence`` to a per-topic counter.
        """
        with self._lock:
            if self._state != _OPEN:
                self._check_open()
            t = self._topics.get(topic)
            if t is None:
                raise ValueError(f"unknown topic {topic!r}: call add_topic() first")
            if not 0 <= log_time_ns <= _MAX_U64:
                raise ValueError(f"log_time_ns out of range: {log_time_ns}")
            pub = log_time_ns if publish_time_ns is None else publish_time_ns
            if not 0 <= pub <= _MAX_U64:
                raise ValueError(f"publish_time_ns out of range: {pub}")
            seq = t.sequence if sequence is None else sequence
            t.sequence = (seq + 1) & 0xFFFFFFFF
            cid = t.channel_id
            buf = self._buf
            offset = len(buf)
            buf += m.MSG_HEAD.pack(m.OP_MESSAGE, 22 + len(cdr_bytes), cid, seq & 0xFFFFFFFF,
                                   log_time_ns, pub)
            buf += cdr_bytes
            entries = self._index.get(cid)
            if entries is None:
                entries = self._index[cid] = []
            entries.append((log_time_ns, offset))
            self._pending_counts[cid] = self._pending_counts.get(cid, 0) + 1
            if self._pending == 0:
                self._opened = time.monotonic()
            self._pending += 1
            if log_time_ns < self._cstart:
                self._cstart = log_time_ns
            if log_time_ns > self._cend:
                self._cend = log_time_ns
            if (
                len(buf) >= self._chunk_size
                or (self._every and self._pending >= self._every)
                or (self._interval is not None
                    and time.monotonic() - self._opened >= self._interval)
            ):
                self._flush_chunk()

    def flush(self) -> None:
        """Write the pending chunk now (no-op when empty or closed)."""
        with self._lock:
            if self._state == _OPEN:
                self._flush_chunk()

    def close(self) -> None:
        """Flush, write the summary and footer (and ``metadata.yaml``). Idempotent; after a
        write error it does nothing (the error was already raised)."""
        with self._lock:
            if self._state != _OPEN:
                return
            try:
                self._flush_chunk()
                self._emit(self._tail(self._good))
            finally:
                if self._state == _OPEN:
                    self._state = _CLOSED
                    self._fh.close()
            if self._dir is not None:
                self._write_metadata_yaml()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is not None and isinstance(exc, BagWriteError):
            return  # the writer has already failed and cleaned up
        self.close()

    # ------------------------------------------------------------------ internals

    def _check_open(self) -> None:
        if self._state == _FAILED:
            raise BagWriteError(f"{self._path}: writer failed earlier and cannot write")
        if self._state == _CLOSED:
            raise BagWriteError(f"{self._path}: writer is closed")

    def _flush_chunk(self) -> None:
        n = self._pending
        if not n:
            return
        raw = bytes(self._buf)
        crc = zlib.crc32(raw)
        data = self._compress(raw) if self._compress else raw
        chunk_rec = m.chunk(self._cstart, self._cend, len(raw), crc, self._compression, data)
        chunk_at = self._good
        at = chunk_at + len(chunk_rec)
        index_at = at
        offsets: dict[int, int] = {}
        parts = [chunk_rec]
        for cid, entries in self._index.items():
            rec = m.message_index(cid, entries)
            offsets[cid] = at
            at += len(rec)
            parts.append(rec)
        self._emit(b"".join(parts), lost=n)
        self._chunk_indexes.append(
            m.chunk_index(self._cstart, self._cend, chunk_at, len(chunk_rec), offsets,
                          at - index_at, self._compression, len(data), len(raw))
        )
        self._count += n
        for cid, k in self._pending_counts.items():
            self._channel_counts[cid] += k
        self._start = min(self._start, self._cstart)
        self._end = max(self._end, self._cend)
        self._buf = bytearray()
        self._index = {}
        self._pending = 0
        self._pending_counts = {}
        self._cstart, self._cend = _MAX_U64, 0

    def _emit(self, blob: bytes, lost: int = 0) -> None:
        """Append ``blob`` to the file as one unit, or roll back and fail."""
        try:
            view = memoryview(blob)
            while view:
                written = self._fh.write(view)
                if written is None:  # pragma: no cover - non-blocking files only
                    raise BlockingIOError("write would block")
                view = view[written:]
            if self._fsync:
                os.fsync(self._fh.fileno())
        except OSError as err:
            self._fail(err, lost)
        self._good += len(blob)

    def _fail(self, err: OSError, lost: int) -> None:
        self._state = _FAILED
        lost += self._pending
        kept = "; ".join(self._salvage())
        self._fh_close_quietly()
        raise BagWriteError(
            f"{self._path}: write failed at byte {self._good}: {_why(err)}. {kept}; "
            f"{lost} message(s) not yet on disk were lost"
        ) from err

    def _salvage(self) -> list[str]:
        """Cut the file back to the last complete record and try to close it properly."""
        if self._good == 0:  # not even the header: leave no file behind
            self._fh_close_quietly()
            try:
                self._path.unlink()
            except OSError:
                pass
            return ["nothing was written and the file was removed"]
        notes = [f"file kept up to byte {self._good} with {self._count} message(s) in "
                 f"{len(self._chunk_indexes)} chunk(s)"]
        try:
            self._fh.truncate(self._good)
            self._fh.seek(self._good)
        except OSError as err:  # pragma: no cover - truncate of a regular file rarely fails
            notes.append(f"could not cut off the partial record: {_why(err)}")
            return notes
        tail = self._tail(self._good)
        try:
            view = memoryview(tail)
            while view:
                view = view[self._fh.write(view) :]
            notes.append("summary written, file is complete")
        except OSError:
            try:
                self._fh.truncate(self._good)
            except OSError:  # pragma: no cover
                pass
            notes.append("no room for the summary (read it with allow_partial=True)")
        return notes

    def _fh_close_quietly(self) -> None:
        try:
            self._fh.close()
        except OSError:
            pass

    def _topic_records(self) -> list[TopicRecord]:
        return [
            TopicRecord(t.name, t.type_name, self._channel_counts[t.channel_id], t.qos_yaml,
                        t.type_hash)
            for t in self._topics.values()
        ]

    def _metadata_info(self) -> dict[str, Any]:
        return bag_metadata(
            file_names=[self._path.name],
            topics=self._topic_records(),
            start_ns=self._start if self._count else 0,
            end_ns=self._end,
            message_count=self._count,
        )

    def _tail(self, base: int) -> bytes:
        """Metadata record, DataEnd, summary section, footer and magic, starting at ``base``."""
        meta_yaml = dump_metadata_yaml(self._metadata_info(), wrapped=False)
        meta_rec = m.metadata("rosbag2", {"serialized_metadata": meta_yaml})
        data = meta_rec + m.data_end(0)
        summary_start = base + len(data)
        groups: list[tuple[int, bytes]] = [
            (m.OP_SCHEMA, b"".join(rec for _, rec in self._schemas.values())),
            (m.OP_CHANNEL, b"".join(self._channel_records)),
            (m.OP_STATISTICS, m.statistics(
                self._count, len(self._schemas), len(self._topics), 1,
                len(self._chunk_indexes), self._start if self._count else 0, self._end,
                self._channel_counts)),
            (m.OP_CHUNK_INDEX, b"".join(self._chunk_indexes)),
            (m.OP_METADATA_INDEX, m.metadata_index(base, len(meta_rec), "rosbag2")),
        ]
        summary = bytearray()
        offsets = bytearray()
        for opcode, blob in groups:
            if blob:
                offsets += m.summary_offset(opcode, summary_start + len(summary), len(blob))
                summary += blob
        summary_offset_start = summary_start + len(summary)
        summary += offsets
        prefix = m.footer_prefix(summary_start, summary_offset_start)
        crc = zlib.crc32(prefix, zlib.crc32(summary))
        return data + bytes(summary) + prefix + m.U32.pack(crc) + m.MAGIC

    def _write_metadata_yaml(self) -> None:
        assert self._dir is not None
        target = self._dir / "metadata.yaml"
        tmp = target.with_suffix(".yaml.tmp")
        try:
            tmp.write_text(dump_metadata_yaml(self._metadata_info()), encoding="utf-8")
            tmp.replace(target)
        except OSError as err:
            raise BagWriteError(f"{target}: cannot write rosbag2 metadata: {_why(err)}") from err


def _why(err: OSError) -> str:
    return err.strerror or str(err) or type(err).__name__
