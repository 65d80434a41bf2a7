"""``trms identify --plan``: the experiments that identify a rig, as scenarios ``trms run`` runs
on the simulator, the emulated rig or a physical one (:data:`PLAN`), and ``plan.md``, what
each excites (:func:`write_plan`)."""
from __future__ import annotations

from pathlib import Path

import yaml

from trms_engines.run_config import RunConfig

# The plan: (name, locked axis, seconds, open_loop, what it excites). 180 s in all.
_PITCH = {'main': [{'kind': 'steps', 't0': 2.0, 'dwell': 4.0,
                    'levels': [0.6, 1.1, 1.4, 0.9, -0.7, -1.2, 0.3]},
                   {'kind': 'multisine', 't0': 30.0, 't1': 45.0, 'amplitude': 0.6,
                    'f_min': 0.08, 'f_max': 1.5, 'components': 10}]}
# an axis left free is held loosely about its start (a PD on the measured angle, limited)
GUARD = {'yaw': {'kp': 1.5, 'kd': 1.0, 'limit': 1.2}}
_YAW = {'main': [{'kind': 'prbs', 't0': 2.0, 't1': 45.0, 'amplitude': 0.35, 'bit': 1.5,
                  'seed': 5}],
        'tail': [{'kind': 'multisine', 't0': 2.0, 't1': 45.0, 'amplitude': 0.9,
                  'f_min': 0.1, 'f_max': 2.0, 'components': 10},
                 {'kind': 'prbs', 't0': 2.0, 't1': 45.0, 'amplitude': 0.3, 'bit': 0.3,
                  'seed': 3}],
        'guard': GUARD}
_COUPLED = {'main': [{'kind': 'multisine', 't0': 1.0, 't1': 40.0, 'amplitude': 0.9,
                      'f_min': 0.08, 'f_max': 1.0, 'components': 8}],
            'tail': [{'kind': 'multisine', 't0': 1.0, 't1': 40.0, 'amplitude': 0.8,
                      'f_min': 0.1, 'f_max': 1.5, 'components': 8}],
            'guard': GUARD}
_VAL_PITCH = {'main': [{'kind': 'chirp', 't0': 1.0, 't1': 15.0, 'amplitude': 0.5,
                        'f0': 0.05, 'f1': 1.0},
                       {'kind': 'hold', 'value': 0.8, 't0': 1.0, 't1': 15.0}]}
_VAL_YAW = {'tail': [{'kind': 'prbs', 't0': 1.0, 't1': 15.0, 'amplitude': 0.8, 'bit': 0.6,
                      'seed': 11}], 'guard': GUARD}
_VAL_COUPLED = {'main': [{'kind': 'multisine', 't0': 1.0, 't1': 20.0, 'amplitude': 0.8,
                          'f_min': 0.12, 'f_max': 1.2, 'components': 6}],
                'tail': [{'kind': 'prbs', 't0': 1.0, 't1': 20.0, 'amplitude': 0.5, 'bit': 1.0,
                          'seed': 13}], 'guard': GUARD}
PLAN = (
    ('id_pitch', 'yaw', 45.0, _PITCH, 'pitch with the yaw locked: a voltage staircase of both '
     'signs (the static thrust curve against gravity, the dead zone and offset of the main '
     'rotor, the encoder zero) then a multisine (the pendulum and the rotor lag)'),
    ('id_yaw', 'pitch', 45.0, _YAW, 'yaw with the pitch locked: a multisine and a PRBS on the '
     'tail rotor (its thrust, lag, dead zone and offset, the yaw friction), a small PRBS on '
     'the main rotor (its reaction on the yaw); the measured yaw held loosely (guard)'),
    ('id_coupled', 'none', 40.0, _COUPLED, 'both axes free: multisines on both rotors swing '
     'the beam in pitch and yaw together (the gyroscopic and centrifugal couplings)'),
    ('val_pitch', 'yaw', 15.0, _VAL_PITCH, 'validation, pitch: a chirp about 0.8 V (not fitted)'),
    ('val_yaw', 'pitch', 15.0, _VAL_YAW, 'validation, yaw: another PRBS (not fitted)'),
    ('val_coupled', 'none', 20.0, _VAL_COUPLED, 'validation, both axes: another multisine '
     'and a PRBS (not fitted)'),
)


def plan_scenarios(parameter_set: str = 'feedback_33_949', fidelity: str = 'full',
                   plant: dict | None = None, seed: int = 0) -> dict:
    """The plan's scenarios as mappings: name -> scenario. ``plant`` adds keys to each
    ``plant:`` block (the simulated rig: a perturbation, imperfections, noise); the
    experiments' random seeds are ``seed``, ``seed + 1``, ... (a simulated rig's noise is
    drawn afresh in each, as a rig's is)."""
    out = {}
    for i, (name, locked, seconds, profile, what) in enumerate(PLAN):
        block = {'parameter_set': parameter_set, 'fidelity': fidelity, 'locked': locked,
                 'counts_per_turn': 4096, 'noise_std': 0.0005}
        block.update(plant or {})
        out[name] = {'name': name, 'description': what, 'duration': seconds, 'rate_hz': 1000,
                     'seed': seed + i, 'plant': block, 'safety': {'watchdog_timeout': 0.1},
                     'open_loop': profile}
    return out


def write_plan(out: Path, parameter_set: str = 'feedback_33_949', fidelity: str = 'full',
               plant: dict | None = None, seed: int = 0) -> list:
    """Write the plan's scenarios and ``plan.md`` into ``out``; returns the scenario paths."""
    out = Path(out)
    scenarios = plan_scenarios(parameter_set, fidelity, plant, seed)
    for name, data in scenarios.items():
        RunConfig.from_mapping(data, name)            # each one loads, or nothing is written
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    lines = ['# Identification plan', '',
             f'{sum(p[2] for p in PLAN):g} s of rig time in {len(PLAN)} experiments, each a '
             'scenario for `trms run` (the simulator as written; for a rig add its `bridge:` '
             'block and lock the axis named by hand). Fit with the `id_*` bags, validate with '
             'the `val_*` ones:', '',
             '| experiment | lock | s | what it excites |', '| --- | --- | --- | --- |']
    for name, locked, seconds, _, what in PLAN:
        p = out / f'{name}.yaml'
        p.write_text(yaml.safe_dump(scenarios[name], sort_keys=False))
        paths.append(p)
        lines.append(f'| `{name}` | {locked} | {seconds:g} | {what} |')
    lines += ['', 'Record each (the bag goes to `<out>/bag`):', '', '```bash']
    lines += [f'trms run {out / n}.yaml --out runs/{n}' for n, *_ in PLAN]
    lines += ['trms identify ' + ' '.join(f'runs/{n}/bag' for n, *_ in PLAN if n[:3] == 'id_')
              + ' --validate ' + ' '.join(f'runs/{n}/bag' for n, *_ in PLAN if n[:3] == 'val')
              + ' --out runs/identified', '```', '']
    (out / 'plan.md').write_text('\n'.join(lines))
    return paths
