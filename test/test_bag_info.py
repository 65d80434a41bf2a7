"""``trms bag info``: what ``ros2 bag info`` prints, from the MCAP files alone."""
import json

import numpy as np

from trms_analysis.bagwriter import BagWriter, typestore
from trms_bringup.cli import main

TS = typestore()
JS, CLOCK = 'sensor_msgs/msg/JointState', 'rosgraph_msgs/msg/Clock'


def write(path, compression):
    w = BagWriter(path, chunk_size=4096, compression=compression)
    w.add_topic('/trms/measurement', JS)
    w.add_topic('/clock', CLOCK)
    w.add_topic('/trms/estop', 'std_msgs/msg/Bool')
    t0 = 1_766_541_600 * 10**9                          # a wall-clock (realtime) bag
    for k in range(300):
        m = TS.types[JS](header=TS.types['std_msgs/msg/Header'](
            stamp=TS.types['builtin_interfaces/msg/Time'](sec=0, nanosec=k), frame_id=''),
            name=['pitch', 'yaw'], position=np.zeros(2), velocity=np.zeros(0), effort=np.zeros(0))
        w.write('/trms/measurement', t0 + k * 10**6, bytes(TS.serialize_cdr(m, JS)))
        if k % 3 == 0:
            c = TS.types[CLOCK](clock=TS.types['builtin_interfaces/msg/Time'](sec=0, nanosec=k))
            w.write('/clock', t0 + k * 10**6, bytes(TS.serialize_cdr(c, CLOCK)))
    w.close()


def test_bag_info_counts_types_duration_and_compression(tmp_path, capsys):
    write(tmp_path / 'bag', 'zstd')
    assert main(['bag', 'info', str(tmp_path / 'bag'), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    assert info['topics']['/trms/measurement'] == {'type': JS, 'count': 300,
                                                   'serialization': 'cdr'}
    assert info['topics']['/clock']['count'] == 100
    assert info['topics']['/trms/estop']['count'] == 0      # offered, never written
    assert info['messages'] == 400 and info['compression'] == ['zstd']
    assert abs(info['duration_s'] - 0.299) < 1e-9 and info['finalized']
    assert main(['bag', 'info', str(tmp_path / 'bag')]) == 0
    text = capsys.readouterr().out
    assert 'Duration:          0.299000000s' in text and 'Dec 24 2025 02:00:00.000' in text
    assert '| Type: sensor_msgs/msg/JointState | Count: 300 | Serialization Format: cdr' in text
    assert 'simulated' not in text


def test_bag_info_on_no_bag_is_one_line_and_exit_1(tmp_path, capsys):
    assert main(['bag', 'info', str(tmp_path / 'missing')]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'no such bag' in err[0]


def test_bag_info_on_a_split_and_on_a_truncated_bag(tmp_path, capsys):
    """A split bag: every file listed, counts over all of them; a bag whose recorder was
    killed (its last file cut short): what it holds up to the tear, and a line saying so."""
    w = BagWriter(tmp_path / 'split', chunk_size=2048, compression='lz4', max_file_bytes=12_000)
    w.add_topic('/trms/measurement', JS)
    for k in range(1000):
        m = TS.types[JS](header=TS.types['std_msgs/msg/Header'](
            stamp=TS.types['builtin_interfaces/msg/Time'](sec=0, nanosec=k), frame_id=''),
            name=['pitch', 'yaw'], position=np.zeros(2), velocity=np.zeros(0), effort=np.zeros(0))
        w.write('/trms/measurement', 10**9 + k * 10**6, bytes(TS.serialize_cdr(m, JS)))
    w.close()
    assert main(['bag', 'info', str(tmp_path / 'split'), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    files = sorted((tmp_path / 'split').glob('*.mcap'))
    assert len(files) >= 3 and info['files'] == [f.name for f in files]
    assert info['messages'] == 1000 and info['compression'] == ['lz4'] and info['finalized']
    assert not info['truncated']
    # the last file cut in the middle: the bag says what it recovered, and that it is torn
    last = files[-1]
    last.write_bytes(last.read_bytes()[:last.stat().st_size // 2])
    assert main(['bag', 'info', str(tmp_path / 'split')]) == 0
    text = capsys.readouterr().out
    assert 'Recovered:         a truncated bag, read up to its tear' in text
    count = int(text.split('Count: ')[1].split(' ')[0])
    assert 1000 - 400 < count < 1000
