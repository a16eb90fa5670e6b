"""A chunked MCAP writer that takes messages in blocks.

``mcap.writer.Writer.add_message`` costs about 4.6 us per message in Python (a dataclass,
five ``struct.pack`` calls and a message-index append each time). brakesim writes ten or
more messages per simulated step, so this writer packs a whole block of already encoded
messages at once: one ``struct.pack`` per message record, the message indexes built with
numpy, ZSTD per chunk. Every other record (header, schemas, channels, metadata, chunk
indexes, statistics, summary offsets, footer) is written with the ``mcap`` package's own
record classes, in the same layout as ``mcap.writer.Writer.finish``. Files read back with
``mcap.reader.make_reader`` (seeking and streaming) and are indexed for Foxglove.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

_MESSAGE_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel, seq, log, publish
_INDEX_HEADER = struct.Struct("<BQHI")  # opcode, record length, channel id, records byte length


class BulkMcapWriter:
    """Write an MCAP file from blocks of encoded messages.

    Messages handed to :meth:`add_messages` must come in non-decreasing log time across
    calls. ``publish_time`` is set equal to ``log_time`` and ``sequence`` counts messages
    per channel.
    """

    def __init__(self, stream: BinaryIO, *, chunk_size_bytes: int = 1 << 20,
                 zstd_level: int = 1) -> None:
        self._stream = stream
        self._chunk_size = int(chunk_size_bytes)
        self._compressor = zstandard.ZstdCompressor(level=zstd_level)
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}  # channel id -> messages written
        self._start_time: int | None = None
        self._end_time = 0
        # pending messages, not yet in a chunk: record headers, payloads, and per block
        # numpy arrays of record lengths, channel ids and log times
        self._headers: list[bytes] = []
        self._payloads: list[bytes] = []
        self._lengths: list[np.ndarray] = []
        self._channel_blocks: list[np.ndarray] = []
        self._time_blocks: list[np.ndarray] = []
        self._pending_bytes = 0
        self._finished = False

    # -- records outside chunks -------------------------------------------------------
    def _write_record(self, record: object) -> tuple[int, int]:
        builder = RecordBuilder()
        record.write(builder)  # type: ignore[attr-defined]
        data = builder.end()
        offset = self._stream.tell()
        self._stream.write(data)
        return offset, len(data)

    def start(self, *, profile: str = "", library: str = "brakesim") -> None:
        self._stream.write(MCAP0_MAGIC)
        self._write_record(Header(profile=profile, library=library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = len(self._schemas) + 1
        schema = Schema(id=schema_id, data=data, encoding=encoding, name=name)
        self._schemas[schema_id] = schema
        self._write_record(schema)
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        channel_id = len(self._channels) + 1
        channel = Channel(id=channel_id, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata or {}))
        self._channels[channel_id] = channel
        self._counts[channel_id] = 0
        self._write_record(channel)
        return channel_id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset, length = self._write_record(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    # -- messages ---------------------------------------------------------------------
    def add_messages(self, channel_ids: Sequence[int], log_times_ns: Sequence[int],
                     payloads: Sequence[bytes]) -> None:
        """Append messages (one channel id, log time in ns and payload each), time ordered."""
        n = len(payloads)
        if n == 0:
            return
        cids = np.asarray(channel_ids, dtype=np.int64)
        times = np.asarray(log_times_ns, dtype=np.int64)
        if cids.shape != (n,) or times.shape != (n,):
            raise ValueError("channel_ids, log_times_ns and payloads must have one entry each")
        seq = np.empty(n, dtype=np.int64)
        for cid in np.unique(cids).tolist():
            mask = cids == cid
            count = int(mask.sum())
            seq[mask] = np.arange(self._counts[cid], self._counts[cid] + count)
            self._counts[cid] += count
        seq &= 0xFFFFFFFF
        lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=n) + _MESSAGE_HEADER.size
        pack = _MESSAGE_HEADER.pack
        self._headers.extend(pack(5, size - 9, c, s, t, t) for size, c, s, t in zip(
            lengths.tolist(), cids.tolist(), seq.tolist(), times.tolist(), strict=True))
        self._payloads.extend(payloads)
        self._lengths.append(lengths)
        self._channel_blocks.append(cids)
        self._time_blocks.append(times)
        self._pending_bytes += int(lengths.sum())
        t_min, t_max = int(times.min()), int(times.max())
        self._start_time = t_min if self._start_time is None else min(self._start_time, t_min)
        self._end_time = max(self._end_time, t_max)
        while self._pending_bytes >= self._chunk_size:
            self._flush_chunk(limit=self._chunk_size)

    def _flush_chunk(self, limit: int | None = None) -> None:
        """Write pending messages as one chunk (about ``limit`` bytes of them, or all)."""
        if not self._payloads:
            return
        lengths = np.concatenate(self._lengths)
        channels = np.concatenate(self._channel_blocks)
        times = np.concatenate(self._time_blocks)
        ends = np.cumsum(lengths)
        total = len(self._payloads)
        k = total if limit is None else min(int(np.searchsorted(ends, limit)) + 1, total)
        parts: list[bytes] = [b""] * (2 * k)
        parts[0::2] = self._headers[:k]
        parts[1::2] = self._payloads[:k]
        del self._headers[:k]
        del self._payloads[:k]
        self._lengths = [lengths[k:]]
        self._channel_blocks = [channels[k:]]
        self._time_blocks = [times[k:]]
        self._pending_bytes -= int(ends[k - 1])
        offsets = (ends[:k] - lengths[:k]).astype(np.uint64)
        channels = channels[:k]
        times = times[:k].astype(np.uint64)

        data = b"".join(parts)
        compressed = self._compressor.compress(data)
        t_start, t_end = int(times.min()), int(times.max())
        chunk = Chunk(compression="zstd", data=compressed, message_start_time=t_start,
                      message_end_time=t_end, uncompressed_crc=zlib.crc32(data),
                      uncompressed_size=len(data))
        chunk_offset, chunk_length = self._write_record(chunk)

        index_start = self._stream.tell()
        index_offsets: dict[int, int] = {}
        index_parts = []
        pos = index_start
        for cid in np.unique(channels).tolist():
            mask = channels == cid
            pairs = np.empty((int(mask.sum()), 2), dtype="<u8")
            pairs[:, 0] = times[mask]
            pairs[:, 1] = offsets[mask]
            body = pairs.tobytes()
            header = _INDEX_HEADER.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(body), cid, len(body))
            index_offsets[cid] = pos
            pos += len(header) + len(body)
            index_parts.append(header)
            index_parts.append(body)
        self._stream.write(b"".join(index_parts))
        self._chunk_indexes.append(
            ChunkIndex(message_start_time=t_start, message_end_time=t_end,
                       chunk_start_offset=chunk_offset, chunk_length=chunk_length,
                       message_index_offsets=index_offsets,
                       message_index_length=pos - index_start, compression="zstd",
                       compressed_size=len(compressed), uncompressed_size=len(data)))

    # -- end of file ------------------------------------------------------------------
    def finish(self) -> None:
        """Write the last chunk, the summary section and the footer (idempotent)."""
        if self._finished:
            return
        self._finished = True
        self._flush_chunk()
        self._write_record(DataEnd(data_section_crc=0))

        summary_start = self._stream.tell()
        builder = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list) -> None:
            start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=builder.count - start))

        statistics = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=dict(self._counts),
            chunk_count=len(self._chunk_indexes),
            message_count=sum(self._counts.values()),
            message_end_time=self._end_time,
            message_start_time=self._start_time or 0,
            metadata_count=len(self._metadata_indexes),
            schema_count=len(self._schemas),
        )
        group(Opcode.SCHEMA, list(self._schemas.values()))
        group(Opcode.CHANNEL, list(self._channels.values()))
        group(Opcode.STATISTICS, [statistics])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
            crc,
        )
        self._stream.write(summary)
        self._write_record(Footer(summary_start=summary_start,
                                  summary_offset_start=summary_offset_start, summary_crc=crc))
        self._stream.write(MCAP0_MAGIC)
        self._stream.flush()
