"""``trms replay --rerun``: a recorded lockstep run replayed into a fresh estimator (or
controller) gives the recorded outputs again, sample for sample."""
import json

import pytest
import yaml

from trms_bringup import cli
from trms_bringup.replay_launch import rerun_plan
from trms_bringup.scenario import load_scenario

pytestmark = pytest.mark.graph


@pytest.fixture(scope='module')
def observer_run(tmp_path_factory):
    from trms_bringup.processes import DomainLease
    d = yaml.safe_load(load_scenario().path.read_text())
    d.update(duration=2.0, name='replay_test')
    d['plant']['noise_std'] = 5e-4
    d['controller']['source'] = 'observer'
    tmp = tmp_path_factory.mktemp('replay')
    f = tmp / 'scn.yaml'
    f.write_text(yaml.safe_dump(d))
    with DomainLease() as lease:
        assert cli.main(['run', str(f), '--out', str(tmp / 'run'), '--quiet',
                         '--domain-id', str(lease.domain_id)]) == 0
    return f, tmp / 'run' / 'bag'


@pytest.mark.parametrize('rerun', ['estimator', 'controller'])
def test_rerun_on_a_recorded_run_reproduces_its_outputs(observer_run, tmp_path, domain_id,
                                                        rerun):
    scn, bag = observer_run
    out = tmp_path / rerun
    assert cli.main(['replay', str(bag), '--rerun', rerun, '--scenario', str(scn),
                     '--rate', '1', '--out', str(out), '--quiet',
                     '--domain-id', str(domain_id)]) == 0
    res = json.loads((out / 'replay.json').read_text())
    assert res['expected'] == res['produced'] == res['compared'] == 2000
    assert res['max_abs_diff'] == 0.0
    # the node's recorded outputs were not replayed: the new bag's come from the re-run
    assert res['output_topic'] not in res['replayed_topics']


def test_rerun_plan_never_replays_the_outputs_and_gates_on_the_consumers():
    recorded = {t: 10 for t in ('/trms/measurement', '/trms/applied_command',
                                '/trms/reference', '/trms/state/truth', '/trms/state/estimate',
                                '/trms/command')}
    spec, topics, gate, output, per = rerun_plan('estimator', load_scenario(), recorded)
    assert output == '/trms/state/estimate' not in topics
    assert gate['/trms/measurement'] == gate['/trms/applied_command'] == 2
    assert gate['/trms/state/truth'] == 1 and spec.params['source'] == 'observer'
    spec, topics, gate, output, per = rerun_plan('controller', load_scenario(law='tsmc'),
                                                 recorded)
    assert output == '/trms/command' not in topics and spec.params['law'] == 'tsmc'
    assert gate['/trms/state/truth'] == 2 and per == '/trms/state/truth'
