"""``repair_bag`` on what is not a killed bag: complete bags untouched, other input refused."""
from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.typesys import get_typestore, Stores

from railvib_ros.errors import InputFileError
from railvib_ros.recording import CrashSafeWriter, repair_bag


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_complete_bag_is_left_as_it_is(tmp_path: Path, storage: str) -> None:
    store = get_typestore(Stores.ROS2_KILTED)
    writer = CrashSafeWriter(tmp_path / 'bag', storage)
    connection = writer.add_connection('/chatter', 'std_msgs/msg/String', store)
    message = store.types['std_msgs/msg/String'](data='x')
    for index in range(5):
        writer.write(connection, index, bytes(store.serialize_cdr(message, 'std_msgs/msg/String')))
    writer.close()
    before = {path.name: path.read_bytes() for path in (tmp_path / 'bag').iterdir()}
    report = repair_bag(tmp_path / 'bag')
    assert not report.repaired and report.message_counts == {'/chatter': 5}
    assert {path.name: path.read_bytes() for path in (tmp_path / 'bag').iterdir()} == before


def test_not_a_bag_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputFileError, match='one .mcap or .db3'):
        repair_bag(tmp_path)
    (tmp_path / 'x.mcap').write_bytes(b'not an mcap file')
    with pytest.raises(InputFileError, match='not an MCAP file'):
        repair_bag(tmp_path)


def test_a_bag_is_repaired_into_another_directory_and_left_as_it_is(tmp_path: Path) -> None:
    # a recorder killed on a full disk: the repaired copy goes elsewhere
    store = get_typestore(Stores.ROS2_KILTED)
    writer = CrashSafeWriter(tmp_path / 'bag', 'mcap')
    connection = writer.add_connection('/chatter', 'std_msgs/msg/String', store)
    message = bytes(store.serialize_cdr(store.types['std_msgs/msg/String'](data='x'),
                                        'std_msgs/msg/String'))
    for index in range(5):
        writer.write(connection, index, message)
    writer.checkpoint()  # on disk, as the recorder's timer does; then killed: never closed
    before = {path.name: path.read_bytes() for path in (tmp_path / 'bag').iterdir()}
    report = repair_bag(tmp_path / 'bag', output=tmp_path / 'repaired')
    assert report.repaired and report.message_counts == {'/chatter': 5}
    assert report.path == tmp_path / 'repaired'
    assert {path.name: path.read_bytes() for path in (tmp_path / 'bag').iterdir()} == before
    with pytest.raises(InputFileError, match='exists already'):
        repair_bag(tmp_path / 'bag', output=tmp_path / 'repaired')
