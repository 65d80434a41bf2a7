"""What both sources of samples declare: the simulator node (``trms_plant``) and the hardware
bridge (``trms_bridge``), one declaration each (no ROS import). The run's rate and length, the
safety supervisor's live limits (:mod:`trms_interface.safety`), the start gate and its checks
(:mod:`trms_common.gate`), and the sampling thread's priority.
"""
from __future__ import annotations

from .parameters import START_DELAY_S, Param

RUN = ('run',)
SAFETY = ('safety',)

# The safety supervisor's limits: live in both sources. ``u_max`` is also the plant core's
# clamp, so a scenario may give it in ``plant:`` or (winning) in ``safety:``.
SAFETY_PARAMETERS = (
    Param('u_max', 2.5, 'input clamp', 'V', low=0.0, high=24.0, above=True, live=True,
          scenario=('plant', 'safety')),
    Param('watchdog_timeout', 0.1, 'no valid command for this long -> 0 V and a fault', 's',
          low=0.0, high=10.0, above=True, live=True, scenario=SAFETY),
    Param('latch_watchdog', True, 'a watchdog fault stays until /trms/reset_faults', live=True,
          scenario=SAFETY),
    Param('pitch_envelope', [-1.1, 1.1], 'pitch outside [low, high] -> 0 V and a latched fault',
          'rad', length=(2,), live=True, scenario=SAFETY),
    Param('yaw_envelope', [-2.9, 2.9], 'yaw outside [low, high] -> 0 V and a latched fault',
          'rad', length=(2,), live=True, scenario=SAFETY),
    Param('max_rate', 20.0, 'an angle moving faster than this between two samples (an encoder '
          'glitch) -> 0 V and a latched fault (0: no check)', 'rad/s', low=0.0, live=True,
          scenario=SAFETY),
    Param('stuck_timeout', 1.0, 'an angle reading the same for this long while its rotor is '
          'at u_max (a stuck encoder) -> 0 V and a latched fault (0: no check)', 's', low=0.0,
          live=True, scenario=SAFETY),
)

# What both sources of samples declare: the run's rate and length, the safety limits, the
# start gate and its checks, and the sampling thread's priority.
RUN_PARAMETERS = (
    Param('rate_hz', 1000.0, 'loop rate', 'Hz', low=1.0, high=20000.0, scenario=RUN),
    Param('duration', 0.0, 'stop after this much sample time; 0 runs until stopped', 's',
          low=0.0, scenario=RUN),
)
GATE_PARAMETERS = (
    Param('start_nodes', '', 'the nodes sample 0 waits for, by name (relative to the '
          'namespace, or absolute; separated by commas or spaces): each announced, every link '
          'among them matched. The start_*_peers counts add to it'),
    Param('start_peers', 1, 'measurement subscribers to wait for before sample 0', low=0),
    Param('start_command_peers', 1, 'command publishers to wait for (the controller)', low=0),
    Param('start_applied_peers', 0, 'applied_command subscribers to wait for (an estimator)',
          low=0),
    # The gate sees a reader matched from the writer's side; the reader may take longer to
    # match the writer (Fast DDS discovery is asymmetric), and drops what comes before. On a
    # loaded two-core machine that took over 2 s once (an observer missed 2412 samples).
    Param('start_delay', START_DELAY_S, 'wall time between the peers appearing and sample 0', 's',
          low=0.0),
    Param('start_timeout', 30.0, 'wall time to wait for the peers (0: forever), then exit 3',
          's', low=0.0),
    Param('command_writers', 1, 'publishers of /trms/command the run expects; more: 0 V and a '
          'latched fault naming them (0: no check)', low=0),
)
RT_PRIORITY = Param('rt_priority', 0, 'SCHED_FIFO priority of the sampling thread, if the '
                    'system permits it (0: normal scheduling)', low=0, high=99)
SOURCE_PARAMETERS = RUN_PARAMETERS + SAFETY_PARAMETERS + GATE_PARAMETERS + (RT_PRIORITY,)
