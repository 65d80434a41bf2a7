"""The bag reader's own parts against independent ones: the MCAP scan against the mcap
library, the scan of torn files, the writer's files against the library's, split bags (the
bulk CDR decoder: test_bulk_decode.py)."""
import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from bag_messages import JS, JT, TS, joint_state, trajectory
from trms_analysis.bag import BagError, read_bag, run_data
from trms_analysis.bagwriter import BagWriter, qos_profile
from trms_analysis.mcapscan import scan_mcap


def write_bag(path, n=3000, chunk_size=4096):
    w = BagWriter(path, chunk_size=chunk_size)
    w.add_topic('/trms/measurement', JS)
    for k in range(n):
        m = joint_state(0, k * 1_000_000, ['pitch', 'yaw'], [k * 1e-3, -k * 1e-3], [], [])
        w.write('/trms/measurement', 10 + k, bytes(TS.serialize_cdr(m, JS)))
    w.close()
    return next(path.glob('*.mcap'))


def test_scan_equals_the_mcap_library_reader(tmp_path):
    file = write_bag(tmp_path / 'bag')
    scan = scan_mcap(file)
    mine = [(scan.channels[c][0], t, d) for c, msgs in scan.messages.items() for t, d in msgs]
    with file.open('rb') as fh:
        theirs = [(ch.topic, m.log_time, bytes(m.data))
                  for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)]
    assert scan.finalized and not scan.torn
    assert mine == theirs and len(mine) == 3000


@pytest.mark.parametrize('compression', [CompressionType.ZSTD, CompressionType.LZ4])
def test_compressed_chunks_are_read(tmp_path, compression):
    file = tmp_path / 'c.mcap'
    with file.open('wb') as fh:
        w = Writer(fh, chunk_size=2048, compression=compression)
        w.start('ros2', 'test')
        sid = w.register_schema(JS, 'ros2msg', b'')
        cid = w.register_channel('/trms/measurement', 'cdr', sid)
        for k in range(400):
            w.add_message(cid, log_time=k, data=bytes([k % 256]) * 50, publish_time=k)
        w.finish()
    scan = scan_mcap(file)
    got = scan.messages[cid]
    assert len(got) == 400 and got[399] == (399, bytes([399 % 256]) * 50)


