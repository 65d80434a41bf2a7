"""CDR of the TRMS topics without the message classes (no ROS import): many messages of one
type decoded at once into columns (the bag reader), and one message at a time packed into or
read from the bytes of its topic's skeleton (:class:`Skeleton`: the nodes' hot path).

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

:class:`Skeleton` is the same idea for one message at a time: the serialized bytes of a
prototype message are the template; :meth:`Skeleton.packer` writes a message by packing its
numbers into a copy of them (no message object, no conversion to C and back), and
:meth:`Skeleton.reader` reads one into a reused message-shaped view after checking that every
other byte is the template's (a message of another skeleton, from another publisher, is left to
the caller's general decoder).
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


class _Pad:
    """An alignment gap of the template: its bytes are whatever the writer left there."""

    __slots__ = ('offset', 'count', 'dtype')

    def __init__(self, offset, count):
        self.offset, self.count, self.dtype = offset, count, 'u1'


def _align_at(buf: bytes, pos: int, size: int, leaves: list) -> int:
    new = _align(pos, size)
    if new > pos:
        leaves.append(_Pad(pos, new - pos))
    return new


def _walk(buf: bytes, pos: int, schema, leaves: list):
    """Parse one value of ``schema`` at ``pos``: (template value, next position). ``leaves``
    collects the numeric fields and the alignment gaps (the bytes that are not skeleton)."""
    if isinstance(schema, list):
        out = {}
        for name, sub in schema:
            out[name], pos = _walk(buf, pos, sub, leaves)
        return out, pos
    if schema == 'string':
        pos = _align_at(buf, pos, 4, leaves)
        (n,) = struct.unpack_from('<I', buf, pos)
        if n == 0 or pos + 4 + n > len(buf):
            raise ValueError('bad string length')
        return buf[pos + 4:pos + 3 + n].decode(), pos + 4 + n
    if isinstance(schema, tuple):
        pos = _align_at(buf, pos, 4, leaves)
        (n,) = struct.unpack_from('<I', buf, pos)
        pos += 4
        elem = schema[1]
        if isinstance(elem, str) and elem in _SIZE:
            size = _SIZE[elem]
            if n:
                pos = _align_at(buf, pos, size, leaves)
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
    pos = _align_at(buf, pos, size, leaves)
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
        mask[leaf.offset:leaf.offset + k * _SIZE.get(leaf.dtype, 1)] = False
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


class Skeleton:
    """The fixed byte layout of one topic's messages, from ``raw``, the CDR of a prototype.

    Leaves are named by path (``header.stamp``, ``position``, ``points.1.velocities``); a
    path to a struct of scalars that lie side by side (``header.stamp``: sec, nanosec) packs
    and reads them together.
    """

    def __init__(self, type_name: str, raw: bytes):
        schema = SCHEMAS[type_name]
        if raw[:2] != b'\x00\x01':
            raise ValueError('not little-endian plain CDR')
        self.type_name = type_name
        # The message ends where its last field does: a serializer's buffer may hold more
        # (rclpy's serialize_message returns a few bytes of its capacity past the end).
        _, end = _walk(raw, _ENCAPSULATION, schema, [])
        self.template = bytes(raw[:end])
        self.value, mask = _template(self.template, schema)
        self.paths = {}
        self._collect(self.value, '')
        # The skeleton's bytes, as runs [start, end): a read compares them with the template.
        runs, start = [], None
        for i, m in enumerate(mask.tolist() + [False]):
            if m and start is None:
                start = i
            elif not m and start is not None:
                runs.append((start, i))
                start = None
        self.runs = [(a, b, self.template[a:b]) for a, b in runs]

    def _collect(self, node, prefix):
        if isinstance(node, dict):
            for k, v in node.items():
                self._collect(v, f'{prefix}{k}.')
            self.paths[prefix[:-1]] = node
        elif isinstance(node, list):
            for i, v in enumerate(node):
                self._collect(v, f'{prefix}{i}.')
        elif isinstance(node, _Leaf):
            self.paths[prefix[:-1]] = node

    def _struct(self, path: str) -> tuple:
        """(offset, struct.Struct, scalar) of the leaf or the side-by-side scalars at path."""
        node = self.paths[path]
        if isinstance(node, _Leaf):
            k = 1 if node.count is None else node.count
            return (node.offset, struct.Struct(f'<{k}{_FORMAT[node.dtype]}'),
                    node.count is None)
        leaves = [v for v in node.values()]
        if not all(isinstance(v, _Leaf) and v.count is None for v in leaves):
            raise ValueError(f'{path}: not a struct of scalars')
        fmt, end = '<', leaves[0].offset
        for v in leaves:
            if v.offset != end:
                raise ValueError(f'{path}: its fields are not side by side')
            fmt += _FORMAT[v.dtype]
            end += _SIZE[v.dtype]
        return leaves[0].offset, struct.Struct(fmt), False

    def packer(self, *paths):
        """``pack(v1, v2, ...) -> bytes``: the template with each path's numbers (a sequence
        for a sequence or a struct, a number for a scalar) packed in."""
        for p in paths:
            node = self.paths[p]
            if isinstance(node, _Leaf) and node.count == 0:
                raise ValueError(f'{p}: an empty sequence in this skeleton')
        parts = [self._struct(p) for p in paths]
        template = self.template

        def pack(*values) -> bytes:
            buf = bytearray(template)
            for (off, st, scalar), v in zip(parts, values):
                if scalar:
                    st.pack_into(buf, off, v)
                else:
                    st.pack_into(buf, off, *v)
            return bytes(buf)
        return pack

    def reader(self):
        """``read(raw) -> view or None``: a message-shaped view of ``raw`` (attributes as in the
        message: ``view.header.stamp.sec``, ``view.position`` a tuple, strings from the
        template), reused from call to call; None when ``raw`` has another skeleton."""
        view = _view(self.value)
        fills = []
        for path, node in self.paths.items():
            if not isinstance(node, _Leaf) or node.count == 0:
                continue
            *parents, attr = path.split('.')
            obj = view
            for name in parents:
                obj = obj[int(name)] if isinstance(obj, list) else getattr(obj, name)
            off, st, scalar = self._struct(path)
            fills.append((obj, attr, st.unpack_from, off, scalar))
        runs, size = self.runs, len(self.template)

        def read(raw):
            if len(raw) < size:         # past the end: bytes no field reads (see above)
                return None
            for a, b, expect in runs:
                if raw[a:b] != expect:
                    return None
            for obj, attr, unpack, off, scalar in fills:
                vals = unpack(raw, off)
                setattr(obj, attr, vals[0] if scalar else vals)
            return view
        return read


_FORMAT = {'i4': 'i', 'u4': 'I', 'f8': 'd'}


def _view(node):
    """A mutable message-shaped copy of a template value (leaves: empty tuples or zeros)."""
    if isinstance(node, dict):
        return SimpleNamespace(**{k: _view(v) for k, v in node.items()})
    if isinstance(node, list):
        return [_view(v) for v in node]
    if isinstance(node, _Leaf):
        return () if node.count is not None else 0
    return node
