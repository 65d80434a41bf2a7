"""Safety supervisor: clamp, NaN/Inf rejection, watchdog timing, envelope, e-stop, reset."""
import math

import pytest

from trms_common.config import ConfigError
from trms_common.config import Limits
from trms_interface.safety import SafetyConfig, SafetySupervisor


def sup(**kw):
    return SafetySupervisor(SafetyConfig(**kw))


def test_zero_volts_before_the_first_command():
    s = sup()
    assert s.output(0.0, 0.0, 0.0) == (0.0, 0.0)
    assert not s.faulted


@pytest.mark.parametrize('cmd', [(math.nan, 0.0), (0.0, math.inf), (-math.inf, 1.0)])
def test_non_finite_commands_are_rejected_and_keep_the_last_valid(cmd):
    s = sup()
    assert s.command(0.0, 1.0, -1.0)
    assert not s.command(0.001, *cmd)
    assert s.rejected == 1
    assert s.output(0.002, 0, 0) == (1.0, -1.0)


def test_out_of_range_commands_are_clamped_and_counted():
    s = sup(u_max=2.5)
    s.command(0.0, 9.0, -7.0)
    assert s.output(0.0, 0, 0) == (2.5, -2.5)
    assert s.clamped == 1 and s.saturated_steps == 1


def test_watchdog_trips_after_timeout_and_latches():
    s = sup(watchdog_timeout=0.1)
    dt = 1e-3
    s.command(0.0, 1.0, 1.0)
    zero_at = None
    for k in range(1, 300):
        u = s.output(k * dt, 0, 0)
        if u == (0.0, 0.0) and zero_at is None:
            zero_at = k * dt
        if k < 200:
            s.command(k * dt, math.nan, 0.0)  # invalid commands do not feed the watchdog
    assert zero_at is not None and 0.1 < zero_at <= 0.1 + dt + 1e-12
    assert s.watchdog and s.watchdog_trips == 1
    s.command(0.3, 1.0, 1.0)
    assert s.output(0.3, 0, 0) == (0.0, 0.0)  # latched
    ok, _ = s.reset_faults(0.0, 0.0, 0.3)
    assert ok and s.output(0.3, 0, 0) == (0.0, 0.0)  # re-arms on the next command
    s.command(0.301, 0.5, 0.5)
    assert s.output(0.301, 0, 0) == (0.5, 0.5)


def test_unlatched_watchdog_recovers_with_commands():
    s = sup(watchdog_timeout=0.05, latch_watchdog=False)
    s.command(0.0, 1.0, 1.0)
    assert s.output(0.06, 0, 0) == (0.0, 0.0)
    s.command(0.07, 1.0, 1.0)
    assert s.output(0.07, 0, 0) == (1.0, 1.0)


def test_envelope_and_estop_latch_until_reset_inside_the_envelope():
    s = sup(pitch_envelope=Limits(-0.5, 0.5))
    s.command(0.0, 1.0, 1.0)
    assert s.output(0.0, 0.6, 0.0) == (0.0, 0.0)
    s.command(0.001, 1.0, 1.0)
    assert s.output(0.001, 0.0, 0.0) == (0.0, 0.0)
    ok, why = s.reset_faults(0.7, 0.0, 0.002)
    assert not ok and 'envelope' in why
    ok, _ = s.reset_faults(0.1, 0.0, 0.002)
    assert ok
    s.command(0.003, 1.0, 1.0)
    s.estop()
    assert s.output(0.003, 0.0, 0.0) == (0.0, 0.0) and s.estopped
    assert s.reset_faults(0.0, 0.0, 0.004)[0]


def test_a_writers_fault_names_a_writer_once_the_middleware_knows_its_node():
    s = sup()
    s.writers_fault('2 on /trms/command, 1 expected: /trms/controller, '
                    '_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_')
    s.writers_fault('2 on /trms/command, 1 expected: /lab/rogue, /trms/controller')
    assert s.writers and s.writers_trips == 1 and '/lab/rogue' in s.writer_names
    s.writers_fault('1 on /trms/command, 1 expected: /trms/controller')   # the rogue left
    assert '/lab/rogue' in s.writer_names
    s.command(0.0, 1.0, 1.0)
    assert s.output(0.0, 0.0, 0.0) == (0.0, 0.0)         # latched: 0 V


def test_config_validation():
    with pytest.raises(ConfigError, match='watchdog_timeout'):
        SafetyConfig.from_values({'watchdog_timeout': 0.0})
    with pytest.raises(ConfigError, match='latch_watchdog'):
        SafetyConfig.from_values({'latch_watchdog': 'yes'})
    with pytest.raises(ConfigError, match='max_rate'):
        SafetyConfig.from_values({'max_rate': -1.0})
    # the defaults are the parameters' declaration's
    assert SafetyConfig() == SafetyConfig.from_values({})


def test_stamp_pairing_completes_whichever_half_comes_second():
    from trms_common.pairing import StampPairing
    p = StampPairing(limit=3)
    assert p.left(1, 'state1') is None and p.right(1, 'ref1') == 'state1'
    assert p.right(2, 'ref2') is None and p.left(2, 'state2') == 'ref2'
    for k in range(10, 15):
        p.left(k, k)
    assert p.waiting_left == 3 and p.right(10, 'x') is None   # the oldest were dropped
    assert p.right(14, 'y') == 14