def test_a_torn_file_yields_every_complete_chunk_before_the_tear(tmp_path):
    file = write_bag(tmp_path / 'bag')
    full = file.read_bytes()
    for cut in (len(full) // 3, len(full) // 2, len(full) - 100):
        torn = tmp_path / f'torn{cut}.mcap'
        torn.write_bytes(full[:cut])
        scan = scan_mcap(torn)
        msgs = next(iter(scan.messages.values()))
        assert scan.torn and not scan.finalized
        # a prefix of the stream, nothing invented, nearly everything before the cut
        assert [t for t, _ in msgs] == list(range(10, 10 + len(msgs)))
        per_message = len(full) / 3000      # bytes of file per message, indexes included
        assert len(msgs) * per_message > cut - 2 * 4096
    flipped = bytearray(full)
    flipped[len(full) // 2] ^= 0xFF
    torn = tmp_path / 'flipped.mcap'
    torn.write_bytes(bytes(flipped))
    assert 'CRC' in scan_mcap(torn).torn or 'cut short' in scan_mcap(torn).torn


def test_run_data_reads_a_bag_without_optional_topics(tmp_path):
    write_bag(tmp_path / 'bag', n=50)
    data = run_data(read_bag(tmp_path / 'bag'))
    assert len(data) == 50 and np.isnan(data.reference).all()
    assert data.measurement[49].tolist() == [0.049, -0.049]
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError):
        read_bag(tmp_path / 'empty')


def test_a_reader_of_some_topics_gets_all_of_theirs_and_none_of_the_others(tmp_path):
    w = BagWriter(tmp_path / 'bag', chunk_size=4096)
    w.add_topic('/trms/measurement', JS)
    w.add_topic('/trms/state/truth', JS)
    for k in range(500):
        m = joint_state(0, k * 1_000_000, ['pitch', 'yaw'], [k * 1e-3, -k * 1e-3], [], [])
        for topic in ('/trms/measurement', '/trms/state/truth'):
            w.write(topic, 10 + k, bytes(TS.serialize_cdr(m, JS)))
    w.close()
    whole = read_bag(tmp_path / 'bag')
    some = read_bag(tmp_path / 'bag', topics=['/trms/measurement'])
    assert some.messages['/trms/measurement'] == whole.messages['/trms/measurement']
    assert some.count('/trms/measurement') == 500 and some.count('/trms/state/truth') == 0
    assert some.types == whole.types and some.finalized


def test_chunks_end_at_their_size_or_when_the_caller_says(tmp_path):
    m = joint_state(0, 0, ['pitch', 'yaw'], [0.1, 0.2], [], [])
    data = bytes(TS.serialize_cdr(m, JS))
    per_message = len(data) + BagWriter.MESSAGE_OVERHEAD
    for ends in ('auto', 'caller', 'never'):
        w = BagWriter(tmp_path / ends, chunk_size=20 * per_message,
                      chunk_ends='auto' if ends == 'auto' else 'caller')
        w.add_topic('/trms/measurement', JS)
        for k in range(100):
            w.write('/trms/measurement', k, data)
            if ends == 'caller' and k == 49:
                assert w.chunk_full
                w.end_chunk()
        w.close()
        file = next((tmp_path / ends).glob('*.mcap'))
        scan = scan_mcap(file)
        assert scan.finalized and [t for t, _ in scan.messages[1]] == list(range(100))
        with file.open('rb') as fh:
            chunks = [(c.message_start_time, c.message_end_time)
                      for c in make_reader(fh).get_summary().chunk_indexes]
        # auto: a chunk every 20 messages; the caller's: 50, then the rest (under 4 x 20);
        # a caller that never ends one: the hard limit, 4 x 20
        want = {'auto': [(k, k + 19) for k in range(0, 100, 20)], 'caller': [(0, 49), (50, 99)],
                'never': [(0, 79), (80, 99)]}[ends]
        assert chunks == want, ends


@pytest.mark.parametrize('compression', ['none', 'zstd'])
def test_the_writers_fast_path_writes_the_file_the_mcap_library_writes(tmp_path, compression):
    """The fast path stands in for the library's private chunk builder and statistics: if a
    new mcap changes either, the two files differ here (and BagWriter refuses to start when
    the private names are gone)."""
    qos = [qos_profile(depth=7)]
    rows = [(k, 1000 + 3 * k, 990 + 3 * k) for k in range(120)]
    data = [bytes(TS.serialize_cdr(joint_state(0, k, ['pitch'], [k * 0.1], [], []), JS))
            for k in range(len(rows))]
    w = BagWriter(tmp_path / 'fast', chunk_size=1 << 20, chunk_ends='caller',
                  compression=compression)
    # Two topics, interleaved: a chunk holds a message index for each.
    topics = ['/trms/measurement', '/trms/state/estimate']
    for t in topics:
        w.add_topic(t, JS, qos)
    for (k, log, pub), d in zip(rows, data):
        w.write(topics[k % 3 == 2], log, d, pub)
        if k in (39, 99):
            w.end_chunk()
    w.close()
    fast = (tmp_path / 'fast' / 'fast_0.mcap').read_bytes()

    ref = tmp_path / 'ref.mcap'
    with ref.open('wb') as fh:
        lib = Writer(fh, chunk_size=1 << 62, compression=BagWriter.COMPRESSION[compression])
        lib.start(profile='ros2', library='trms_analysis')
        msgdef, _ = TS.generate_msgdef(JS, ros_version=2)
        sid = lib.register_schema(JS, 'ros2msg', msgdef.encode())
        meta = {'offered_qos_profiles': yaml.safe_dump(qos, sort_keys=False).strip(),
                'topic_type_hash': TS.hash_rihs01(JS)}
        cids = [lib.register_channel(t, 'cdr', sid, meta) for t in topics]
        seq = [0, 0]
        for (k, log, pub), d in zip(rows, data):
            j = int(k % 3 == 2)
            lib.add_message(cids[j], log, d, pub, sequence=seq[j])
            seq[j] += 1
            if k in (39, 99):
                lib.flush()
        with (tmp_path / 'fast' / 'fast_0.mcap').open('rb') as f2:
            record = [m for m in make_reader(f2).iter_metadata() if m.name == 'rosbag2'][0]
        lib.add_metadata('rosbag2', record.metadata)
        lib.finish()
    assert fast == ref.read_bytes()
    assert record.metadata['ROS_DISTRO'] == 'jazzy'
    info = yaml.safe_load(record.metadata['serialized_metadata'])
    assert info['message_count'] == 120
    with ref.open('rb') as fh:
        summary = make_reader(fh).get_summary()
    assert len(summary.chunk_indexes) == 3
    assert {c.compression for c in summary.chunk_indexes} == {
        '' if compression == 'none' else compression}


def test_topics_keep_their_offered_qos_and_type_hash(tmp_path):
    offers = [qos_profile(depth=10, reliability='best_effort'), qos_profile(depth=1)]
    w = BagWriter(tmp_path / 'bag')
    w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', offers)
    w.close()
    with next((tmp_path / 'bag').glob('*.mcap')).open('rb') as fh:
        ch = next(iter(make_reader(fh).get_summary().channels.values()))
    assert yaml.safe_load(ch.metadata['offered_qos_profiles']) == offers
    assert offers[0]['deadline'] == {'sec': 9223372036, 'nsec': 854775807}   # infinite
    assert ch.metadata['topic_type_hash'] == TS.hash_rihs01(
        'diagnostic_msgs/msg/DiagnosticArray')
    assert ch.metadata['topic_type_hash'].startswith('RIHS01_')
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    topic = meta['rosbag2_bagfile_information']['topics_with_message_count'][0]
    assert topic['topic_metadata']['offered_qos_profiles'] == offers


def test_a_split_bag_is_read_whole_and_a_missing_file_is_named(tmp_path):
    """rosbag2 splits a long recording into <bag>_0.mcap, <bag>_1.mcap, ...: every file counts,
    in order, and a listed file that is gone is an error rather than a silent loss."""
    parts = [write_bag(tmp_path / f'part{i}', n=500) for i in range(3)]
    bag = tmp_path / 'split'
    bag.mkdir()
    names = []
    for i, part in enumerate(parts):
        # each part's messages after the previous part's (log times 10 + k + 1000 i)
        w = BagWriter(tmp_path / f'shift{i}', chunk_size=4096)
        w.add_topic('/trms/measurement', JS)
        for t, raw in scan_mcap(part).messages[1]:
            w.write('/trms/measurement', t + 1000 * i, raw)
        w.close()
        names.append(f'split_{i}.mcap')
        (tmp_path / f'shift{i}' / f'shift{i}_0.mcap').rename(bag / names[-1])
    info = {'rosbag2_bagfile_information': {'version': 9, 'storage_identifier': 'mcap',
                                            'relative_file_paths': names}}
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(info))
    got = read_bag(bag)
    assert got.count('/trms/measurement') == 1500 and got.finalized
    assert got.log_ns('/trms/measurement').tolist() == [
        10 + k + 1000 * i for i in range(3) for k in range(500)]
    (bag / 'metadata.yaml').unlink()            # no metadata: every *.mcap, numbered order
    assert read_bag(bag).count('/trms/measurement') == 1500
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(info))
    (bag / names[1]).unlink()
    with pytest.raises(BagError, match='split_1.mcap'):
        read_bag(bag)


