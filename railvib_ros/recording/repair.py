"""Rebuild a bag that a killed writer left behind (MCAP without summary, sqlite3 with its log).

An MCAP file is a sequence of records ``opcode (u8), length (u64 LE), body``; a writer that is
killed leaves the records up to the last one it flushed, possibly a torn one after it, and no
summary or footer (MCAP specification, https://mcap.dev/spec). :func:`repair_bag` reads the
records in file order up to the first incomplete one — schemas, channels and messages, also
inside chunks — and writes them into a new bag with rosbags (summary, footer, index and
``metadata.yaml``), as ``ros2 bag reindex`` does. An sqlite3 bag is opened read-write, which
replays the committed transactions of its write-ahead log, and is rewritten the same way. The
file as found is kept beside the new one as ``<file>.before_repair``.
"""
from __future__ import annotations

import os
import shutil
import sqlite3
import struct
import tempfile
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import BinaryIO, Iterator

from rosbags.rosbag2 import Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import decompress
from rosbags.interfaces import Qos
from rosbags.typesys import get_typestore, Stores
from ruamel.yaml import YAML, YAMLError

from railvib_ros.errors import InputFileError
from railvib_ros.recording.writer import STORAGES

__all__ = ['recorded_counts', 'repair_bag', 'RepairReport']

MCAP_MAGIC = b'\x89MCAP0\r\n'
OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x02, 3, 4, 5, 6, 0x0F
KEPT_SUFFIX = '.before_repair'


@dataclass(frozen=True, kw_only=True)
class RepairReport:
    """What :func:`repair_bag` found and did."""

    path: Path
    storage: str
    repaired: bool
    """False: the bag was complete and is left as it was."""
    message_counts: dict[str, int]
    """Messages per topic in the bag after the repair."""
    discarded_bytes: int
    """Bytes at the end of the file that held no complete record (a torn last write)."""


@dataclass(frozen=True, kw_only=True)
class _Topic:
    name: str
    msgtype: str
    msgdef: str
    serialization_format: str
    qos: list[Qos]


def repair_bag(path: Path, *, output: Path | None = None) -> RepairReport:
    """Make the bag directory ``path`` readable after its writer was killed; see the module.
    With ``output`` (a directory that does not exist yet) the bag is copied there and the copy
    repaired, ``path`` left as it is (a bag on a full disk).

    Raises:
        InputFileError: ``path`` holds no ``.mcap`` or ``.db3`` file, or the file is not a bag;
            ``output`` exists or cannot be written.
    """
    if output is not None:
        if output.exists():
            raise InputFileError(f'{output}: exists already (the repaired copy goes to a new '
                                 'directory)')
        try:
            shutil.copytree(path, output)
        except OSError as exc:
            shutil.rmtree(output, ignore_errors=True)
            raise InputFileError(f'{output}: cannot copy the bag there: {exc.strerror}') from None
        path = output
    files = sorted(path.glob('*.mcap')) + sorted(path.glob('*.db3')) if path.is_dir() else []
    if len(files) != 1:
        raise InputFileError(f'{path}: expected a bag directory with one .mcap or .db3 file, '
                             f'found {len(files)}')
    file = files[0]
    storage = 'mcap' if file.suffix == '.mcap' else 'sqlite3'
    hashes = _recorded_hashes(path / 'metadata.yaml')
    if storage == 'mcap':
        if _mcap_complete(file) and hashes is not None:
            return RepairReport(path=path, storage=storage, repaired=False,
                                message_counts=recorded_counts(path), discarded_bytes=0)
        with file.open('rb') as stream:
            topics, messages, end = _salvage_mcap(stream)
        discarded = file.stat().st_size - end
    else:
        if not Path(f'{file}-wal').exists() and hashes is not None and _sqlite_closed(file):
            return RepairReport(path=path, storage=storage, repaired=False,
                                message_counts=recorded_counts(path), discarded_bytes=0)
        topics, messages = _salvage_sqlite(file)
        discarded = 0
    counts = _rewrite(path, file, storage, topics, messages, hashes or {})
    return RepairReport(path=path, storage=storage, repaired=True, message_counts=counts,
                        discarded_bytes=discarded)


