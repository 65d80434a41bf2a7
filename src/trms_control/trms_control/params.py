"""Controller configuration from YAML: the gain sets of ``config/controllers/*.yaml``.

The gain files are in ``ros__parameters`` form, so the same file is a ``--params-file`` of the
controller node and the source of the in-process engine's gains. Gains never live in code.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from trms_common.config import ConfigError, check_keys, config_dir, load_yaml
from trms_common.parameters import defaults, scenario_params
from trms_plant.params import load_parameter_set

from .laws import AXES, LAWS, ControllerConfig, check_law
from .node_parameters import CONTROLLER_PARAMETERS, SCENARIO_KEYS

NODE = '/trms/controller'


def gain_files(folder: Path | None = None) -> list:
    """The gain files (``config/controllers/*.yaml``), sorted."""
    return sorted((folder or config_dir('trms_control') / 'controllers').glob('*.yaml'))


def read_gain_file(path: Path) -> dict:
    """law -> axis -> gains from one ``ros__parameters`` file."""
    data = load_yaml(path)
    try:
        params = data[NODE]['ros__parameters']
    except (TypeError, KeyError):
        raise ConfigError(f'{path}: expected "{NODE}: ros__parameters:" at the top') from None
    return {law: axes for law, axes in params.items() if law in LAWS}


def merge_gains(base: Mapping, over: Mapping | None, where: str) -> dict:
    """law -> axis -> gains: ``over``'s gains over ``base``'s, single gains at a time (a copy;
    neither argument changes). ConfigError naming ``where`` for an unknown law or axis."""
    out = {law: {a: dict(g or {}) for a, g in (axes or {}).items()}
           for law, axes in base.items()}
    for law, axes in (over or {}).items():
        check_law(law, where)
        for a, g in (axes or {}).items():
            if a not in AXES:
                raise ConfigError(f'{where}.{law}: {a!r} is not an axis ({", ".join(AXES)})')
            out.setdefault(law, {}).setdefault(a, {}).update(g or {})
    return out


def load_gain_sets(files=None) -> dict:
    """All gain sets: law -> axis -> gains (later files override earlier ones)."""
    out = {}
    for f in files if files is not None else gain_files():
        out = merge_gains(out, read_gain_file(Path(f)), str(f))
    return out


def controller_values(spec: Mapping[str, Any] | None, plant: Mapping | None = None) -> dict:
    """The controller's parameters (:data:`~trms_control.node_parameters.CONTROLLER_PARAMETERS`)
    from a scenario's ``controller:`` block and its ``plant:`` block (the clamp), checked, each
    one the block omits at its declared default. ConfigError for an unknown key or a bad
    value, naming it."""
    spec = dict(spec or {})
    check_keys(spec, SCENARIO_KEYS, 'controller')
    values = defaults(CONTROLLER_PARAMETERS)
    try:
        values.update(scenario_params(CONTROLLER_PARAMETERS,
                                      {'plant': plant or {}, 'controller': spec}))
    except ConfigError as exc:
        raise ConfigError(f'controller.{exc}') from None
    return values


def controller_config(spec: Mapping[str, Any] | None, *, plant: Mapping | None = None,
                      gain_sets: dict | None = None) -> ControllerConfig:
    """A scenario's ``controller:`` block (and its ``plant:`` block, for the clamp) ->
    ControllerConfig.

    ``gains`` in the block overrides single gains: ``{ismc: {pitch: {eta: 0.5}}}``.
    """
    v = controller_values(spec, plant)
    gains = merge_gains(gain_sets if gain_sets is not None else load_gain_sets(),
                        (spec or {}).get('gains'), 'controller.gains')
    return ControllerConfig(
        law=v['law'], gains=gains, params=load_parameter_set(v['parameter_set']),
        model_fidelity=v['model_fidelity'], decoupling=v['decoupling'], u_max=v['u_max'],
        bumpless_tau=v['bumpless_tau'], dead_zone=tuple(v['dead_zone']),
        voltage_offset=tuple(v['voltage_offset']))
