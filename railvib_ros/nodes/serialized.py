"""Messages serialized once and published as CDR bytes with a few fields written in place.

rclpy converts a message from Python to C on every ``publish``: for an ``AccelStamped`` that
is up to half of the publish (a typed publish costs 1.0-2.3× the bytes' here,
``benchmarks/bench_publish.py``), paid 16 times per step by the per-wheel topics. A
:class:`SerializedMessage` serializes its message once and finds where the changing fields
lie in the bytes; a step then writes the stamp and the value into a buffer and publishes the
bytes (``Publisher.publish`` takes serialized messages as ``bytes``). The subscribers
receive the same message.

The offsets are found, not assumed: each field is set to a sentinel, serialized, and the
sentinel must occur exactly once; the template is then checked by deserializing it with other
values.
"""
from __future__ import annotations

import array
import struct
from typing import Any, Sequence

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

__all__ = ['header_stamp_ns', 'SerializedMessage', 'STAMP_FIELDS', 'step_record_message']

STAMP_FIELDS = ('header.stamp.sec', 'header.stamp.nanosec')

_CDR_LITTLE_ENDIAN = b'\x00\x01'    # the encapsulation of every message rclpy serializes here
# a field is written as float64 or as a 32-bit integer, little-endian (a uint32 below 2³¹,
# as a stamp's nanoseconds, has the bytes of the int32)
_FORMATS = {float: '<d', int: '<i'}
_SENTINELS = {'<d': 1.2345678901234567e-299, '<i': 0x5A3C1D2B}
_CHECKS = {'<d': -7.654321e3, '<i': 999_999_937}


class SerializedMessage:
    """One message's CDR bytes, with ``fields`` (dotted paths) written per publish.

    Args:
        message: the message with its fixed fields (frame id, layout) set.
        fields: dotted paths of the float64 and 32-bit integer fields that change.
    """

    def __init__(self, message: Any, fields: Sequence[str]) -> None:
        self._type = type(message)
        self._message = message
        self._buffer = bytearray(serialize_message(message))
        if self._buffer[:2] != _CDR_LITTLE_ENDIAN:
            raise ValueError(f'{self._type.__name__}: not little-endian CDR')
        self._fields = [(path, _format(message, path)) for path in fields]
        self._offsets = [_offset(message, path, fmt) for path, fmt in self._fields]
        self._check(message)

    def trailing_float64(self, path: str) -> np.ndarray:
        """A writable view of the float64 sequence ``path``, the message's last field (as
        ``Float64MultiArray.data``): what is written to it is published."""
        count = len(_get(self._message, path))
        view = np.frombuffer(self._buffer, dtype='<f8', count=count,
                             offset=len(self._buffer) - 8 * count)
        view[:] = np.arange(1.0, count + 1.0)
        decoded = _get(deserialize_message(self.serialized(), self._type), path)
        if not np.array_equal(np.asarray(decoded), view):
            raise ValueError(f'{self._type.__name__}.{path}: not the last field')
        view[:] = np.asarray(_get(self._message, path))
        return view

    def set(self, *values: float | int) -> None:
        """Write the fields, in the order given at construction."""
        buffer = self._buffer
        for offset, (_, fmt), value in zip(self._offsets, self._fields, values):
            struct.pack_into(fmt, buffer, offset, value)

    def serialized(self) -> bytes:
        """The message as published: a copy of the buffer's bytes."""
        return bytes(self._buffer)

    def _check(self, message: Any) -> None:
        values = [_CHECKS[fmt] for _, fmt in self._fields]
        self.set(*values)
        decoded = deserialize_message(self.serialized(), self._type)
        for (path, _), value in zip(self._fields, values):
            if _get(decoded, path) != value:
                raise ValueError(f'{self._type.__name__}.{path}: not found in the CDR bytes')
        self.set(*(_get(message, path) for path, _ in self._fields))


def _get(message: Any, path: str) -> Any:
    for name in path.split('.'):
        message = getattr(message, name)
    return message


def _set(message: Any, path: str, value: Any) -> None:
    *parents, name = path.split('.')
    setattr(_get(message, '.'.join(parents)) if parents else message, name, value)


def _format(message: Any, path: str) -> str:
    value = _get(message, path)
    if isinstance(value, (float, int)) and not isinstance(value, bool):
        return _FORMATS[type(value)]
    raise TypeError(f'{type(message).__name__}.{path}: not a number field')


def _offset(message: Any, path: str, fmt: str) -> int:
    probe = deserialize_message(serialize_message(message), type(message))
    _set(probe, path, _SENTINELS[fmt])
    serialized = serialize_message(probe)
    pattern = struct.pack(fmt, _SENTINELS[fmt])
    offset = serialized.find(pattern)
    if offset < 0 or serialized.find(pattern, offset + 1) >= 0:
        raise ValueError(f'{type(message).__name__}.{path}: no unique place in the CDR bytes')
    return offset


def header_stamp_ns(serialized: bytes) -> int:
    """The header stamp (ns) of a serialized message that begins with a std_msgs/Header."""
    sec, nanosec = struct.unpack_from('<iI' if serialized[1] else '>iI', serialized, 4)
    return sec * 1_000_000_000 + nanosec


def step_record_message() -> tuple[SerializedMessage, np.ndarray]:
    """The step topic's message (one record, layout
    :data:`railvib_ros.protocol.step_record.LAYOUT_LABEL`)
    serialized once, and the writable view of its record: what is written to the view is in
    :meth:`SerializedMessage.serialized`."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from railvib_ros.protocol.step_record import FIELD_COUNT, LAYOUT_LABEL

    message = Float64MultiArray()
    message.layout.dim = [
        MultiArrayDimension(label=LAYOUT_LABEL, size=FIELD_COUNT, stride=FIELD_COUNT)]
    message.data = array.array('d', bytes(8 * FIELD_COUNT))
    serialized = SerializedMessage(message, [])
    return serialized, serialized.trailing_float64('data')