def write_split(path, n, **split):
    w = BagWriter(path, chunk_size=4096, compression='zstd', **split)
    w.add_topic('/trms/measurement', JS)
    w.add_topic('/trms/reference', JT)
    sent = []
    for k in range(n):
        m = joint_state(0, k * 1_000_000, ['pitch', 'yaw'], [k * 1e-3, -k * 1e-3], [], [])
        raw = bytes(TS.serialize_cdr(m, JS))
        w.write('/trms/measurement', 1_000_000 * k, raw)
        sent.append(('/trms/measurement', 1_000_000 * k, raw))
        if k % 10 == 0:
            ref = bytes(TS.serialize_cdr(trajectory(0, [[k, 0, 0, 0, 0, 0]]), JT))
            w.write('/trms/reference', 1_000_000 * k, ref)
            sent.append(('/trms/reference', 1_000_000 * k, ref))
    w.close()
    return sent


@pytest.mark.parametrize('split', [{'max_file_bytes': 40_000}, {'max_file_ns': 500_000_000}])
def test_the_writer_splits_a_bag_into_files_each_complete_and_all_read_as_one(tmp_path, split):
    """On size or on duration, as rosbag2 does: <bag>_0.mcap, <bag>_1.mcap, ... in one bag
    with one metadata.yaml; every file has its summary and every channel; read_bag and rosbags
    (an independent reader) get every message, in order."""
    from rosbags.rosbag2 import Reader
    sent = write_split(tmp_path / 'bag', 3000, **split)
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    files = info['relative_file_paths']
    assert files == [f'bag_{i}.mcap' for i in range(len(files))] and len(files) >= 4
    assert [f['path'] for f in info['files']] == files
    assert sum(f['message_count'] for f in info['files']) == info['message_count'] == len(sent)
    for name, f in zip(files, info['files']):
        with (tmp_path / 'bag' / name).open('rb') as fh:
            summary = make_reader(fh).get_summary()
        assert summary is not None and len(summary.channels) == 2, name
        assert summary.statistics.message_count == f['message_count']
        if 'max_file_bytes' in split:       # a split as a chunk ends: one chunk over at most
            assert (tmp_path / 'bag' / name).stat().st_size < 40_000 + 3 * 4096
        else:
            assert f['duration']['nanoseconds'] < 500_000_000 + 100_000_000
    got = read_bag(tmp_path / 'bag')
    assert got.finalized
    for topic in ('/trms/measurement', '/trms/reference'):
        mine = [(t, raw) for tp, t, raw in sent if tp == topic]
        assert got.messages[topic] == mine
    with Reader(tmp_path / 'bag') as r:
        theirs = [(c.topic, t, bytes(raw)) for c, t, raw in r.messages()]
    assert sorted(theirs) == sorted(sent)
    assert list(tmp_path.joinpath('bag').iterdir()) and not [
        p for p in (tmp_path / 'bag').iterdir() if p.name.startswith('.chunk_index')]


