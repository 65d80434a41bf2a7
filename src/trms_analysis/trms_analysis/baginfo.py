"""What ``ros2 bag info`` says of a bag, for users without the ROS command line (no ROS
import): the files and their size, the storage, the duration with its start and end, and per
topic its type, message count and serialization format, and the chunks' compression.

Read from the MCAP files themselves (:func:`trms_analysis.bag.read_bag`), so a bag whose
recorder was killed is described up to its last complete chunk, and said to be.
"""
from __future__ import annotations

import time
from pathlib import Path

from .bag import Bag

SIMULATED_BEFORE_NS = 365 * 86400 * 10**9   # log times before 1971: the simulated clock


def bag_info(bag: Bag) -> dict:
    """The facts of a read bag: ``files``, ``size_bytes``, ``storage``, ``duration_s``,
    ``start_ns`` and ``end_ns`` (log times), ``messages``, ``topics`` (name -> type, count,
    serialization), ``compression``, ``finalized``, ``truncated`` (and why)."""
    starts = [m[0][0] for m in bag.messages.values() if m]
    start = min(starts) if starts else None
    end = bag.end_ns
    return {
        'files': [str(Path(f).name) for f in bag.files],
        'size_bytes': sum(Path(f).stat().st_size for f in bag.files),
        'storage': 'mcap',
        'duration_s': (end - start) * 1e-9 if starts else 0.0,
        'start_ns': start, 'end_ns': end,
        'messages': sum(len(m) for m in bag.messages.values()),
        'topics': {t: {'type': bag.types.get(t, ''), 'count': bag.count(t),
                       'serialization': bag.encodings.get(t, '')}
                   for t in sorted(bag.types)},
        'compression': sorted(c or 'none' for c in bag.compression) or ['none'],
        'finalized': bag.finalized,
        'truncated': bag.reason if bag.truncated else '',
    }


def _stamp(ns) -> str:
    if ns is None:
        return '-'
    s = ns * 1e-9
    return (time.strftime('%b %d %Y %H:%M:%S', time.gmtime(s)) + f'.{int(ns % 10**9) // 10**6:03d}'
            + f' ({s:.9f})')


def _size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024.0
    return f'{n} B'


def format_info(info: dict) -> str:
    """:func:`bag_info` as ``ros2 bag info`` lays it out (times in UTC)."""
    width = max((len(t) for t in info['topics']), default=0)
    lines = [f'Files:             {info["files"][0] if info["files"] else "-"}']
    lines += [f'                   {f}' for f in info['files'][1:]]
    lines += [f'Bag size:          {_size(info["size_bytes"])}',
              f'Storage id:        {info["storage"]}',
              f'Duration:          {info["duration_s"]:.9f}s',
              f'Start:             {_stamp(info["start_ns"])}',
              f'End:               {_stamp(info["end_ns"])}',
              f'Messages:          {info["messages"]}',
              f'Compression:       {", ".join(info["compression"])}']
    if info['start_ns'] is not None and info['start_ns'] < SIMULATED_BEFORE_NS:
        lines.append('Clock:             simulated time (a lockstep run logs on /clock)')
    for i, (t, d) in enumerate(info['topics'].items()):
        head = 'Topic information: ' if i == 0 else '                   '
        lines.append(f'{head}Topic: {t:<{width}} | Type: {d["type"]} | Count: {d["count"]} | '
                     f'Serialization Format: {d["serialization"]}')
    if info['truncated']:
        lines.append('Recovered:         a truncated bag, read up to its tear '
                     f'({info["truncated"]})')
    elif not info['finalized']:
        lines.append('Recovered:         no footer (the recorder did not close the file)')
    return '\n'.join(lines)
