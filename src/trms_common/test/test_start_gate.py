"""The start gate on a driven clock: it opens only after the graph has been complete for the
whole delay, starts the delay again when a peer goes, gives up after the timeout, and says
which peers it waits for."""
from trms_common.gate import missing_peers, StartGate


def test_gate_opens_after_the_delay_of_a_complete_graph_and_says_who_is_missing():
    have = {'cmd': 0, 'clock': 1}
    said = []
    gate = StartGate(lambda: missing_peers([('/trms/command writers', have['cmd'], 1),
                                            ('/clock readers', have['clock'], 2)]),
                     delay=2.0, timeout=30.0, log=said.append)
    gate.created = 0.0
    assert gate.poll(0.0) == 'wait'
    assert said == ['waiting for /trms/command writers 0/1, /clock readers 1/2']
    have.update(cmd=1, clock=2)
    assert gate.poll(1.0) == 'wait'
    assert said[-1] == 'graph connected; sample 0 in 2 s'
    have['clock'] = 1                       # a reader goes: the delay starts again
    assert gate.poll(2.0) == 'wait'
    have['clock'] = 2
    assert gate.poll(2.5) == 'wait'
    assert gate.poll(4.4) == 'wait'
    assert gate.poll(4.5) == 'open'
    assert said.count('waiting for /clock readers 1/2') == 1


def test_gate_repeats_what_it_waits_for_and_times_out():
    said = []
    gate = StartGate(lambda: missing_peers([('/trms/measurement readers', 0, 1)]),
                     delay=0.0, timeout=12.0, log=said.append)
    gate.created = 0.0
    for t in range(0, 12):
        assert gate.poll(float(t)) == 'wait'
    assert len(said) == 3                   # at 0, 5 and 10 s
    assert gate.poll(12.5) == 'timeout'


def test_missing_peers_names_only_those_below_their_count():
    assert missing_peers([('a', 2, 2), ('b', 0, 1), ('c', 3, 1)]) == ['b 0/1']