def test_the_writers_memory_does_not_grow_with_the_chunks_it_has_written(tmp_path):
    """The chunk indexes go to disk: 2000 more chunks add next to nothing to the writer's
    Python heap (the mcap library's in-memory indexes took about 0.9 kB a chunk)."""
    import tracemalloc
    w = BagWriter(tmp_path / 'bag', chunk_size=2048, chunk_ends='caller')
    for i in range(8):
        w.add_topic(f'/t{i}', JS)
    raw = bytes(TS.serialize_cdr(joint_state(0, 0, ['pitch', 'yaw'], [0, 0], [], []), JS))
    k = 0

    def chunks(n):
        nonlocal k
        for _ in range(n):
            while not w.chunk_full:
                w.write(f'/t{k % 8}', k, raw)
                k += 1
            w.end_chunk()

    chunks(200)
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        chunks(2000)
        grown = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    w.close()
    assert grown < 100 * 2000 // 10, grown      # under 10 bytes a chunk
    assert read_bag(tmp_path / 'bag').count('/t0') == (k + 7) // 8


_FULL_CHILD = '''
import resource, sys
from pathlib import Path
from trms_analysis.bagwriter import BagWriter
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), int(sys.argv[2])))
w = BagWriter(Path(sys.argv[1]), chunk_size=4096)
w.add_topic('/trms/measurement', 'sensor_msgs/msg/JointState')
k = 0
try:
    while True:
        w.write('/trms/measurement', 10 + k, bytes.fromhex(sys.argv[3]))
        k += 1
except OSError as exc:
    left = w.abandon(f'{exc.strerror}')
    print(k, w.message_count, left)
'''


def test_a_bag_whose_file_cannot_grow_ends_at_its_last_chunk_and_reads_everywhere(tmp_path):
    """The writer under a file-size limit (the kernel's EFBIG, as a full disk's ENOSPC): the
    write that fails stops it (abandon), the file is cut back to its last complete chunk and
    closed with MCAP's data end and footer: our scan, the mcap library and rosbags read it to
    its end, and metadata.yaml counts what is in it and says why it stopped."""
    import subprocess
    import sys
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    m = joint_state(0, 1, ['pitch', 'yaw'], [0.5, -0.5], [], [])
    payload = bytes(TS.serialize_cdr(m, JS))
    bag = tmp_path / 'bag'
    out = subprocess.run([sys.executable, '-c', _FULL_CHILD, str(bag), '200000',
                          payload.hex()],
                         capture_output=True, text=True, timeout=60, check=True).stdout.split()
    written, kept = int(out[0]), int(out[1])
    assert 0 < kept < written                       # the open chunk's messages are not kept
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == kept
    assert meta['custom_data'] == {'trms_finalized': 'false', 'trms_stopped': 'File too large'}
    file = bag / meta['relative_file_paths'][0]
    assert file.stat().st_size <= 200000
    scan = scan_mcap(file)
    assert scan.finalized and not scan.torn
    assert sum(len(v) for v in scan.messages.values()) == kept
    with file.open('rb') as fh:
        assert sum(1 for _ in make_reader(fh).iter_messages(log_time_order=False)) == kept
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sum(1 for _ in reader.messages()) == kept
