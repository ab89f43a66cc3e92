"""MCAP bag writer producing files as rosbag2's MCAP storage plugin (Jazzy) does.

The format is the ``mcap`` package's :class:`mcap.writer.Writer`: profile ``ros2``; one
Schema per type (encoding ``ros2msg``, name ``pkg/msg/Type``, data the full definition text);
one Channel per topic (message encoding ``cdr``, metadata ``offered_qos_profiles`` and
``topic_type_hash``); chunks with CRCs and message indexes; at close a ``rosbag2`` Metadata
record, the summary (schemas, channels, statistics, chunk and metadata indexes, summary
offsets) and the footer. What is specific to this project is when bytes reach the disk.

Crash safety: the library writes into an in-memory sink, and everything it produced goes to
the file in one write once a chunk is complete: when it reaches ``chunk_size``, when its first
message is ``flush_interval_s`` old, when it holds ``flush_every_messages`` messages, or on
:meth:`BagWriter.flush`. A process killed at any moment leaves a file whose complete chunks
all read back (``BagReader(..., allow_partial=True)``). On an ``OSError`` (disk full, quota,
I/O error) the file is cut back to the end of the last complete chunk (it reads with
``allow_partial=True``) and :class:`BagWriteError` is raised.

Interruptions: any other exception that escapes a call half-way (KeyboardInterrupt, an error
inside the library) is undone by the next call (:mod:`gt_fdi.bag.rewind`): the file goes back
to its last commit and the messages accepted since (every ``write`` that returned) are
written again, so the summary written at close always matches the data.
"""

from __future__ import annotations

import os
import threading
import time
import warnings
from collections import Counter
from collections.abc import Mapping, Sequence
from operator import itemgetter
from pathlib import Path
from types import TracebackType
from typing import Any

from mcap.writer import CompressionType, Writer

from gt_fdi import __version__
from gt_fdi.bag.errors import BagWriteError
from gt_fdi.bag.msgdef import resolve_definition, split_type_name
from gt_fdi.bag.qos import render_qos_yaml
from gt_fdi.bag.rewind import Committed, index_counts, rewind
from gt_fdi.bag.rosbag2 import TopicRecord, bag_metadata, dump_metadata_yaml

__all__ = ["BagWriter", "available_compressions"]

LIBRARY = f"gt_fdi.bag/{__version__}"
_OPEN, _CLOSED, _FAILED = "open", "closed", "failed"
_MAX_U64 = 2**64 - 1
_MODULES = {"zstd": "zstandard", "lz4": "lz4.frame"}


def _installed(name: str) -> bool:
    try:
        __import__(_MODULES[name])
    except ImportError:
        return False
    return True


def available_compressions() -> tuple[str, ...]:
    """Chunk compressions usable here (``none`` always; ``zstd``/``lz4`` if installed)."""
    return ("none", *(name for name in _MODULES if _installed(name)))


def _compression(name: str) -> CompressionType:
    name = (name or "none").lower()
    if name not in ("none", *_MODULES):
        raise ValueError(f"compression must be 'zstd', 'lz4' or 'none', not {name!r}")
    if name != "none" and not _installed(name):
        warnings.warn(f"{_MODULES[name]} is not installed: writing uncompressed chunks",
                      stacklevel=3)
        name = "none"
    return {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4}[name]


class _Sink:
    """The stream the mcap writer writes to: bytes wait here until committed to the file."""

    def __init__(self) -> None:
        self.good = 0  # bytes committed: the file is valid up to here
        self.buf = bytearray()

    def write(self, data: bytes) -> int:
        self.buf += data
        return len(data)

    def tell(self) -> int:
        return self.good + len(self.buf)

    def flush(self) -> None:
        """Nothing to do: :meth:`BagWriter._commit` writes to the file."""


class _Open:
    """The messages accepted since the commit ``base`` (the chunk in progress)."""

    __slots__ = ("base", "messages", "opened")

    def __init__(self, base: Committed) -> None:
        self.base = base
        self.messages: list[tuple[int, int, bytes, int, int]] = []  # add_message arguments
        self.opened = time.monotonic()


