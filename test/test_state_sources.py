"""One definition of the state sources: the controller's and the estimator's configurations,
the engine and replay agree on what a source is, and refuse anything else by name."""
import pytest

from trms_common.config import ConfigError
from trms_common.sources import STATE_SOURCES, check_source, is_estimated, state_topic
from trms_control.params import controller_config
from trms_estimation.estimator import estimator_config


def test_each_source_has_its_topic_and_its_estimator():
    assert STATE_SOURCES == ('truth', 'observer', 'ured')
    assert [state_topic(s) for s in STATE_SOURCES] == ['state/truth', 'state/estimate',
                                                       'state/estimate']
    assert [is_estimated(s) for s in STATE_SOURCES] == [False, True, True]


@pytest.mark.parametrize('bad', ['estimate', 'Truth', '', None])
def test_anything_else_is_refused_where_it_is_given(bad):
    with pytest.raises(ConfigError, match='controller.source: expected one of truth, observer'):
        controller_config({'source': bad})
    with pytest.raises(ConfigError, match='estimator.source'):
        estimator_config({'source': bad})
    with pytest.raises(ConfigError):
        check_source(bad)
    with pytest.raises(ConfigError):
        state_topic(bad)
