"""The loop on a rig with an imperfect actuator (dead zones, voltage offsets): the controller
compensates what its block names and the observer models it, as ``trms identify``'s rig.yaml
closes the loop. In process: a 10 s case 4.3 takes a fraction of a second."""
from trms_engines.engine import Engine
from trms_studies.reproduce import bound_failures
from trms_bringup.scenario import load_scenario, scenario_from_mapping, scenario_mapping

ACTUATOR = {'dead_zone': [0.15, 0.15], 'voltage_offset': [0.04, -0.04]}


def case43_on_the_rig(known: dict) -> list:
    """Case 4.3 on the Feedback model with ACTUATOR, the controller and the observer told
    ``known`` of it: the control bounds' failures."""
    d = scenario_mapping(load_scenario('case43_step'))
    d['plant'] = dict(parameter_set='feedback_33_949', fidelity='full', counts_per_turn=4096,
                      noise_std=0.0005, **ACTUATOR)
    model = {'parameter_set': 'feedback_33_949', 'model_fidelity': 'full', **known}
    d['controller'] = dict(d['controller'], source='observer', **model)
    d['estimator'] = dict(model, observer={'pitch': {'lambda': 6.0}, 'yaw': {'lambda': 6.0}})
    return bound_failures(Engine(scenario_from_mapping(d).config).run(), 1.0, (0.2, 0.5))


def test_the_compensated_actuator_keeps_the_bounds_that_the_plain_one_misses():
    assert case43_on_the_rig(ACTUATOR) == []
    missed = case43_on_the_rig({})
    assert any(f.startswith('yaw settling_time') for f in missed), missed
