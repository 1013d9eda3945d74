"""A killed writer's bag: after kill -9 and repair every checkpointed message is readable."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from railvib_ros.recording import repair_bag

# writes std_msgs/String '0', '1', ... and prints the count after every checkpoint
WRITER = '''
import sys, time
from pathlib import Path
from rosbags.typesys import Stores, get_typestore
from railvib_ros.recording import CrashSafeWriter
store = get_typestore(Stores.ROS2_KILTED)
String = store.types['std_msgs/msg/String']
writer = CrashSafeWriter(Path(sys.argv[1]), sys.argv[2])
connection = writer.add_connection('/chatter', 'std_msgs/msg/String', store)
count, last = 0, time.monotonic()
while True:
    data = store.serialize_cdr(String(data=str(count)), 'std_msgs/msg/String')
    writer.write(connection, 10**9 + count * 10**6, bytes(data))
    count += 1
    if time.monotonic() - last > 0.05:
        writer.checkpoint()
        last = time.monotonic()
        print(count, flush=True)
    time.sleep(0.0002)
'''


def _kill_writer(bag: Path, storage: str, run_s: float = 1.5) -> int:
    """Run the writer, kill -9 it; return the count of its last checkpoint."""
    process = subprocess.Popen([sys.executable, '-c', WRITER, str(bag), storage],
                               stdout=subprocess.PIPE, text=True)
    lines: list[str] = []
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        lines.append(line)
        if len(lines) >= run_s / 0.05:
            break
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    lines += process.stdout.readlines()  # checkpoints reported before the kill landed
    process.stdout.close()
    assert lines, 'the writer printed no checkpoint'
    return int(lines[-1])


def _read(bag: Path) -> list[str]:
    with AnyReader([bag]) as reader:
        return [reader.deserialize(data, connection.msgtype).data
                for connection, _, data in reader.messages()]


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_killed_writer_loses_nothing_checkpointed(tmp_path: Path, storage: str) -> None:
    bag = tmp_path / 'bag'
    checkpointed = _kill_writer(bag, storage)
    assert (bag / 'metadata.yaml').exists()  # written at start, kept current
    with pytest.raises(Exception):  # noqa: B017 - whatever rosbags raises: not readable yet
        _read(bag)
    report = repair_bag(bag)
    assert report.repaired
    texts = _read(bag)
    assert len(texts) >= checkpointed
    assert texts == [str(index) for index in range(len(texts))]  # in order, none doubled
    assert report.message_counts == {'/chatter': len(texts)}
    assert repair_bag(bag).repaired is False  # a repaired bag is complete
    if storage == 'mcap':  # mcap's own reader (optional: no rosdep key), through the summary
        mcap_reader = pytest.importorskip('mcap.reader', reason='mcap not installed (optional)')
        with next(bag.glob('*.mcap')).open('rb') as stream:
            assert sum(1 for _ in mcap_reader.make_reader(stream).iter_messages()) == len(texts)


def test_torn_last_record_is_dropped(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    _kill_writer(bag, 'mcap', run_s=0.5)
    file = next(bag.glob('*.mcap'))
    whole = file.read_bytes()
    repair_bag(bag)
    complete = len(_read(bag))
    for cut in (len(whole) - 1, len(whole) - 700, len(whole) // 2):
        torn = tmp_path / f'torn{cut}'
        torn.mkdir()
        (torn / 'torn.mcap').write_bytes(whole[:cut])
        report = repair_bag(torn)
        texts = _read(torn)
        assert 0 < len(texts) <= complete
        assert texts == [str(index) for index in range(len(texts))]
        assert report.discarded_bytes > 0  # the torn tail, not a message of it


def test_a_long_recording_keeps_its_chunk_index_out_of_memory(tmp_path: Path) -> None:
    # every checkpoint closes an MCAP chunk whose index record the summary needs at close:
    # rosbags keeps them in memory (~220 B each, 16 MB an hour at 20 checkpoints/s); the
    # writer spills them to a temporary file, and the closed bag reads through its summary
    import tracemalloc

    from rosbags.typesys import get_typestore, Stores

    from railvib_ros.recording import CrashSafeWriter

    store = get_typestore(Stores.ROS2_KILTED)
    string = store.types['std_msgs/msg/String']
    writer = CrashSafeWriter(tmp_path / 'bag', 'mcap')
    connection = writer.add_connection('/chatter', 'std_msgs/msg/String', store)
    written = 0

    def checkpoints(count: int) -> None:
        nonlocal written
        for _ in range(count):
            data = store.serialize_cdr(string(data=str(written)), 'std_msgs/msg/String')
            writer.write(connection, 10**9 + written * 10**6, bytes(data))
            written += 1
            writer.checkpoint()

    checkpoints(500)                 # warm-up: caches, first allocations
    tracemalloc.start()
    before, _ = tracemalloc.get_traced_memory()
    checkpoints(5000)                # 4 min of the recorder's checkpoints
    after, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert after - before < 20 * 5000, after - before   # < 10 % of rosbags' own 220 B each
    writer.close()
    assert _read(tmp_path / 'bag') == [str(n) for n in range(written)]
    with AnyReader([tmp_path / 'bag']) as reader:   # the summary's chunk count is right
        assert reader.message_count == written