class _Topic:
    __slots__ = ("channel_id", "name", "type_name", "qos_yaml", "type_hash", "sequence")

    def __init__(self, channel_id: int, name: str, type_name: str, qos_yaml: str,
                 type_hash: str) -> None:
        self.channel_id, self.name, self.type_name = channel_id, name, type_name
        self.qos_yaml, self.type_hash, self.sequence = qos_yaml, type_hash, 0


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
        kind = _compression(compression)
        self._compression = {CompressionType.ZSTD: "zstd", CompressionType.LZ4: "lz4"}.get(
            kind, "none")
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
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, tuple[int, str, bytes]] = {}  # type -> (id, encoding, text)
        self._done = Committed()  # what the file holds at the last commit
        self._open = _Open(self._done)
        self._busy = False  # a call is under way (still True after one was interrupted)
        self._before_summary: Committed | None = None  # set by close before the summary
        self._sink = _Sink()
        self._mcap = Writer(self._sink, chunk_size=chunk_size, compression=kind)
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._commit()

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
        return self._compression

    @property
    def message_count(self) -> int:
        """Messages accepted so far (flushed or pending)."""
        done, open_ = self._done, self._open
        return done.messages + (len(open_.messages) if open_.base is done else 0)

    @property
    def flushed_message_count(self) -> int:
        """Messages already in complete chunks on disk (survive a crash)."""
        return self._done.messages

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
        and type again returns the existing channel. Schema and Channel records travel in the
        next chunk, so a chunk on disk always carries the definitions of its messages.
        """
        pkg, ns, short = split_type_name(type_name)
        type_name = f"{pkg}/{ns}/{short}"
        if qos_profiles_yaml is None or isinstance(qos_profiles_yaml, str):
            qos_yaml = qos_profiles_yaml or "[]"
        else:
            qos_yaml = render_qos_yaml(qos_profiles_yaml)
        with self._lock:
            if self._busy:
                self._recover()
            self._check_open()
            known = self._topics.get(topic)
            if known is not None:
                if known.type_name != type_name:
                    raise ValueError(f"topic {topic!r} already added with type "
                                     f"{known.type_name}, not {type_name}")
                return known.channel_id
            if len(self._topics) >= 0xFFFF:
                raise ValueError("too many topics for one MCAP file (65535)")
            if definition_text is None:
                definition_text = resolve_definition(type_name)
            data = definition_text.encode("utf-8")
            schema = self._schemas.get(type_name)
            if schema is not None and schema[1:] != (definition_encoding, data):
                raise ValueError(f"type {type_name} already added with another definition")
            self._busy = True
            if schema is None:
                sid = self._mcap.register_schema(type_name, definition_encoding, data)
                self._schemas[type_name] = (sid, definition_encoding, data)
            else:
                sid = schema[0]
            cid = self._mcap.register_channel(
                topic, "cdr", sid,
                {"offered_qos_profiles": qos_yaml, "topic_type_hash": type_description_hash})
            self._topics[topic] = _Topic(cid, topic, type_name, qos_yaml, type_description_hash)
            if self._sink.buf:  # the definitions completed a chunk (size reached)
                self._commit()
            self._busy = False
            return cid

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
            if self._busy:
                self._recover()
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
            seq = (t.sequence if sequence is None else sequence) & 0xFFFFFFFF
            t.sequence = (seq + 1) & 0xFFFFFFFF
            args = (t.channel_id, log_time_ns, bytes(cdr_bytes), pub, seq)
            self._busy = True
            open_ = self._open
            accepted = open_.messages
            if not accepted:
                open_.opened = time.monotonic()
            self._mcap.add_message(*args)
            accepted.append(args)
            if self._sink.buf:  # the library completed a chunk (size reached)
                self._commit()
            elif (self._every and len(accepted) >= self._every) or (
                    self._interval is not None
                    and time.monotonic() - open_.opened >= self._interval):
                self._flush_chunk()
            self._busy = False

    def flush(self) -> None:
        """Write the pending chunk now (no-op when empty or closed)."""
        with self._lock:
            self._begin()
            if self._state == _OPEN:
                self._flush_chunk()
            self._busy = False

    def close(self) -> None:
        """Flush, write the summary and footer (and ``metadata.yaml``). Idempotent; after a
        write error it does nothing (the error was already raised). A close interrupted by
        another exception is finished by calling it again."""
        with self._lock:
            self._begin()
            if self._state != _OPEN:
                self._busy = False
                return
            self._flush_chunk()
            meta = dump_metadata_yaml(self._metadata_info(), wrapped=False)
            self._mcap.add_metadata("rosbag2", {"serialized_metadata": meta})
            self._mcap.finish()
            self._before_summary = self._done
            self._commit()
            self._closed()

    def _closed(self) -> None:
        """The summary is on disk: the file is complete."""
        self._state = _CLOSED
        self._busy = False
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

    def _begin(self) -> None:
        """Start a call that changes the library's state (undoing an interrupted one first)."""
        if self._busy:
            self._recover()
        self._busy = True

    def _flush_chunk(self) -> None:
        if self._open.messages:
            self._mcap.flush()
            self._commit()

    def _commit(self) -> None:
        """Append what the library produced to the file as one unit, or roll back and fail.

        Called after the header, after each completed chunk and after the summary: every
        message accepted so far is then in a chunk on disk. The commit takes effect with
        the one assignment of ``_done``; interrupted before it, :meth:`_recover` undoes it."""
        blob = bytes(self._sink.buf)
        self._sink.buf.clear()
        try:
            view = memoryview(blob)
            while view:
                view = view[self._fh.write(view) :]
            if self._fsync:
                os.fsync(self._fh.fileno())
        except OSError as err:
            self._fail(err)
        done, added = self._done, self._open.messages
        messages, counts, start, end = done.messages, done.counts, done.start, done.end
        if added:
            messages += len(added)
            counts = Counter(counts)
            counts.update(map(itemgetter(0), added))
            times = list(map(itemgetter(1), added))
            lo, hi = min(times), max(times)
            start = min(start, lo) if done.messages else lo
            end = max(end, hi)
        new = Committed(done.size + len(blob), messages, counts, start, end,
                        *index_counts(self._mcap))
        self._done = new  # the commit point
        self._sink.good = new.size
        self._open = _Open(new)

    def _recover(self) -> None:
        """Undo what an interrupted call left half done: the file and the library go back
        to the last commit, then the messages accepted since are added again and flushed."""
        done = self._done
        if self._state != _OPEN:
            self._busy = False
            return
        if self._before_summary is not None and self._before_summary is not done:
            # close was interrupted after the summary was committed: only finish closing
            self._closed()
            return
        if self._open.base is not done:  # interrupted after the commit point
            self._open = _Open(done)
        self._sink.buf.clear()
        self._sink.good = done.size
        try:
            self._fh.truncate(done.size)
            self._fh.seek(done.size)
        except OSError as err:
            self._fail(err)
        rewind(self._mcap, done, {s[0] for s in self._schemas.values()},
               {t.channel_id for t in self._topics.values()})
        again = _Open(done)
        for args in self._open.messages:
            self._mcap.add_message(*args)
            again.messages.append(args)
        self._open = again
        if again.messages:
            self._mcap.flush()
        if self._sink.buf:
            self._commit()
        self._busy = False

    def _fail(self, err: OSError) -> None:
        self._state = _FAILED
        good = self._sink.good
        lost = self.message_count - self._done.messages
        if good == 0:  # not even the header: leave no file behind
            kept = "nothing was written and the file was removed"
            self._close_quietly()
            self._path.unlink(missing_ok=True)
        else:
            kept = (f"file kept up to byte {good} with {self._done.messages} message(s) in "
                    "complete chunks (read it with allow_partial=True)")
            try:
                self._fh.truncate(good)
            except OSError as cut:  # pragma: no cover - truncate of a regular file rarely fails
                kept += f"; could not cut off the partial chunk: {_why(cut)}"
            self._close_quietly()
        raise BagWriteError(f"{self._path}: write failed at byte {good}: {_why(err)}. {kept}; "
                            f"{lost} message(s) not yet on disk were lost") from err

    def _close_quietly(self) -> None:
        try:
            self._fh.close()
        except OSError:
            pass

    def _metadata_info(self) -> dict[str, Any]:
        done = self._done
        topics = [TopicRecord(t.name, t.type_name, done.counts.get(t.channel_id, 0),
                              t.qos_yaml, t.type_hash) for t in self._topics.values()]
        return bag_metadata(file_names=[self._path.name], topics=topics,
                            start_ns=done.start, end_ns=done.end, message_count=done.messages)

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
