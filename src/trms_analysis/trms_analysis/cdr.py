"""Decode many CDR messages of one type at once into columns (no ROS import).

A topic of the TRMS graph carries messages that all share one skeleton: the same joint names,
the same array lengths, hence the same byte offsets. :func:`decode_batch` parses the first
message with the type's schema to find every numeric field's offset, checks with one array
comparison that all other bytes (lengths, names, padding) are identical across the messages,
and then reads each numeric field of every message as one numpy column.

The result is *message-shaped*: ``batch.header.stamp.sec`` is an array over the messages,
``batch.position`` an array of shape (joints, messages), so ``batch.position[i]`` is joint i's
column. The layout readers in ``trms_common.layout`` (written for single messages) therefore
apply unchanged to a batch and return columns. Messages with another skeleton are split off
and decoded as their own batches; a type without a schema here returns None (the caller falls
back on a generic per-message decoder).
"""
from __future__ import annotations

import struct
from types import SimpleNamespace

import numpy as np

# Schemas: a primitive ('i4', 'u4', 'f8'), 'string', ('seq', element) or a list of
# (field, schema) pairs for a struct. Only the types this project reads in bulk.
TIME = [('sec', 'i4'), ('nanosec', 'u4')]
HEADER = [('stamp', TIME), ('frame_id', 'string')]
SCHEMAS = {
    'sensor_msgs/msg/JointState': [
        ('header', HEADER), ('name', ('seq', 'string')), ('position', ('seq', 'f8')),
        ('velocity', ('seq', 'f8')), ('effort', ('seq', 'f8'))],
    'trajectory_msgs/msg/JointTrajectory': [
        ('header', HEADER), ('joint_names', ('seq', 'string')),
        ('points', ('seq', [('positions', ('seq', 'f8')), ('velocities', ('seq', 'f8')),
                            ('accelerations', ('seq', 'f8')), ('effort', ('seq', 'f8')),
                            ('time_from_start', TIME)]))],
    'rosgraph_msgs/msg/Clock': [('clock', TIME)],
    'std_msgs/msg/Float64MultiArray': [
        ('layout', [('dim', ('seq', [('label', 'string'), ('size', 'u4'),
                                     ('stride', 'u4')])),
                    ('data_offset', 'u4')]),
        ('data', ('seq', 'f8'))],
}
_SIZE = {'i4': 4, 'u4': 4, 'f8': 8}
_ENCAPSULATION = 4          # CDR header; alignment counts from the byte after it


class _Leaf:
    """A numeric field of the template: ``count`` values of ``dtype`` at ``offset``
    (``count`` None: a scalar)."""

    __slots__ = ('offset', 'dtype', 'count')

    def __init__(self, offset, dtype, count=None):
        self.offset, self.dtype, self.count = offset, dtype, count


def _align(pos: int, size: int) -> int:
    rel = pos - _ENCAPSULATION
    return _ENCAPSULATION + (rel + size - 1) // size * size


def _walk(buf: bytes, pos: int, schema, leaves: list):
    """Parse one value of ``schema`` at ``pos``: (template value, next position)."""
    if isinstance(schema, list):
        out = {}
        for name, sub in schema:
            out[name], pos = _walk(buf, pos, sub, leaves)
        return out, pos
    if schema == 'string':
        pos = _align(pos, 4)
        (n,) = struct.unpack_from('<I', buf, pos)
        if n == 0 or pos + 4 + n > len(buf):
            raise ValueError('bad string length')
        return buf[pos + 4:pos + 3 + n].decode(), pos + 4 + n
    if isinstance(schema, tuple):
        pos = _align(pos, 4)
        (n,) = struct.unpack_from('<I', buf, pos)
        pos += 4
        elem = schema[1]
        if isinstance(elem, str) and elem in _SIZE:
            size = _SIZE[elem]
            if n:
                pos = _align(pos, size)
            if pos + n * size > len(buf):
                raise ValueError('sequence past the end')
            leaf = _Leaf(pos, elem, n)
            leaves.append(leaf)
            return leaf, pos + n * size
        if n > len(buf):
            raise ValueError('bad sequence length')
        items = []
        for _ in range(n):
            item, pos = _walk(buf, pos, elem, leaves)
            items.append(item)
        return items, pos
    size = _SIZE[schema]
    pos = _align(pos, size)
    if pos + size > len(buf):
        raise ValueError('field past the end')
    leaf = _Leaf(pos, schema, None)
    leaves.append(leaf)
    return leaf, pos + size


def _fill(template, rows: np.ndarray):
    """The template with each leaf replaced by its column(s) from ``rows`` (n, L) uint8."""
    if isinstance(template, dict):
        return SimpleNamespace(**{k: _fill(v, rows) for k, v in template.items()})
    if isinstance(template, list):
        return [_fill(v, rows) for v in template]
    if isinstance(template, _Leaf):
        dt = np.dtype('<' + template.dtype)
        k = 1 if template.count is None else template.count
        cols = np.ascontiguousarray(rows[:, template.offset:template.offset + k * dt.itemsize])
        vals = cols.view(dt).reshape(rows.shape[0], k)
        if dt.kind in 'iu':
            vals = vals.astype(np.int64)
        return vals[:, 0] if template.count is None else np.ascontiguousarray(vals.T)
    return template


def _template(raw: bytes, schema):
    leaves: list = []
    value, end = _walk(raw, _ENCAPSULATION, schema, leaves)
    mask = np.ones(len(raw), dtype=bool)         # True: skeleton byte, must match
    for leaf in leaves:
        k = 1 if leaf.count is None else leaf.count
        mask[leaf.offset:leaf.offset + k * _SIZE[leaf.dtype]] = False
    return value, mask


def decode_batch(type_name: str, raws: list) -> list | None:
    """Batches (index array, message-shaped columns) covering ``raws``, or None when the
    type has no schema here. Raises ValueError on a message the schema cannot parse."""
    schema = SCHEMAS.get(type_name)
    if schema is None:
        return None
    todo = np.arange(len(raws))
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    out = []
    while todo.size:
        first = raws[todo[0]]
        if first[:2] != b'\x00\x01':
            raise ValueError('not little-endian plain CDR')
        value, mask = _template(first, schema)
        same_len = todo[lengths[todo] == len(first)]
        rows = np.frombuffer(b''.join(raws[i] for i in same_len),
                             dtype=np.uint8).reshape(same_len.size, len(first))
        ok = (rows[:, mask] == rows[0, mask]).all(axis=1)
        out.append((same_len[ok], _fill(value, rows[ok])))
        done = np.zeros(len(raws), dtype=bool)
        done[same_len[ok]] = True
        todo = todo[~done[todo]]
    return out
