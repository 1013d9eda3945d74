"""A rosbag2 writer whose bag survives kill -9: everything older than one checkpoint is on disk.

:class:`rosbags.rosbag2.Writer` keeps a whole MCAP chunk (1 MiB, ~0.8 s of the graph's
outputs) in memory, writes ``metadata.yaml`` only at close, and keeps an sqlite3 bag in one
transaction until then: a killed recorder left nothing readable. :class:`CrashSafeWriter` wraps
it and, at every :meth:`~CrashSafeWriter.checkpoint`, closes the pending MCAP chunk (with its
message index) and flushes it to the file, or commits the sqlite3 transaction (write-ahead log),
and rewrites ``metadata.yaml`` with the counts so far. A checkpoint every 0.05 s (the
recorder's ``checkpoint_period_s``) puts at most 0.05 s of messages at risk. What a killed
writer leaves lacks the MCAP summary and footer; the messages up to the last checkpoint are
recovered by :func:`railvib_ros.recording.repair_bag`, as ``ros2 bag reindex`` does for
rosbag2.

Each closed MCAP chunk leaves a chunk-index record for the summary written at close; rosbags
keeps them in memory (~220 B each: at the node's 20 checkpoints per second 270 kB a minute,
16 MB an hour, measured), so :class:`SpilledChunkIndex` keeps them in an unlinked temporary file
instead: the writer's memory stays flat however long it records.

The chunk and transaction hooks use rosbags' storage objects (``McapWriter.close_chunk``,
``McapWriter.chunks``, ``Sqlite3Writer.conn``) of the pinned rosbags version;
``test/recording/test_writer.py`` kills a writer and checks what is readable, and reads a closed
bag through its summary, so a rosbags change that breaks them fails there.
"""
from __future__ import annotations

import os
import struct
import tempfile
import time
from io import BytesIO, StringIO
from pathlib import Path
from typing import Any, Iterator

from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

__all__ = ['CrashSafeWriter', 'METADATA_PERIOD_S', 'SpilledChunkIndex', 'STORAGES']

METADATA_PERIOD_S = 1.0
"""Shortest time (s, monotonic) between two rewrites of ``metadata.yaml`` by checkpoints."""

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
"""Storage names (as in rosbag2's ``storage_identifier``) and their rosbags plugins."""


class SpilledChunkIndex:
    """Stands in for ``McapWriter.chunks``, the chunk-index records of the MCAP summary: kept
    in an unlinked temporary file (gone with the process, even after kill -9), not in memory.

    rosbags appends one record (a BytesIO at its end) per closed chunk, counts them, and at
    close iterates them in order; so does this.
    """

    _LENGTH = struct.Struct('<I')

    def __init__(self) -> None:
        self._file = tempfile.TemporaryFile()
        self._count = 0

    def append(self, record: BytesIO) -> None:
        """Keep one record (its bytes up to its position)."""
        data = record.getbuffer()[:record.tell()]
        self._file.write(self._LENGTH.pack(len(data)))
        self._file.write(data)
        self._count += 1

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[BytesIO]:
        """The records in order, each a BytesIO at its end (as rosbags' write_record reads)."""
        self._file.flush()
        self._file.seek(0)
        for _ in range(self._count):
            (length,) = self._LENGTH.unpack(self._file.read(self._LENGTH.size))
            record = BytesIO()
            record.write(self._file.read(length))
            yield record
        self._file.seek(0, os.SEEK_END)

    def close(self) -> None:
        """Release the file (its records are gone)."""
        self._file.close()


