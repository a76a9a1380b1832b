"""Messages published as serialized bytes, prefilled: a message serialized once, the fixed-size
fields that change overwritten in place for each publish (rclpy's ``Publisher.publish`` takes the
serialized bytes of a message as well as the message object).

    wire = Prefilled(JointState(name=names, position=[0.0] * 18),
                     [('header.stamp.sec', 'i'), ('header.stamp.nanosec', 'I'), ('position', '18d')])
    pub.publish(wire.serialized([stamp.sec, stamp.nanosec, angles_bytes]))

The bytes are those of the message with the new values (tigerbug_control/test/test_control_wire.py
and tigerbug_driver/test/test_driver_wire.py deserialize them and compare them with the message
refilled the usual way). What it saves is
the message object: each publish of one converts it field by field into its C form and
serializes that, code that runs cold in a node that sleeps between its cycles.

A field is a dotted attribute path and its ``struct`` format (little-endian, as ROS 2's CDR
stream is on the machines it runs on; checked when the template is made): one value (``'i'``,
``'I'``, ``'Q'``, ``'d'``) or a fixed count of them (``'6B'``, ``'6d'``, ``'18d'``: a fixed-size
array, or a sequence whose length stays that of the template). Strings and sequence lengths are
the template's: a message whose strings change needs a template per set of strings.
"""
from __future__ import annotations

import array
import math
import random
import struct
import sys
from typing import Sequence

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from rosidl_parser.definition import (AbstractSequence, AbstractString, AbstractWString, Array, BasicType,
                                      NamespacedType)

#: a header's stamp, the first fields of every stamped message's template
STAMP_FIELDS = [('header.stamp.sec', 'i'), ('header.stamp.nanosec', 'I')]

#: the CDR encapsulation of a little-endian stream (the first two bytes of the serialized message)
_LITTLE_ENDIAN_CDR = b'\x00\x01'
_ENCAPSULATION = 4          # bytes of it; the stream's alignment counts from its end


