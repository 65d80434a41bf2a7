"""Where the controller's state comes from, one definition for the in-process engine, the graph,
the nodes and replay (no ROS import).

``truth``: the plant's true state (``state/truth``; simulation only). ``observer`` and
``ured``: an estimator node's estimate from the measurement (``state/estimate``).
"""
from __future__ import annotations

from .config import ConfigError

TRUTH = 'truth'
ESTIMATORS = ('observer', 'ured')
STATE_SOURCES = (TRUTH,) + ESTIMATORS


def check_source(source, where: str = 'source') -> str:
    """``source`` if it is one of :data:`STATE_SOURCES`; a ConfigError naming ``where``
    otherwise."""
    if source not in STATE_SOURCES:
        raise ConfigError(f'{where}: expected one of {", ".join(STATE_SOURCES)}, got {source!r}')
    return source


def is_estimated(source: str) -> bool:
    """The state comes from an estimator node (which the graph then starts)."""
    return source in ESTIMATORS


def state_topic(source: str) -> str:
    """The topic the controller reads for ``source``, relative to the ``/trms`` namespace."""
    return 'state/truth' if check_source(source) == TRUTH else 'state/estimate'
