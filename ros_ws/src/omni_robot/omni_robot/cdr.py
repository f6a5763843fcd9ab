"""Reading and writing serialized ROS 2 messages (CDR) field by field, without rclpy.

rclpy converts every message it publishes or takes between Python objects and C structs: a
``nav_msgs/Odometry`` object costs 18 us to publish against 3 us for its bytes, and 39 us to
deserialize against 8 us read with ``struct`` (``scripts/bench/messages.py``, 2-core
development machine, 2026-12-17). A node that publishes or reads many small messages per tick
writes the bytes itself (``Publisher.publish`` takes ``bytes``; a subscription
with ``raw=True`` hands them over) with a :class:`CdrWriter` or :class:`CdrReader`.

The layout (XCDR1, what rmw_fastrtps writes): a 4-byte encapsulation header (``00 01 00 00``
little-endian, ``00 00 00 00`` big-endian), then the fields in declaration order, each
aligned to its own size counted from the end of that header; a string is a 4-byte length
counting its terminating NUL, then the bytes and the NUL; a sequence is a 4-byte count, then
its elements. The padding is written as zeros (rmw_fastrtps leaves it uninitialised), and
none follows the count of an empty sequence (as a publish writes it).
``omni_robot/test/test_cdr.py`` checks every message this project writes against rclpy's
deserialization and rosbags' serialization.
"""

import functools
import struct

#: Encapsulation header of what :class:`CdrWriter` writes (CDR, little-endian).
LITTLE_ENDIAN_HEADER = b'\x00\x01\x00\x00'
#: First two bytes of the encapsulation header -> struct byte-order character.
_BYTE_ORDERS = {b'\x00\x00': '>', b'\x00\x01': '<'}
_ZEROS = bytes(8)


@functools.lru_cache(maxsize=None)
def _compiled(fmt):
    """The compiled ``struct.Struct`` of ``fmt`` (the few formats a reader uses, kept)."""
    return struct.Struct(fmt)


class CdrError(ValueError):
    """Bytes that are not the message being read."""


class CdrWriter:
    """Builds one little-endian CDR message, field by field in declaration order."""

    def __init__(self):
        self.parts = [LITTLE_ENDIAN_HEADER]
        self.offset = 0

    def pad_to(self, size):
        """Append the zeros that align the next field to ``size`` bytes."""
        self._align(size)
        return self

    def _align(self, size):
        padding = -self.offset % size
        if padding:
            self.parts.append(_ZEROS[:padding])
            self.offset += padding

    def pack(self, fmt, *values, alignment):
        """Append ``values`` packed by the little-endian ``struct`` format ``fmt`` (no
        padding inside it), aligned first to ``alignment`` bytes."""
        self._align(alignment)
        data = struct.pack('<' + fmt, *values)
        self.parts.append(data)
        self.offset += len(data)
        return self

    def uint32(self, value):
        """Append a ``uint32``."""
        return self.pack('I', value, alignment=4)

    def stamp(self, stamp):
        """Append a ``builtin_interfaces/Time`` (``sec``, ``nanosec``)."""
        return self.pack('iI', stamp.sec, stamp.nanosec, alignment=4)

    def string(self, text):
        """Append a string (its length with the NUL, the UTF-8 bytes, the NUL)."""
        data = text.encode('utf-8') + b'\x00'
        self.uint32(len(data))
        self.parts.append(data)
        self.offset += len(data)
        return self

    def doubles(self, values):
        """Append a fixed-size array of ``float64`` (nothing for an empty one)."""
        if len(values):
            self.pack(f'{len(values)}d', *values, alignment=8)
        return self

    def double_sequence(self, values):
        """Append a ``sequence<float64>``: its count, then its values (no padding after the
        count of an empty one, as a publish writes it; ``serialize_message`` pads it)."""
        return self.uint32(len(values)).doubles(values)

    def string_sequence(self, texts):
        """Append a ``sequence<string>``."""
        self.uint32(len(texts))
        for text in texts:
            self.string(text)
        return self

    def to_bytes(self):
        """The message's bytes, encapsulation header first."""
        return b''.join(self.parts)


class CdrReader:
    """Reads one CDR message field by field; every read raises :class:`CdrError` on bytes
    that end early or hold an impossible value (any byte order is read).

    Parameters
    ----------
    data : bytes-like
        The serialized message, encapsulation header first.
    """

    def __init__(self, data):
        self.data = data if isinstance(data, bytes) else bytes(data)
        self.order = _BYTE_ORDERS.get(self.data[:2])
        if self.order is None:
            raise CdrError('not a CDR message')
        self.offset = 4
        self._uint32 = _compiled(self.order + 'I')

    def unpack(self, fmt, alignment):
        """The values of the ``struct`` format ``fmt`` (no padding inside it) at the next
        ``alignment``-aligned offset."""
        return self._unpack(_compiled(self.order + fmt), alignment)

    def _unpack(self, compiled, alignment):
        self.offset += -(self.offset - 4) % alignment
        end = self.offset + compiled.size
        if end > len(self.data):
            raise CdrError(f'truncated at byte {self.offset}')
        values = compiled.unpack_from(self.data, self.offset)
        self.offset = end
        return values

    def uint32(self):
        """The next ``uint32``."""
        return self._unpack(self._uint32, 4)[0]

    def stamp(self):
        """The next ``builtin_interfaces/Time`` as ``(sec, nanosec)``."""
        return self.unpack('iI', 4)

    def string(self, max_bytes):
        """The next string; one longer than ``max_bytes`` (with its NUL) is refused."""
        length = self.uint32()
        end = self.offset + length
        if not 1 <= length <= max_bytes or end > len(self.data) or self.data[end - 1] != 0:
            raise CdrError(f'bad string of length {length}')
        try:
            text = self.data[self.offset:end - 1].decode('utf-8')
        except UnicodeDecodeError:
            raise CdrError('a string that is not UTF-8') from None
        self.offset = end
        return text

    def doubles(self, count):
        """The next ``count`` ``float64`` as a tuple."""
        return self.unpack(f'{count}d', 8) if count else ()

    def double_sequence(self, max_count):
        """The next ``sequence<float64>``; one longer than ``max_count`` is refused."""
        count = self.uint32()
        if count > max_count:
            raise CdrError(f'a sequence of {count} values (at most {max_count})')
        return self.doubles(count)
