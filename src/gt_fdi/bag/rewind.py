"""Put an ``mcap`` library writer back to the state of a past chunk boundary.

:class:`mcap.writer.Writer` keeps the chunk indexes, statistics and the chunk in progress in
private members and updates them step by step; an exception raised in the middle (Ctrl-C, an
error inside the library) leaves them disagreeing with each other and with the bytes produced,
and the summary written at ``finish()`` would then contradict the data (a chunk without its
index, statistics counting messages the file does not hold). :func:`rewind` restores what
:class:`gt_fdi.bag.BagWriter` recorded at its last commit. The members are those of the
pinned ``mcap`` release; ``tests/core/test_bag_interrupt.py`` interrupts the library at every
line it runs and fails if they change.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass, field

from mcap._chunk_builder import ChunkBuilder
from mcap.data_stream import RecordBuilder
from mcap.writer import Writer

__all__ = ["Committed", "index_counts", "rewind"]


@dataclass(frozen=True)
class Committed:
    """What the file holds at a commit: bytes, messages and the library's index lengths."""

    size: int = 0
    messages: int = 0
    counts: Mapping[int, int] = field(default_factory=dict)  # channel id -> messages
    start: int = 0  # log time of the earliest message (0 when there are none)
    end: int = 0
    chunks: int = 0  # chunk indexes the library holds
    metadata: int = 0  # metadata indexes the library holds


def _member(writer: Writer, name: str):  # noqa: ANN202 - one of the library's own types
    return getattr(writer, f"_Writer__{name}")


def index_counts(writer: Writer) -> tuple[int, int]:
    """(chunk indexes, metadata indexes) the library writer holds now."""
    return len(_member(writer, "chunk_indices")), len(_member(writer, "metadata_indexes"))


def rewind(writer: Writer, at: Committed, schema_ids: set[int], channel_ids: set[int]) -> None:
    """Make ``writer`` as it was at ``at`` with an empty chunk in progress.

    Schemas and channels outside ``schema_ids``/``channel_ids`` (registered by an interrupted
    call, always the last ones) are forgotten; the others travel again in the next chunk, as
    identical repeats of their records, so that chunk carries every definition."""
    del _member(writer, "chunk_indices")[at.chunks:]
    del _member(writer, "metadata_indexes")[at.metadata:]
    _member(writer, "summary_offsets").clear()
    schemas, channels = _member(writer, "schemas"), _member(writer, "channels")
    for table, keep in ((schemas, schema_ids), (channels, channel_ids)):
        for key in [k for k in table if k not in keep]:
            del table[key]
    stats = _member(writer, "statistics")
    stats.message_count = at.messages
    stats.channel_message_counts = defaultdict(int, at.counts)
    stats.message_start_time, stats.message_end_time = at.start, at.end
    stats.chunk_count, stats.metadata_count = at.chunks, at.metadata
    stats.schema_count, stats.channel_count = len(schemas), len(channels)
    builder = ChunkBuilder()
    for schema in schemas.values():
        builder.add_schema(schema)
    for channel in channels.values():
        builder.add_channel(channel)
    writer._Writer__record_builder = RecordBuilder()  # noqa: SLF001 - see the module doc
    writer._Writer__chunk_builder = builder  # noqa: SLF001