def recorded_counts(path: Path) -> dict[str, int]:
    """Messages per topic that the bag directory's ``metadata.yaml`` lists ({} if it has none):
    of a running :class:`~railvib_ros.recording.CrashSafeWriter`, what it has put on disk."""
    information = _metadata(path / 'metadata.yaml') or {}
    return {entry['topic_metadata']['name']: int(entry['message_count'])
            for entry in information.get('topics_with_message_count', [])}


def _metadata(metadata_path: Path) -> dict | None:
    try:
        document = YAML(typ='safe').load(metadata_path.read_text(encoding='utf-8'))
        return dict(document['rosbag2_bagfile_information'])
    except (OSError, YAMLError, KeyError, TypeError):
        return None


def _recorded_hashes(metadata_path: Path) -> dict[str, str] | None:
    """Type description hash per topic from ``metadata.yaml``; None if it is missing or broken."""
    information = _metadata(metadata_path)
    if information is None:
        return None
    return {entry['topic_metadata']['name']: entry['topic_metadata']['type_description_hash']
            for entry in information.get('topics_with_message_count', [])}


def _mcap_complete(file: Path) -> bool:
    with file.open('rb') as stream:
        if stream.seek(0, os.SEEK_END) < 2 * len(MCAP_MAGIC) + 29:
            return False
        stream.seek(-(len(MCAP_MAGIC) + 29), os.SEEK_END)
        tail = stream.read()
    return tail[0] == OP_FOOTER and tail.endswith(MCAP_MAGIC)


def _sqlite_closed(file: Path) -> bool:
    with sqlite3.connect(f'file:{file}?mode=ro', uri=True) as connection:
        return connection.execute('SELECT count(*) FROM metadata').fetchone()[0] > 0


class _Body:
    """Little-endian field reader over one record body."""

    def __init__(self, data: bytes) -> None:
        self.data, self.at = data, 0

    def take(self, size: int) -> bytes:
        if self.at + size > len(self.data):
            raise ValueError('field runs past its record')
        part = self.data[self.at:self.at + size]
        self.at += size
        return part

    def uint(self, size: int) -> int:
        return int.from_bytes(self.take(size), 'little')

    def string(self) -> str:
        return self.take(self.uint(4)).decode('utf-8')

    def rest(self) -> bytes:
        return self.take(len(self.data) - self.at)


def _records(stream: BinaryIO) -> Iterator[tuple[int, bytes, int]]:
    """(opcode, body, end offset) of every complete record, from the current position."""
    while True:
        head = stream.read(9)
        if len(head) < 9:
            return
        opcode, length = head[0], struct.unpack('<Q', head[1:])[0]
        body = stream.read(length)
        if len(body) < length:
            return
        yield opcode, body, stream.tell()