class CrashSafeWriter:
    """A rosbag2 bag (format version 9) written so that a kill loses one checkpoint at most.

    Raises (from the constructor):
        rosbags.rosbag2.WriterError: the path exists already.
        OSError: the directory cannot be created.
    """

    def __init__(self, path: Path, storage: str) -> None:
        """Create the bag directory ``path`` with ``storage`` (``mcap`` or ``sqlite3``)."""
        self.path = path
        self.storage = storage
        self._writer = Writer(path, version=Writer.VERSION_LATEST,
                              storage_plugin=STORAGES[storage])
        self._writer.open()
        self._storage = self._writer.storage
        self._chunk_index: SpilledChunkIndex | None = None
        if isinstance(self._storage, McapWriter):
            self._chunk_index = self._storage.chunks = SpilledChunkIndex()  # type: ignore
        elif isinstance(self._storage, Sqlite3Writer):
            # committed transactions survive a kill in the log; repair folds it into the file
            self._storage.conn.execute('PRAGMA journal_mode=WAL')
        self._dirty = False
        self._metadata_written_s = -float('inf')
        self.write_metadata()

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return {c.topic: self._writer.counts[c.id] for c in self._writer.connections}

    def add_connection(self, topic: str, msgtype: str, typestore: Typestore) -> Connection:
        """Register ``topic`` of ``msgtype`` (definition from ``typestore``); return its handle."""
        connection = self._writer.add_connection(topic, msgtype, typestore=typestore)
        self.write_metadata()
        return connection

    def write(self, connection: Connection, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized message; on disk from the next :meth:`checkpoint` on."""
        self._writer.write(connection, timestamp_ns, data)
        self._dirty = True

    def checkpoint(self) -> None:
        """Put every message written so far on disk; rewrite ``metadata.yaml`` if it is older
        than :data:`METADATA_PERIOD_S` and messages came since."""
        storage = self._storage
        if isinstance(storage, McapWriter):
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        elif isinstance(storage, Sqlite3Writer):
            storage.conn.commit()
        if self._dirty and time.monotonic() - self._metadata_written_s >= METADATA_PERIOD_S:
            self.write_metadata()
            self._dirty = False

    def write_metadata(self) -> None:
        """(Re)write ``metadata.yaml`` with the counts so far (atomically, by rename)."""
        text = metadata_yaml(self._writer)
        temporary = self.path / 'metadata.yaml.tmp'
        temporary.write_text(text, encoding='utf-8')
        os.replace(temporary, self.path / 'metadata.yaml')
        self._metadata_written_s = time.monotonic()

    def close(self) -> None:
        """Close the bag the regular way: MCAP summary and footer, final ``metadata.yaml``."""
        if isinstance(self._storage, Sqlite3Writer):
            self._storage.conn.commit()
            # a reader opening the file immutable (rosbags) does not look into a log
            self._storage.conn.execute('PRAGMA journal_mode=DELETE')
        self._writer.close()
        if self._chunk_index is not None:
            self._chunk_index.close()


def _rosbag2_ext(connection: Connection) -> ConnectionExtRosbag2:
    """The rosbag2 part of a connection of our (rosbag2) writer."""
    assert isinstance(connection.ext, ConnectionExtRosbag2)
    return connection.ext


def metadata_yaml(writer: Writer) -> str:
    """Return the ``metadata.yaml`` text of an open rosbags ``writer`` (as its ``close`` would)."""
    storage = writer.storage
    assert storage is not None
    start = writer.min_timestamp if writer.counts and any(writer.counts.values()) else 0
    duration = max(0, writer.max_timestamp - writer.min_timestamp) if start else 0
    count = sum(writer.counts.values())
    information: dict[str, Any] = {
        'version': writer.version,
        'storage_identifier': writer.storage_plugin.name.lower(),
        'relative_file_paths': [storage.path.name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': c.topic, 'type': c.msgtype,
                'serialization_format': _rosbag2_ext(c).serialization_format,
                'offered_qos_profiles': dump_qos_v9(_rosbag2_ext(c).offered_qos_profiles),
                'type_description_hash': c.digest},
            'message_count': writer.counts[c.id]} for c in writer.connections],
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': storage.path.name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': None,
        'ros_distro': 'rosbags',
    }
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    text = StringIO()
    yaml.dump({'rosbag2_bagfile_information': information}, text)
    return text.getvalue()
