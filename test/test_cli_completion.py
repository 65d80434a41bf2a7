"""Tab completion of the trms command (argcomplete): verbs, options, scenario names, laws."""
import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize('line, want', [
    ('trms ru', {'run'}),
    ('trms mo', {'montecarlo'}),
    ('trms sim rig_model_f', {'rig_model_full'}),
    ('trms run case43_step --la', {'--law', '--layout'}),
    ('trms tune rig_model_full --law t', {'tsmc'}),
])
def test_the_shell_completes_verbs_options_scenarios_and_laws(tmp_path, line, want):
    out = tmp_path / 'completions'
    env = dict(os.environ, COMP_LINE=line, COMP_POINT=str(len(line)), _ARGCOMPLETE='1',
               _ARGCOMPLETE_STDOUT_FILENAME=str(out), _ARGCOMPLETE_IFS='\n')
    p = subprocess.run([sys.executable, '-m', 'trms_bringup.cli'], env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert {w.strip() for w in out.read_text().split('\n') if w.strip()} == want