def _salvage_mcap(stream: BinaryIO) -> tuple[dict[int, _Topic], list[tuple[int, int, bytes]],
                                             int]:
    """Topics by channel id, (channel id, log time, data) of every message, end of the last
    complete record (bytes)."""
    if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
        raise InputFileError(f'{stream.name}: not an MCAP file')
    schemas: dict[int, tuple[str, str]] = {}
    topics: dict[int, _Topic] = {}
    messages: list[tuple[int, int, bytes]] = []
    end = stream.tell()

    def take(opcode: int, body: bytes) -> None:
        fields = _Body(body)
        if opcode == OP_SCHEMA:
            schema_id, name = fields.uint(2), fields.string()
            fields.string()  # the schema encoding (ros2msg, ros2idl): known from the text
            schemas[schema_id] = (name, fields.take(fields.uint(4)).decode('utf-8'))
        elif opcode == OP_CHANNEL:
            channel_id, schema_id = fields.uint(2), fields.uint(2)
            topic, encoding = fields.string(), fields.string()
            entries = _Body(fields.take(fields.uint(4)))
            metadata = {}
            while entries.at < len(entries.data):
                key = entries.string()
                metadata[key] = entries.string()
            msgtype, msgdef = schemas[schema_id]
            topics[channel_id] = _Topic(
                name=topic, msgtype=msgtype, msgdef=msgdef, serialization_format=encoding,
                qos=parse_qos(metadata.get('offered_qos_profiles', '')))
        elif opcode == OP_MESSAGE:
            channel_id = fields.uint(2)
            fields.take(4)  # sequence
            log_time = fields.uint(8)
            fields.take(8)  # publish time: rosbag2 keeps the log (receive) time
            if channel_id in topics:
                messages.append((channel_id, log_time, fields.rest()))

    try:
        for opcode, body, record_end in _records(stream):
            if opcode in (OP_FOOTER, OP_DATA_END):
                break
            if opcode == OP_CHUNK:
                fields = _Body(body)
                fields.take(16)
                size, crc = fields.uint(8), fields.uint(4)
                compression = fields.string()
                inner = decompress(fields.take(fields.uint(8)), compression, size, crc)
                for inner_opcode, inner_body, _ in _records(BytesIO(inner)):
                    take(inner_opcode, inner_body)
            else:
                take(opcode, body)
            end = record_end
    except (ValueError, KeyError, UnicodeDecodeError):
        pass  # a record torn inside its body: everything before it is kept
    return topics, messages, end


def _salvage_sqlite(file: Path) -> tuple[dict[int, _Topic], list[tuple[int, int, bytes]]]:
    try:
        # read-write: sqlite replays the committed transactions of the write-ahead log
        with sqlite3.connect(file) as connection:
            definitions = dict(connection.execute(
                'SELECT topic_type, encoded_message_definition FROM message_definitions'))
            topics = {row[0]: _Topic(name=row[1], msgtype=row[2], msgdef=definitions[row[2]],
                                     serialization_format=row[3], qos=parse_qos(row[4]))
                      for row in connection.execute(
                          'SELECT id, name, type, serialization_format, offered_qos_profiles '
                          'FROM topics')}
            messages = connection.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY id').fetchall()
    except (sqlite3.Error, KeyError) as error:
        raise InputFileError(f'{file}: not a readable rosbag2 sqlite3 bag ({error})') from None
    return topics, messages


def _rewrite(path: Path, file: Path, storage: str, topics: dict[int, _Topic],
             messages: list[tuple[int, int, bytes]], hashes: dict[str, str]) -> dict[str, int]:
    """Write ``messages`` into a new bag, then put its file and metadata in place of ``path``'s."""
    typestore = get_typestore(Stores.ROS2_KILTED)
    staging = Path(tempfile.mkdtemp(prefix='.repair-', dir=path.parent)) / path.name
    writer = Writer(staging, version=Writer.VERSION_LATEST, storage_plugin=STORAGES[storage])
    writer.open()
    connections = {}
    for channel_id, topic in topics.items():
        digest = hashes.get(topic.name) or (
            typestore.hash_rihs01(topic.msgtype) if topic.msgtype in typestore.fielddefs else None)
        if digest is None:
            raise InputFileError(f'{path}: no type description hash for {topic.name} '
                                 f'({topic.msgtype})')
        connections[channel_id] = writer.add_connection(
            topic.name, topic.msgtype, msgdef=topic.msgdef, rihs01=digest,
            serialization_format=topic.serialization_format, offered_qos_profiles=topic.qos)
    counts = dict.fromkeys((topic.name for topic in topics.values()), 0)
    for channel_id, timestamp_ns, data in messages:
        writer.write(connections[channel_id], timestamp_ns, data)
        counts[topics[channel_id].name] += 1
    writer.close()
    file.replace(file.with_name(file.name + KEPT_SUFFIX))
    for leftover in (Path(f'{file}-wal'), Path(f'{file}-shm')):
        leftover.unlink(missing_ok=True)
    for rebuilt in staging.iterdir():
        rebuilt.replace(path / rebuilt.name)
    shutil.rmtree(staging.parent)
    return counts
