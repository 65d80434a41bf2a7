"""The bridge node's parameters, one declaration each (no ROS import): what every source of
samples declares (:data:`trms_common.source_parameters.SOURCE_PARAMETERS`) and the port and
calibration. A scenario's ``bridge:`` section gives the keys declared for it here, and its
``calibration: {axis: {key: value}}`` the ``<axis>_<key>`` ones."""
from __future__ import annotations

from trms_common.parameters import Param
from trms_common.source_parameters import SOURCE_PARAMETERS

BRIDGE = ('bridge',)
AXES = ('pitch', 'yaw')

BRIDGE_PARAMETERS = SOURCE_PARAMETERS + (
    Param('port', '/dev/ttyACM0', 'serial port of the rig\'s microcontroller'),
    Param('baud', 921600, 'baud rate (ignored by USB CDC devices)', low=1, scenario=BRIDGE),
    Param('reconnect_period', 0.5, 'time between attempts to reopen a lost port', 's',
          low=0.01, high=60.0, scenario=BRIDGE),
) + tuple(
    p for axis in AXES for p in (
        Param(f'{axis}_counts_per_turn', 4096, f'{axis} encoder counts per turn', low=1,
              high=65535),
        Param(f'{axis}_sign', 1, f'{axis} encoder direction: 1 or -1', low=-1, high=1),
        Param(f'{axis}_offset', 0, f'{axis} count at the model zero (beam hanging at rest)'),
    )
) + (
    Param('zero_at_start', False, 'on each connection, take the rest position as zero',
          scenario=BRIDGE),
    Param('zero_samples', 500, 'samples at rest used for zeroing', low=1, scenario=BRIDGE),
    Param('zero_tolerance', 2, 'largest spread accepted at rest (counts)', low=0,
          scenario=BRIDGE),
)