class Prefilled:
    """``message`` serialized once, with ``fields`` (``(path, format)`` pairs) to be given for each
    publish (``serialized``). ``message`` itself is left as it was."""

    def __init__(self, message, fields: Sequence[tuple[str, str]]):
        if sys.byteorder != 'little':
            raise NotImplementedError('Prefilled packs little-endian fields')
        self.fields = list(fields)
        self._structs = [struct.Struct('<' + fmt) for _, fmt in self.fields]
        self._counts = [s.size // struct.calcsize(s.format[-1]) for s in self._structs]
        saved = [_get(message, path) for path, _ in self.fields]
        rng = random.Random(16)
        for _ in range(20):             # sentinel values, each found once in the bytes
            sentinels = [_sentinel(s, n, rng) for s, n in zip(self._structs, self._counts)]
            try:
                for (path, _), value, n in zip(self.fields, sentinels, self._counts):
                    _set(message, path, value if n > 1 else value[0])
                raw = serialize_message(message)
            finally:
                for (path, _), value in zip(self.fields, saved):
                    _set(message, path, value)
            packed = [s.pack(*v) for s, v in zip(self._structs, sentinels)]
            if all(raw.count(p) == 1 for p in packed):
                break
        else:
            raise ValueError('Prefilled: a field was not found once in the serialized message')
        if raw[:2] != _LITTLE_ENDIAN_CDR:
            raise ValueError(f'Prefilled: not a little-endian CDR stream ({raw[:4]!r})')
        self.offsets = [raw.index(p) for p in packed]
        # serialize_message's bytes may run past the message (rmw's estimate of its size): cut them
        # to the CDR stream's own length, as a publish of the message object sends it
        size = _ENCAPSULATION + cdr_size(message)
        full = serialize_message(message)
        if len(full) != len(raw) or size > len(full) or max(o + s.size for o, s in zip(self.offsets, self._structs)) > size:
            raise ValueError('Prefilled: a field changes the serialized length (a sequence or string?)')
        self._buffer = bytearray(full[:size])

    def serialized(self, values: Sequence) -> bytes:
        """The message's bytes with each field's new value, in the order of ``fields``: a number,
        or for a field of several, a sequence of them or their packed bytes (or an array('d') of
        them: its machine's bytes, little-endian here)."""
        buf = self._buffer
        for s, n, offset, value in zip(self._structs, self._counts, self.offsets, values):
            if n == 1:
                s.pack_into(buf, offset, value)
            elif isinstance(value, (bytes, bytearray, memoryview, array.array)):
                size = memoryview(value).nbytes
                if size != s.size:
                    raise ValueError(f'{s.size} bytes expected, got {size}')
                buf[offset:offset + s.size] = value
            else:
                s.pack_into(buf, offset, *value)
        return bytes(buf)


class JointStateWire:
    """sensor_msgs/JointState of joint names and positions (rad) as serialized bytes, for one
    publisher (one thread): the template is made again only when the names change."""

    def __init__(self):
        self._names: list[str] | None = None
        self._wire: Prefilled | None = None

    def serialized(self, stamp, names: Sequence[str], positions) -> bytes:
        """``positions``: floats, or an array('d') of them (``tigerbug.ros.convert.joint_positions``)."""
        if self._wire is None or names != self._names:
            self._names = list(names)
            fields = STAMP_FIELDS + ([('position', f'{len(names)}d')] if names else [])
            self._wire = Prefilled(JointState(name=list(names), position=[0.0] * len(names)), fields)
        if not names:
            return self._wire.serialized([stamp.sec, stamp.nanosec])
        if not isinstance(positions, array.array):
            positions = array.array('d', positions)
        return self._wire.serialized([stamp.sec, stamp.nanosec, positions])


#: bytes of each primitive type in CDR (each aligned to its own size, 8 at most)
_PRIMITIVE_SIZE = {'boolean': 1, 'octet': 1, 'char': 1, 'uint8': 1, 'int8': 1, 'uint16': 2, 'int16': 2,
                   'uint32': 4, 'int32': 4, 'float': 4, 'uint64': 8, 'int64': 8, 'double': 8}


def cdr_size(message) -> int:
    """The length of a message's CDR stream (XCDR1, as rmw_fastrtps writes it), without the
    encapsulation: its fields in order, each primitive aligned to its size, a string or a
    sequence as a 4-byte count and its items, an array as its items."""
    return _fields_end(message, 0)


def _fields_end(message, offset: int) -> int:
    for name, kind in zip(message.get_fields_and_field_types(), message.SLOT_TYPES):
        offset = _end(kind, getattr(message, name), offset)
    return offset


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def _end(kind, value, offset: int) -> int:
    """Where a field of rosidl type ``kind`` holding ``value`` ends when it starts at ``offset``."""
    if isinstance(kind, BasicType):
        size = _PRIMITIVE_SIZE[kind.typename]
        return _align(offset, size) + size
    if isinstance(kind, AbstractString):
        if isinstance(kind, AbstractWString):
            raise NotImplementedError('Prefilled: wide strings')
        return _align(offset, 4) + 4 + len(value.encode()) + 1
    if isinstance(kind, NamespacedType):
        return _fields_end(value, offset)
    if isinstance(kind, (AbstractSequence, Array)):
        if isinstance(kind, AbstractSequence):
            offset = _align(offset, 4) + 4
        for item in value:
            offset = _end(kind.value_type, item, offset)
        return offset
    raise NotImplementedError(f'Prefilled: a field of type {kind!r}')


def _sentinel(s: struct.Struct, count: int, rng: random.Random) -> list:
    """``count`` random values of a field's format (their bytes unlikely elsewhere in the message)."""
    code = s.format[-1]
    if code == 'd':
        return [math.ldexp(1.0 + rng.random(), rng.randint(-900, 900)) for _ in range(count)]
    bits = 8 * struct.calcsize(code)
    low = 1 << (bits - 1) if code.isupper() else 1 << (bits - 2)     # high bits set: rare elsewhere
    high = (1 << bits) - 1 if code.isupper() else (1 << (bits - 1)) - 1
    return [rng.randint(low, high) for _ in range(count)]


def _get(message, path: str):
    for name in path.split('.'):
        message = getattr(message, name)
    return message


def _set(message, path: str, value) -> None:
    *parents, name = path.split('.')
    for parent in parents:
        message = getattr(message, parent)
    setattr(message, name, value)


__all__ = ['JointStateWire', 'Prefilled', 'STAMP_FIELDS', 'cdr_size']
