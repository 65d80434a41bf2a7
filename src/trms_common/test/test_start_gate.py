"""The start gate on a driven clock: it opens only after the graph has been complete for the
whole delay, starts the delay again when a peer goes, gives up after the timeout, and says
which peers it waits for."""
from trms_common.gate import graph_missing, missing_peers, resolve_names, StartGate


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


# -- peers found, not counted: graph_missing --------------------------------------------------
PLANT, CTL, REC = '/trms/plant', '/trms/controller', '/trms/recorder'


def test_names_resolve_in_the_sources_namespace():
    assert resolve_names(['controller', '/other/rec'], '/trms') == [CTL, '/other/rec']
    assert resolve_names(['controller'], '/') == ['/controller']


def test_the_gate_waits_for_every_named_node_then_for_each_link_from_both_ends():
    plant = [('reader', '/trms/command', 0), ('writer', '/trms/measurement', 1)]
    ctl = [('reader', '/trms/measurement', 1), ('writer', '/trms/command', 1)]
    rec = [('reader', '/trms/command', 1), ('reader', '/trms/measurement', 0)]
    # a named node that has not announced is all it says
    assert graph_missing({PLANT: plant, CTL: ctl}, [CTL, REC], PLANT) == [f'node {REC}']
    missing = graph_missing({PLANT: plant, CTL: ctl, REC: rec}, [CTL, REC], PLANT)
    # the plant's command reader has no writer yet; its measurement writer has 1 of the 2
    # readers (controller, recorder), the controller's command writer 1 of 2 (plant,
    # recorder); the recorder's measurement reader no writer
    assert missing == [f'/trms/command reader of {PLANT} (0 of 1 writers matched)',
                       f'/trms/measurement writer of {PLANT} (1 of 2 readers matched)',
                       f'/trms/command writer of {CTL} (1 of 2 readers matched)',
                       f'/trms/measurement reader of {REC} (0 of 1 writers matched)']
    done = {PLANT: [('reader', '/trms/command', 1), ('writer', '/trms/measurement', 2)],
            CTL: [('reader', '/trms/measurement', 1), ('writer', '/trms/command', 2)],
            REC: [('reader', '/trms/command', 1), ('reader', '/trms/measurement', 1)]}
    assert graph_missing(done, [CTL, REC], PLANT) == []
    # a node not named is not waited for (its reader makes no link wanted) ...
    extra = dict(done, **{'/trms/live': [('reader', '/trms/measurement', 0)]})
    assert graph_missing(extra, [CTL, REC], PLANT) == []
    # ... and without the recorder named, the controller alone is the graph
    assert graph_missing({PLANT: plant, CTL: ctl}, [CTL], PLANT) == [
        f'/trms/command reader of {PLANT} (0 of 1 writers matched)']
