"""The estimator node in the lockstep graph: one estimate per measurement, stamped alike, and the
same numbers as the in-process estimator."""
import copy

import numpy as np
import pytest

from trms_bringup.scenario import run_scenario
from trms_bringup.graph_launch import run_scenario_graph
from trms_bringup.scenario import load_scenario, scenario_from_mapping
from trms_common.config import load_yaml

pytestmark = pytest.mark.graph


@pytest.mark.parametrize('source', ['observer', 'ured'])
def test_one_estimate_per_measurement_equal_to_the_in_process_estimator(tmp_path, domain_id,
                                                                        source):
    d = copy.deepcopy(load_yaml(load_scenario('case41_step_disturbance').path))
    d['duration'] = 2.0
    d['controller']['source'] = source
    d['plant']['noise_std'] = 5e-4
    scn = scenario_from_mapping(d)
    data, codes, _ = run_scenario_graph(scn, tmp_path, domain_id=domain_id)
    assert codes == {'container': 0}
    n = scn.steps
    assert len(data) == n
    assert np.array_equal(data.stamp_ns, np.arange(n) * 1_000_000)
    assert np.all(np.isfinite(data.estimate))          # every stamp has its estimate
    ref = run_scenario(scn)
    assert np.max(np.abs(data.estimate - ref.estimate)) <= 1e-9
    assert np.max(np.abs(data.truth - ref.truth)) <= 1e-9
